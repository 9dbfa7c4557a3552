// The A3C loss over one rollout (paper Sec. IV-D, Table I; the classic pytorch-a3c
// train.py), for `batch` robots each with its own loss, summed:
//   R = bootstrap (0 at episode end, else V(s_T) of the state after the rollout)
//   for t = T-1 .. 0:
//     R = gamma * R + r_t;  A_t = R - V_t;  value_loss += 0.5 * A_t^2
//     delta_t = r_t + gamma * V_{t+1} - V_t (V_T = bootstrap, values treated as constants)
//     gae = gae * gamma * lambda + delta_t
//     policy_loss -= log pi(a_t | s_t) * gae + entropy_coef * H(pi(. | s_t))
//   loss = policy_loss + value_coef * value_loss
// Rewards are clipped to [reward_min, 1] here, then multiplied by reward_scale (1 in Table
// I; the collision penalty scales with the IG reward, so their ratio is unchanged).
// reward_min is -1 (the classic clip) unless the environment's collision_penalty is
// larger: the trainer sets it to -max(1, collision_penalty) so that the penalty arrives
// whole (docs/semantics.md, "Collision penalty").
#ifndef DEEPIG_NN_A3C_LOSS_H_
#define DEEPIG_NN_A3C_LOSS_H_

#include <algorithm>
#include <cmath>

namespace deepig::nn {

struct A3cHyper {
  double gamma = 0.7;
  double gae_lambda = 1.0;
  double value_coef = 0.5;
  double entropy_coef = 0.01;
  double reward_scale = 1.0;
  double reward_min = -1.0;
};

// The lower end of the reward clip for an environment whose collision reward is
// -collision_penalty.
inline double RewardMinFor(double collision_penalty) { return -std::max(1.0, collision_penalty); }

// What one loss evaluation saw, summed over its robot-steps (for training logs):
// policy_loss = -sum log pi(a_t|s_t) * gae_t, value_loss = sum 0.5 (R_t - V_t)^2,
// entropy = sum H(pi(.|s_t)), abs_value_error = sum |R_t - V_t|, reward = sum of the
// clipped rewards before reward_scale, count = robot-steps.
struct A3cStats {
  double policy_loss = 0.0;
  double value_loss = 0.0;
  double entropy = 0.0;
  double abs_value_error = 0.0;
  double reward = 0.0;
  long long count = 0;
};

// The entropy H of pi(.|s) from its log-probabilities lp [actions].
template <typename T>
inline double PolicyEntropy(const T* lp, int actions) {
  double entropy = 0.0;
  for (int j = 0; j < actions; ++j) {
    const double l = static_cast<double>(lp[j]);
    entropy -= std::exp(l) * l;
  }
  return entropy;
}

// d/dz_j, through the log-softmax, of g * log pi(a|s) - entropy_coef * H (A3cLoss:
// g = -advantage; PpoLoss: g = d(-surrogate)/d log pi(a|s)):
//   dz_j = g (1[j == a] - p_j) + entropy_coef p_j (log p_j + H).
template <typename T>
inline void PolicyLogitGradient(const T* lp, int actions, int a, double g, double entropy_coef,
                                double entropy, T* dz) {
  for (int j = 0; j < actions; ++j) {
    const double l = static_cast<double>(lp[j]);
    const double p = std::exp(l);
    const double onehot = j == a ? 1.0 : 0.0;
    dz[j] = static_cast<T>(g * (onehot - p) + entropy_coef * p * (l + entropy));
  }
}

// values [steps x batch], log_probs [steps x batch x actions], actions [steps x batch],
// rewards [steps x batch] (raw; clipped inside), bootstrap [batch].
// Writes dvalues [steps x batch] and dlogits [steps x batch x actions] (dL/dlogits through
// the log-softmax) and returns the loss. With stats, adds this rollout's sums to it.
template <typename T>
T A3cLoss(int steps, int batch, int actions, const T* values, const T* log_probs,
          const int* action_taken, const T* rewards, const T* bootstrap, const A3cHyper& hyper,
          T* dvalues, T* dlogits, A3cStats* stats = nullptr);

// The loss's targets, through which no gradient flows: returns[t][b] = R_t and
// gae[t][b] (the advantage weighting log pi(a_t | s_t)), both [steps x batch].
// A3cLoss(...) equals
//   sum_{t,b} [ -log_probs[t][b][a_t] * gae[t][b] - entropy_coef * H_t
//               + value_coef * 0.5 * (returns[t][b] - values[t][b])^2 ]
// with these held fixed; the gradient checks differentiate that surrogate.
template <typename T>
void A3cTargets(int steps, int batch, const T* values, const T* rewards, const T* bootstrap,
                const A3cHyper& hyper, T* returns, T* gae);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_A3C_LOSS_H_
