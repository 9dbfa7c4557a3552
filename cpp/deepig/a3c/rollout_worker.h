// One MR-A3C worker thread (paper Fig. 5): before each rollout it re-syncs the local copy
// of its GradientWorker (its basic units and network) from the global network; the
// GradientWorker runs the rollout and computes the clipped gradient of the sum of its
// robots' losses; the worker applies it with one shared-Adam update and counts the
// agent-steps and finished episodes. The re-sync before a rollout is fused into the
// previous rollout's update (GlobalNetwork::ApplyGradients with params_out: the local copy
// receives each tensor's parameters as that update leaves them); the first rollout copies.
#ifndef DEEPIG_A3C_ROLLOUT_WORKER_H_
#define DEEPIG_A3C_ROLLOUT_WORKER_H_

#include <atomic>

#include "deepig/a3c/global_network.h"
#include "deepig/a3c/gradient_worker.h"
#include "deepig/a3c/trainer_config.h"
#include "deepig/a3c/training_stats.h"

namespace deepig::a3c {

class RolloutWorker {
 public:
  // `stats` (may be null) receives every rollout's loss terms and gradient norm.
  RolloutWorker(const TrainerConfig& config, GlobalNetwork* global, int index,
                TrainingStats* stats = nullptr);

  // Runs rollouts until *stop is set.
  void Run(const std::atomic<bool>* stop);
  // One rollout and its update. Returns the agent-steps taken.
  int RunRollout();

  double last_loss() const { return last_loss_; }

 private:
  GlobalNetwork* global_;
  GradientWorker worker_;
  TrainingStats* stats_;
  double last_loss_ = 0.0;
  bool synced_ = false;  // the local copy holds the global parameters of our last update
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_ROLLOUT_WORKER_H_
