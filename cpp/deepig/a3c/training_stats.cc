#include "deepig/a3c/training_stats.h"

namespace deepig::a3c {

void TrainingStats::Add(const RolloutResult& r) {
  std::lock_guard<std::mutex> lock(mu_);
  sums_.policy_loss += r.stats.policy_loss;
  sums_.value_loss += r.stats.value_loss;
  sums_.entropy += r.stats.entropy;
  sums_.abs_value_error += r.stats.abs_value_error;
  sums_.reward += r.stats.reward;
  sums_.count += r.stats.count;
  collisions_ += r.collisions;
  grad_norm_sum_ += r.grad_norm;
  unsafe_sum_ += r.unsafe_mass;
  teacher_sum_ += r.teacher_prob;
  ++updates_;
}

StatsSummary TrainingStats::Drain() {
  std::lock_guard<std::mutex> lock(mu_);
  StatsSummary s;
  s.updates = updates_;
  s.robot_steps = sums_.count;
  if (sums_.count > 0) {
    const double n = static_cast<double>(sums_.count);
    s.policy_loss = sums_.policy_loss / n;
    s.value_loss = sums_.value_loss / n;
    s.entropy = sums_.entropy / n;
    s.value_error = sums_.abs_value_error / n;
    s.mean_reward = sums_.reward / n;
    s.collision_rate = static_cast<double>(collisions_) / n;
    s.unsafe_mass = unsafe_sum_ / n;
    s.teacher_prob = teacher_sum_ / n;
  }
  if (updates_ > 0) s.grad_norm = grad_norm_sum_ / static_cast<double>(updates_);
  sums_ = nn::A3cStats();
  updates_ = 0;
  collisions_ = 0;
  grad_norm_sum_ = 0.0;
  unsafe_sum_ = 0.0;
  teacher_sum_ = 0.0;
  return s;
}

}  // namespace deepig::a3c
