#include "deepig/nn/a3c_loss.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace deepig::nn {

namespace {

inline double ClipReward(double r, double lo) { return std::clamp(r, lo, 1.0); }

// The one backward recursion of the n-step returns and GAE (in double, robot by robot,
// last step first): calls f(k, clipped reward, return R_k, value V_k, GAE_k) for every
// robot-step k = t * batch + b. A3cTargets stores them; A3cLoss turns them into its loss
// terms in this same order.
template <typename T, typename F>
void ForEachTarget(int steps, int batch, const T* values, const T* rewards, const T* bootstrap,
                   const A3cHyper& hyper, F&& f) {
  for (int b = 0; b < batch; ++b) {
    double ret = static_cast<double>(bootstrap[b]);
    double v_next = ret;
    double gae = 0.0;
    for (int t = steps - 1; t >= 0; --t) {
      const size_t k = static_cast<size_t>(t) * batch + b;
      const double clipped = ClipReward(static_cast<double>(rewards[k]), hyper.reward_min);
      const double r = clipped * hyper.reward_scale;
      const double v = static_cast<double>(values[k]);
      ret = hyper.gamma * ret + r;
      gae = gae * hyper.gamma * hyper.gae_lambda + (r + hyper.gamma * v_next - v);
      v_next = v;
      f(k, clipped, ret, v, gae);
    }
  }
}

}  // namespace

template <typename T>
void A3cTargets(int steps, int batch, const T* values, const T* rewards, const T* bootstrap,
                const A3cHyper& hyper, T* returns, T* gae) {
  ForEachTarget(steps, batch, values, rewards, bootstrap, hyper,
                [&](size_t k, double, double ret, double, double adv) {
                  returns[k] = static_cast<T>(ret);
                  gae[k] = static_cast<T>(adv);
                });
}

template <typename T>
T A3cLoss(int steps, int batch, int actions, const T* values, const T* log_probs,
          const int* action_taken, const T* rewards, const T* bootstrap, const A3cHyper& hyper,
          T* dvalues, T* dlogits, A3cStats* stats) {
  double policy_loss = 0.0, value_loss = 0.0;
  double pg_sum = 0.0, entropy_sum = 0.0, abs_error_sum = 0.0, reward_sum = 0.0;
  ForEachTarget(steps, batch, values, rewards, bootstrap, hyper,
                [&](size_t k, double clipped, double ret, double v, double gae) {
                  const double advantage = ret - v;
                  abs_error_sum += std::abs(advantage);
                  reward_sum += clipped;
                  value_loss += 0.5 * advantage * advantage;

                  const T* lp = log_probs + k * actions;
                  const double entropy = PolicyEntropy(lp, actions);
                  const int a = action_taken[k];
                  policy_loss -= static_cast<double>(lp[a]) * gae + hyper.entropy_coef * entropy;
                  pg_sum -= static_cast<double>(lp[a]) * gae;
                  entropy_sum += entropy;

                  dvalues[k] = static_cast<T>(-hyper.value_coef * advantage);
                  PolicyLogitGradient(lp, actions, a, -gae, hyper.entropy_coef, entropy,
                                      dlogits + k * actions);
                });
  if (stats) {
    stats->policy_loss += pg_sum;
    stats->value_loss += value_loss;
    stats->entropy += entropy_sum;
    stats->abs_value_error += abs_error_sum;
    stats->reward += reward_sum;
    stats->count += static_cast<long long>(steps) * batch;
  }
  return static_cast<T>(policy_loss + hyper.value_coef * value_loss);
}

template float A3cLoss<float>(int, int, int, const float*, const float*, const int*, const float*,
                              const float*, const A3cHyper&, float*, float*, A3cStats*);
template double A3cLoss<double>(int, int, int, const double*, const double*, const int*,
                                const double*, const double*, const A3cHyper&, double*, double*,
                                A3cStats*);
template void A3cTargets<float>(int, int, const float*, const float*, const float*, const A3cHyper&,
                                float*, float*);
template void A3cTargets<double>(int, int, const double*, const double*, const double*,
                                 const A3cHyper&, double*, double*);

}  // namespace deepig::nn
