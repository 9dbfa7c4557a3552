#include "deepig/env/vec_env.h"

#include <gtest/gtest.h>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace deepig {
namespace {

TEST(VecEnvTest, RefusesBatchesBeyondTheMemoryLimitBeforeAllocating) {
  Config c;
  const int too_many = 1'000'000;  // ~30 GB of worlds and buffers
  EXPECT_GT(VecEnv::BytesNeeded(c, too_many), VecEnv::MemoryLimit());
  try {
    VecEnv v(c, too_many, 2);
    FAIL() << "accepted a batch beyond the memory limit";
  } catch (const std::length_error& e) {
    EXPECT_NE(std::string(e.what()).find("num_envs"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("GB"), std::string::npos) << e.what();
  }
  VecEnv ok(c, 2, 1000);  // threads are capped, not refused
  EXPECT_EQ(ok.num_threads(), 2);
}

TEST(VecEnvTest, MatchesSingleWorldsForAnyThreadCount) {
  Config c;
  c.num_robots = 3;
  c.nt = 25;
  c.noise_std = 0.1;
  const int b = 5;
  Rng action_rng(99);
  std::vector<int> actions(static_cast<size_t>(60) * b * 3);
  for (int& a : actions) a = static_cast<int>(action_rng.UniformInt(0, 3));

  std::vector<std::vector<float>> obs_by_threads;
  for (int threads : {1, 2, 4}) {
    VecEnv v(c, b, threads);
    v.Reset(1000);
    std::vector<World> singles;
    for (int i = 0; i < b; ++i) {
      singles.emplace_back(c);
      singles.back().Reset(1000 + i);
    }
    std::vector<float> single_obs(3 * v.obs_plane());
    std::vector<float> all;
    for (int t = 0; t < 60; ++t) {
      v.Step(actions.data() + t * b * 3);
      for (int i = 0; i < b; ++i) {
        World& s = singles[i];
        s.Step(actions.data() + (t * b + i) * 3);
        ASSERT_EQ(v.nrmse()[i], s.nrmse());
        for (int m = 0; m < 3; ++m) ASSERT_EQ(v.rewards()[i * 3 + m], s.rewards()[m]);
        ASSERT_EQ(v.truncated()[i] != 0, s.truncated());
        if (s.truncated()) {
          ASSERT_EQ(v.episode_auc()[i], s.auc());
          s.RenderObservations(single_obs.data());
          ASSERT_EQ(0,
                    std::memcmp(single_obs.data(), &v.final_observations()[i * 3 * v.obs_plane()],
                                single_obs.size() * sizeof(float)));
          s.Reset();
        }
        s.RenderObservations(single_obs.data());
        ASSERT_EQ(0, std::memcmp(single_obs.data(), &v.observations()[i * 3 * v.obs_plane()],
                                 single_obs.size() * sizeof(float)));
      }
      all.insert(all.end(), v.observations().begin(), v.observations().end());
    }
    obs_by_threads.push_back(all);
  }
  EXPECT_TRUE(obs_by_threads[0] == obs_by_threads[1]);
  EXPECT_TRUE(obs_by_threads[0] == obs_by_threads[2]);
}

TEST(VecEnvTest, BadActionsAndNoAutoresetLeaveStateUnchanged) {
  Config c;
  c.nt = 2;
  VecEnv v(c, 2, 2, /*autoreset=*/false);
  std::vector<int> ok = {0, 1};
  EXPECT_THROW(v.Step(ok.data()), std::logic_error);  // before reset
  v.Reset(3);
  const std::vector<float> before = v.observations();
  std::vector<int> bad = {0, 7};
  EXPECT_THROW(v.Step(bad.data()), std::invalid_argument);
  EXPECT_TRUE(before == v.observations());
  EXPECT_EQ(v.world(0).t(), 0);
  v.Step(ok.data());
  v.Step(ok.data());
  EXPECT_TRUE(v.truncated()[0]);
  EXPECT_THROW(v.Step(ok.data()), std::logic_error);
  EXPECT_EQ(v.world(1).t(), 2);
}

}  // namespace
}  // namespace deepig
