// What the trainer's updates saw between two learning-curve rows (docs/training.md,
// "Training logs"): the worker threads add each rollout's loss terms, gradient norm and
// collisions; the trainer drains the per-robot-step means into the curve row. Thread-safe.
#ifndef DEEPIG_A3C_TRAINING_STATS_H_
#define DEEPIG_A3C_TRAINING_STATS_H_

#include <cstdint>
#include <mutex>

#include "deepig/a3c/gradient_worker.h"

namespace deepig::a3c {

struct StatsSummary {
  int64_t updates = 0;      // rollouts summarised (with several epochs: their first epochs)
  int64_t robot_steps = 0;  // their robot-steps
  // Means per robot-step (0 when there were none).
  double policy_loss = 0.0;     // -log pi(a|s) * advantage
  double value_loss = 0.0;      // 0.5 (R - V)^2
  double entropy = 0.0;         // H(pi(.|s)), nats (log 4 = 1.386 is uniform)
  double value_error = 0.0;     // |R - V|
  double mean_reward = 0.0;     // clipped reward before reward_scale
  double collision_rate = 0.0;  // robot-steps with a collision
  double grad_norm = 0.0;       // mean per update, before clipping
  double unsafe_mass = 0.0;     // pi's probability on unsafe moves (avoidance.h)
  double teacher_prob = 0.0;    // pi's probability on the teacher's move (imitation.h)
};

class TrainingStats {
 public:
  void Add(const RolloutResult& r);
  // The summary since the last Drain, and starts over.
  StatsSummary Drain();

 private:
  std::mutex mu_;
  nn::A3cStats sums_;
  int64_t updates_ = 0;
  int64_t collisions_ = 0;
  double grad_norm_sum_ = 0.0;
  double unsafe_sum_ = 0.0;
  double teacher_sum_ = 0.0;
};

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_TRAINING_STATS_H_
