// MR-A3C's global network (paper Sec. IV-D, Fig. 5): the shared parameters and the
// shared Adam statistics that every worker updates asynchronously.
//
// Concurrency: finely locked. Each parameter tensor (conv1.weight, ..., actor_linear.bias)
// has its own mutex and its own Adam moments and step count, so two workers updating
// at once contend only tensor by tensor, and every read (a worker's re-sync, a
// snapshot for evaluation or a checkpoint) copies a tensor under its lock. There are
// no unsynchronised accesses: the trainer's tests run clean under ThreadSanitizer.
#ifndef DEEPIG_A3C_GLOBAL_NETWORK_H_
#define DEEPIG_A3C_GLOBAL_NETWORK_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "deepig/a3c/checkpoint.h"
#include "deepig/nn/actor_critic.h"
#include "deepig/nn/adam.h"

namespace deepig::a3c {

class GlobalNetwork {
 public:
  GlobalNetwork(const nn::ActorCriticLayout& layout, const std::vector<float>& initial,
                const nn::AdamConfig& adam);

  const nn::ActorCriticLayout& layout() const { return layout_; }
  size_t num_params() const { return layout_.num_params(); }
  const nn::AdamConfig& adam_config() const { return adam_; }
  // The learning rate ApplyGradients uses from now on (the trainer's schedule,
  // lr_schedule.h); adam_config().lr until set.
  void set_lr(double lr) { lr_.store(lr, std::memory_order_relaxed); }
  double lr() const { return lr_.load(std::memory_order_relaxed); }

  // Copies the current parameters into out[0..num_params).
  void CopyParams(float* out) const;
  // One shared-Adam step with grads[0..num_params), tensor by tensor. With params_out,
  // each tensor's updated parameters are also written there under the same lock, in the
  // same pass (a worker's re-sync fused into its update; what CopyParams would give right
  // after, less updates of other workers that land on a tensor in between).
  void ApplyGradients(const float* grads, float* params_out = nullptr);

  // Counters (updated atomically by the workers).
  std::atomic<int64_t>& updates() { return updates_; }
  std::atomic<int64_t>& env_steps() { return env_steps_; }  // agent-steps
  std::atomic<int64_t>& episodes() { return episodes_; }

  // Full optimiser state for checkpoints (taken tensor by tensor under the locks).
  struct State {
    std::vector<float> params, m, v;
    std::vector<int64_t> steps;  // Adam step count per tensor
  };
  State Snapshot() const;
  // Restores a snapshot of the same layout (sizes checked by the caller).
  void Restore(const State& state);

  // A checkpoint of the parameters, the optimiser state and the counters (the trainer's
  // and the parameter server's checkpoints alike).
  Checkpoint MakeCheckpoint(const nn::ActorCriticConfig& net, double wall_seconds,
                            const std::string& metadata) const;
  // Restores parameters, optimiser state (zero moments and steps when the checkpoint has
  // none) and counters from a checkpoint of this network (std::invalid_argument for
  // another architecture).
  void RestoreCheckpoint(const Checkpoint& checkpoint, const nn::ActorCriticConfig& net);

 private:
  nn::ActorCriticLayout layout_;
  nn::AdamConfig adam_;
  std::atomic<double> lr_;
  std::vector<float> params_;
  std::vector<nn::AdamState> adam_states_;  // one per tensor
  mutable std::vector<std::unique_ptr<std::mutex>> locks_;
  std::atomic<int64_t> updates_{0}, env_steps_{0}, episodes_{0};
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_GLOBAL_NETWORK_H_
