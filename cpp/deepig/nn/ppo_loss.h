// The clipped-surrogate (PPO) loss over one rollout, for the trainer's several-epochs
// option (docs/training.md, "Several epochs per rollout"): the same rollout is learned
// from `epochs` times, each time with the current parameters' log-probabilities and
// values, against the advantages and returns computed once from the rollout
// (A3cTargets, with the values of the parameters that collected it). Per robot-step:
//   ratio = exp(log pi(a|s) - log pi_old(a|s))
//   policy   = -min(ratio A, clip(ratio, 1 - clip, 1 + clip) A) - entropy_coef H(pi(.|s))
//   value    = value_coef 0.5 (R - V)^2
// summed over the rollout's robot-steps, like A3cLoss. With normalize, A is replaced by
// (A - mean) / (std + 1e-8) over the rollout's robot-steps. With ratio = 1 and no
// normalisation this is A3cLoss's policy term exactly (d/dz of -A log pi(a|s)).
#ifndef DEEPIG_NN_PPO_LOSS_H_
#define DEEPIG_NN_PPO_LOSS_H_

#include "deepig/nn/a3c_loss.h"

namespace deepig::nn {

struct PpoHyper {
  double clip = 0.2;       // ratio clipping (epsilon)
  bool normalize = false;  // advantages to zero mean, unit variance per rollout
};

// values [steps x batch] and log_probs [steps x batch x actions]: the current
// parameters'; old_log_probs [steps x batch x actions]: those that chose the actions;
// returns and advantages [steps x batch] (A3cTargets). Writes dvalues [steps x batch] and
// dlogits [steps x batch x actions] and returns the loss; with stats, adds this
// evaluation's sums (reward from `rewards`, the raw rewards, may be nullptr).
template <typename T>
T PpoLoss(int steps, int batch, int actions, const T* values, const T* log_probs,
          const T* old_log_probs, const int* action_taken, const T* returns, const T* advantages,
          const T* rewards, const A3cHyper& hyper, const PpoHyper& ppo, T* dvalues, T* dlogits,
          A3cStats* stats = nullptr);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_PPO_LOSS_H_
