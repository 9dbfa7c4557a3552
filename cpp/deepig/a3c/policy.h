// A trained actor-critic for acting (paper Sec. IV-A: decentralised execution, each
// robot runs its own instance with its own LSTM state). Batched: one call evaluates
// many robots' observations and LSTM states at once.
#ifndef DEEPIG_A3C_POLICY_H_
#define DEEPIG_A3C_POLICY_H_

#include <memory>
#include <mutex>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/actor_critic.h"

namespace deepig::a3c {

// Greedy: the most probable action (the first on ties); otherwise a sample of pi.
int ChooseAction(const float* log_probs, int actions, bool greedy, Rng* rng);

class Policy {
 public:
  Policy(const nn::ActorCriticConfig& net, std::vector<float> params);

  const nn::ActorCriticConfig& net() const { return model_.layout().config(); }
  const nn::ActorCriticLayout& layout() const { return model_.layout(); }
  const std::vector<float>& params() const { return params_; }
  int hidden() const { return model_.hidden(); }

  // obs [batch x H x W]; h, c [batch x hidden] are read and replaced by the new state.
  // Writes actions[batch]; value[batch] and log_probs[batch x actions] when non-null.
  // Thread-safe (calls are serialised; each holds the policy's scratch).
  void Act(int batch, const float* obs, float* h, float* c, bool greedy, Rng* rng, int* actions,
           float* value = nullptr, float* log_probs = nullptr) const;

 private:
  nn::ActorCritic<float> model_;
  std::vector<float> params_;
  nn::PackedWeights<float> pack_;  // params_ packed for the kernels, once
  mutable std::mutex mu_;
  mutable int capacity_ = 0;
  mutable std::unique_ptr<nn::ActorCriticCache<float>> cache_;
  mutable std::vector<float> value_, log_probs_, h_out_, c_out_;
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_POLICY_H_
