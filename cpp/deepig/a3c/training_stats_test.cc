#include "deepig/a3c/training_stats.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace deepig::a3c {
namespace {

RolloutResult Result(double scale, long long count, int collisions, double grad_norm) {
  RolloutResult r;
  r.stats.policy_loss = 1.0 * scale;
  r.stats.value_loss = 2.0 * scale;
  r.stats.entropy = 3.0 * scale;
  r.stats.abs_value_error = 4.0 * scale;
  r.stats.reward = 5.0 * scale;
  r.stats.count = count;
  r.collisions = collisions;
  r.grad_norm = grad_norm;
  r.unsafe_mass = 6.0 * scale;
  r.teacher_prob = 7.0 * scale;
  return r;
}

TEST(TrainingStatsTest, MeansPerRobotStepAndPerUpdateThenStartsOver) {
  TrainingStats stats;
  stats.Add(Result(1.0, 10, 1, 2.0));
  stats.Add(Result(3.0, 30, 3, 4.0));
  const StatsSummary s = stats.Drain();
  EXPECT_EQ(s.updates, 2);
  EXPECT_EQ(s.robot_steps, 40);
  // Sums 4, 8, 12, 16, 20, 24, 28 over 40 robot-steps; collisions 4 / 40; grad norms (2 + 4) / 2.
  EXPECT_DOUBLE_EQ(s.policy_loss, 0.1);
  EXPECT_DOUBLE_EQ(s.value_loss, 0.2);
  EXPECT_DOUBLE_EQ(s.entropy, 0.3);
  EXPECT_DOUBLE_EQ(s.value_error, 0.4);
  EXPECT_DOUBLE_EQ(s.mean_reward, 0.5);
  EXPECT_DOUBLE_EQ(s.collision_rate, 0.1);
  EXPECT_DOUBLE_EQ(s.grad_norm, 3.0);
  EXPECT_DOUBLE_EQ(s.unsafe_mass, 0.6);
  EXPECT_DOUBLE_EQ(s.teacher_prob, 0.7);
  const StatsSummary empty = stats.Drain();
  EXPECT_EQ(empty.updates, 0);
  EXPECT_EQ(empty.robot_steps, 0);
  EXPECT_EQ(empty.entropy, 0.0);
  EXPECT_EQ(empty.grad_norm, 0.0);
  EXPECT_EQ(empty.unsafe_mass, 0.0);
  EXPECT_EQ(empty.teacher_prob, 0.0);
}

TEST(TrainingStatsTest, ThreadsAddConcurrently) {
  TrainingStats stats;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&stats] {
      for (int i = 0; i < 1000; ++i) stats.Add(Result(1.0, 2, 0, 1.0));
    });
  }
  for (auto& t : threads) t.join();
  const StatsSummary s = stats.Drain();
  EXPECT_EQ(s.updates, 4000);
  EXPECT_EQ(s.robot_steps, 8000);
  EXPECT_DOUBLE_EQ(s.entropy, 1.5);
}

}  // namespace
}  // namespace deepig::a3c
