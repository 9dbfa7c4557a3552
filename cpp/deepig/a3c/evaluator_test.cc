#include "deepig/a3c/evaluator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "deepig/a3c/test_support.h"

namespace deepig::a3c {
namespace {

using testing::RandomPolicy;

Config SmallTask(int robots) {
  Config c;
  c.rows = 6;
  c.cols = 6;
  c.nt = 12;
  c.num_robots = robots;
  c.eta = 1.0;
  c.obs_height = 16;
  c.obs_width = 16;
  return c;
}

TEST(EvaluatorTest, ResultsDoNotDependOnTheThreadCount) {
  const Config c = SmallTask(2);
  const Policy policy = RandomPolicy(c);
  const std::vector<uint64_t> seeds = EvalSeeds(2 * kEvalBatch + 3, 100);
  for (bool greedy : {true, false}) {
    const EpisodeBatch one = EvaluateEpisodes(policy, c, seeds, greedy, 5, 1);
    const EpisodeBatch three = EvaluateEpisodes(policy, c, seeds, greedy, 5, 3);
    EXPECT_EQ(one.nrmse, three.nrmse);
    EXPECT_EQ(one.collisions, three.collisions);
    EXPECT_EQ(one.cover_step, three.cover_step);
  }
  // Sampling differs from greedy, and a sampled episode depends on its own seed only.
  const EpisodeBatch greedy = EvaluateEpisodes(policy, c, seeds, true, 5, 1);
  const EpisodeBatch sampled = EvaluateEpisodes(policy, c, seeds, false, 5, 1);
  EXPECT_NE(greedy.auc, sampled.auc);
  const std::vector<uint64_t> last(seeds.end() - 1, seeds.end());
  const EpisodeBatch alone = EvaluateEpisodes(policy, c, last, false, 5, 1);
  EXPECT_EQ(alone.auc[0], sampled.auc.back());
}

TEST(EvaluatorTest, EpisodesEqualASingleWorldDrivenByHand) {
  const Config c = SmallTask(2);
  const Policy policy = RandomPolicy(c);
  const std::vector<uint64_t> seeds = EvalSeeds(3, 42);
  const EpisodeBatch batch = EvaluateEpisodes(policy, c, seeds, true, 0, 2);
  for (int e = 0; e < 3; ++e) {
    World world(c);
    world.Reset(seeds[e]);
    const size_t plane = static_cast<size_t>(c.obs_height) * c.obs_width;
    std::vector<float> obs(2 * plane), h(2 * 256, 0.0f), cs(2 * 256, 0.0f);
    int actions[2];
    for (int t = 0; t < c.nt; ++t) {
      world.RenderObservations(obs.data());
      policy.Act(2, obs.data(), h.data(), cs.data(), true, nullptr, actions);
      world.Step(actions);
    }
    EXPECT_DOUBLE_EQ(batch.auc[e], world.auc());
    EXPECT_EQ(batch.collisions[e], world.collisions());
    for (int t = 0; t <= c.nt; ++t) {
      EXPECT_DOUBLE_EQ(batch.nrmse[static_cast<size_t>(e) * (c.nt + 1) + t],
                       world.nrmse_history()[t]);
    }
  }
  const EvalResult summary = Evaluate(policy, c, seeds, true);
  double mean = 0.0;
  for (double a : batch.auc) mean += a / 3;
  EXPECT_NEAR(summary.mean_auc, mean, 1e-12);
  EXPECT_EQ(summary.auc, batch.auc);
}

TEST(EvaluatorTest, RecordsEntropyAndRejectsBadInput) {
  const Config c = SmallTask(1);
  const Policy policy = RandomPolicy(c);
  const gp::Hyper hyper{2.0, 1.0, 0.1};
  const EpisodeBatch e = EvaluateEpisodes(policy, c, EvalSeeds(2, 1), true, 0, 1, &hyper);
  ASSERT_EQ(e.entropy.size(), 2u * (c.nt + 1));
  EXPECT_LT(e.entropy[c.nt], e.entropy[0]);
  EXPECT_THROW(EvaluateEpisodes(policy, c, EvalSeeds(2, 1), true, 0, 0), std::invalid_argument);
  Config wrong = c;
  wrong.obs_height = 42;
  EXPECT_THROW(EvaluateEpisodes(policy, wrong, EvalSeeds(2, 1), true), std::invalid_argument);
  const gp::Hyper bad{0.0, 1.0, 0.1};
  EXPECT_THROW(EvaluateEpisodes(policy, c, EvalSeeds(2, 1), true, 0, 1, &bad),
               std::invalid_argument);
  EXPECT_EQ(EvaluateEpisodes(policy, c, {}, true).num_episodes, 0);
}

}  // namespace
}  // namespace deepig::a3c
