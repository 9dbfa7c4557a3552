#include "deepig/env/episode_recorder.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace deepig {
namespace {

enum { kUp = 0, kLeft = 1, kDown = 2, kRight = 3 };

Config TwoByTwo(int nt) {
  Config c;
  c.rows = 2;
  c.cols = 2;
  c.nt = nt;
  c.obs_height = 6;
  c.obs_width = 6;
  return c;
}

Grid Ramp() {
  Grid g(2, 2);
  g << 0.0, 1.0, 2.0, 3.0;
  return g;
}

TEST(EpisodeRecorderTest, RecordsCurveCoverStepAndCounts) {
  const Config config = TwoByTwo(5);
  World world(config);
  world.ResetTo(Ramp(), {{0, 0}});
  EpisodeRecorder recorder(config, nullptr);
  EpisodeBatch out;
  out.Allocate(2, config.nt, false);
  recorder.Begin(world);
  // (0,0) -> (0,1) -> (1,1) -> (1,0): every cell measured at t = 3.
  for (int a : {kRight, kDown, kLeft, kUp, kRight}) {
    world.Step(&a);
    recorder.Step(world);
  }
  recorder.Finish(world, 1, &out);
  EXPECT_EQ(out.cover_step[1], 3);
  EXPECT_EQ(out.cover_step[0], -1);  // untouched row
  EXPECT_DOUBLE_EQ(out.auc[1], world.auc());
  EXPECT_DOUBLE_EQ(out.coverage[1], 1.0);
  EXPECT_EQ(out.collisions[1], 0);
  for (int t = 0; t <= config.nt; ++t) {
    EXPECT_DOUBLE_EQ(out.nrmse[6 + t], world.nrmse_history()[t]);
  }
  EXPECT_DOUBLE_EQ(out.nrmse[6 + 5], 0.0);  // the full map is exact (no noise)
  EXPECT_TRUE(out.entropy.empty());
}

TEST(EpisodeRecorderTest, NeverCoveredIsMinusOne) {
  const Config config = TwoByTwo(3);
  World world(config);
  world.ResetTo(Ramp(), {{0, 0}});
  EpisodeRecorder recorder(config, nullptr);
  EpisodeBatch out;
  out.Allocate(1, config.nt, false);
  recorder.Begin(world);
  for (int a : {kRight, kLeft, kRight}) {
    world.Step(&a);
    recorder.Step(world);
  }
  recorder.Finish(world, 0, &out);
  EXPECT_EQ(out.cover_step[0], -1);
  EXPECT_DOUBLE_EQ(out.coverage[0], 0.5);
}

TEST(EpisodeRecorderTest, EntropyMatchesAGpConditionedByHand) {
  const Config config = TwoByTwo(2);
  const gp::Hyper hyper{1.5, 1.0, 0.1};
  World world(config);
  world.ResetTo(Ramp(), {{0, 0}});
  EpisodeRecorder recorder(config, &hyper);
  EpisodeBatch out;
  out.Allocate(1, config.nt, true);
  recorder.Begin(world);
  int a = kRight;
  world.Step(&a);
  recorder.Step(world);
  world.Step(&a);  // off the grid: stays on (0,1) and measures it again
  recorder.Step(world);
  recorder.Finish(world, 0, &out);

  gp::GridGp by_hand(2, 2, hyper, 3);
  by_hand.Add(0, 0.0);
  EXPECT_DOUBLE_EQ(out.entropy[0], by_hand.Entropy());
  by_hand.Add(1, 1.0);
  EXPECT_DOUBLE_EQ(out.entropy[1], by_hand.Entropy());
  by_hand.Add(1, 1.0);
  EXPECT_DOUBLE_EQ(out.entropy[2], by_hand.Entropy());
  EXPECT_LT(out.entropy[2], out.entropy[1]);  // a repeat still reduces the noise
  EXPECT_LT(out.entropy[1], out.entropy[0]);
}

TEST(EpisodeRecorderTest, RejectsMisuse) {
  const Config config = TwoByTwo(2);
  World world(config);
  EpisodeRecorder recorder(config, nullptr);
  EXPECT_THROW(recorder.Begin(world), std::logic_error);  // before any reset
  world.ResetTo(Ramp(), {{0, 0}});
  recorder.Begin(world);
  EpisodeBatch out;
  out.Allocate(1, config.nt, false);
  EXPECT_THROW(recorder.Finish(world, 0, &out), std::logic_error);  // not finished
  EpisodeBatch wrong;
  wrong.Allocate(1, config.nt + 1, false);
  EXPECT_THROW(recorder.Finish(world, 0, &wrong), std::invalid_argument);
  const gp::Hyper bad{-1.0, 1.0, 0.1};
  EXPECT_THROW(EpisodeRecorder(config, &bad), std::invalid_argument);
}

}  // namespace
}  // namespace deepig
