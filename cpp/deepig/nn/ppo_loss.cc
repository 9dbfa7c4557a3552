#include "deepig/nn/ppo_loss.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace deepig::nn {

template <typename T>
T PpoLoss(int steps, int batch, int actions, const T* values, const T* log_probs,
          const T* old_log_probs, const int* action_taken, const T* returns, const T* advantages,
          const T* rewards, const A3cHyper& hyper, const PpoHyper& ppo, T* dvalues, T* dlogits,
          A3cStats* stats) {
  const size_t n = static_cast<size_t>(steps) * batch;
  double mean = 0.0, scale = 1.0;
  if (ppo.normalize && n > 0) {
    for (size_t k = 0; k < n; ++k) mean += static_cast<double>(advantages[k]);
    mean /= static_cast<double>(n);
    double var = 0.0;
    for (size_t k = 0; k < n; ++k) {
      const double d = static_cast<double>(advantages[k]) - mean;
      var += d * d;
    }
    scale = 1.0 / (std::sqrt(var / static_cast<double>(n)) + 1e-8);
  }
  double policy_loss = 0.0, value_loss = 0.0;
  double pg_sum = 0.0, entropy_sum = 0.0, abs_error_sum = 0.0, reward_sum = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const double adv = ppo.normalize ? (static_cast<double>(advantages[k]) - mean) * scale
                                     : static_cast<double>(advantages[k]);
    const double error = static_cast<double>(returns[k]) - static_cast<double>(values[k]);
    value_loss += 0.5 * error * error;
    abs_error_sum += std::abs(error);
    if (rewards) reward_sum += std::clamp(static_cast<double>(rewards[k]), hyper.reward_min, 1.0);
    dvalues[k] = static_cast<T>(-hyper.value_coef * error);

    const T* lp = log_probs + k * actions;
    const int a = action_taken[k];
    const double ratio =
        std::exp(static_cast<double>(lp[a]) - static_cast<double>(old_log_probs[k * actions + a]));
    const double clipped = std::clamp(ratio, 1.0 - ppo.clip, 1.0 + ppo.clip);
    const double surrogate = std::min(ratio * adv, clipped * adv);
    // d(-surrogate)/d log pi(a|s): -ratio A where the unclipped term is the minimum (the
    // two are equal inside the clip range), 0 where the clipped one is.
    const double dlogp = ratio * adv <= clipped * adv ? -ratio * adv : 0.0;
    const double entropy = PolicyEntropy(lp, actions);
    policy_loss += -surrogate - hyper.entropy_coef * entropy;
    pg_sum -= surrogate;
    entropy_sum += entropy;
    PolicyLogitGradient(lp, actions, a, dlogp, hyper.entropy_coef, entropy, dlogits + k * actions);
  }
  if (stats) {
    stats->policy_loss += pg_sum;
    stats->value_loss += value_loss;
    stats->entropy += entropy_sum;
    stats->abs_value_error += abs_error_sum;
    stats->reward += reward_sum;
    stats->count += static_cast<long long>(n);
  }
  return static_cast<T>(policy_loss + hyper.value_coef * value_loss);
}

template float PpoLoss<float>(int, int, int, const float*, const float*, const float*, const int*,
                              const float*, const float*, const float*, const A3cHyper&,
                              const PpoHyper&, float*, float*, A3cStats*);
template double PpoLoss<double>(int, int, int, const double*, const double*, const double*,
                                const int*, const double*, const double*, const double*,
                                const A3cHyper&, const PpoHyper&, double*, double*, A3cStats*);

}  // namespace deepig::nn
