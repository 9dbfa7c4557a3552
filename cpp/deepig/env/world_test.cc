#include "deepig/env/world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace deepig {
namespace {

Config Small(int rows, int cols, int robots) {
  Config c;
  c.rows = rows;
  c.cols = cols;
  c.num_robots = robots;
  c.obs_height = 9;
  c.obs_width = 9;
  return c;
}

Grid Ramp(int rows, int cols) {
  Grid g(rows, cols);
  for (int i = 0; i < g.size(); ++i) g.data()[i] = i;
  return g;
}

enum { kUp = 0, kLeft = 1, kDown = 2, kRight = 3 };

TEST(WorldTest, MovesAtTheEdgesStay) {
  World w(Small(3, 3, 1));
  w.ResetTo(Ramp(3, 3), {{0, 0}});
  int a = kUp;
  w.Step(&a);
  EXPECT_EQ(w.positions()[0], (Cell{0, 0}));
  a = kLeft;
  w.Step(&a);
  EXPECT_EQ(w.positions()[0], (Cell{0, 0}));
  a = kDown;
  w.Step(&a);
  EXPECT_EQ(w.positions()[0], (Cell{1, 0}));
  a = kRight;
  w.Step(&a);
  w.Step(&a);
  w.Step(&a);
  EXPECT_EQ(w.positions()[0], (Cell{1, 2}));
  a = kDown;
  w.Step(&a);
  w.Step(&a);
  EXPECT_EQ(w.positions()[0], (Cell{2, 2}));
  // Repeated measurements of the same cell are counted.
  EXPECT_EQ(w.estimate().counts()[0], 3);
  EXPECT_EQ(w.estimate().counts()[8], 2);
}

TEST(WorldTest, NrmseAndIndividualRewardByHand) {
  // P = 0..8 on 3x3, phi = -0.5: sse_phi = sum (i + 0.5)^2 = 242.25.
  World w(Small(3, 3, 2));
  w.ResetTo(Ramp(3, 3), {{0, 0}, {2, 2}});
  // Measured 0 and 8 exactly: sse = 242.25 - 0.25 - 72.25 = 169.75.
  const double e0 = std::sqrt(169.75 / 242.25);
  EXPECT_NEAR(w.nrmse(), e0, 1e-15);
  const int a[2] = {kRight, kUp};  // robot 0 -> (0,1) value 1, robot 1 -> (1,2) value 5
  w.Step(a);
  const double e0only = std::sqrt((169.75 - 2.25) / 242.25);
  const double e1only = std::sqrt((169.75 - 30.25) / 242.25);
  const double e1 = std::sqrt((169.75 - 2.25 - 30.25) / 242.25);
  EXPECT_NEAR(w.rewards()[0], e0 - e0only, 1e-6);
  EXPECT_NEAR(w.rewards()[1], e0 - e1only, 1e-6);
  EXPECT_NEAR(w.nrmse(), e1, 1e-15);
  EXPECT_NEAR(w.auc(), e1, 1e-15);
  EXPECT_EQ(w.t(), 1);
  EXPECT_NEAR(w.coverage(), 4.0 / 9.0, 1e-15);
}

TEST(WorldTest, TeamRewardIsTheTeamsErrorReduction) {
  Config c = Small(3, 3, 2);
  c.reward_mode = "team";
  World w(c);
  w.ResetTo(Ramp(3, 3), {{0, 0}, {2, 2}});
  const int a[2] = {kRight, kUp};
  w.Step(a);
  const double want = std::sqrt(169.75 / 242.25) - std::sqrt(137.25 / 242.25);
  EXPECT_NEAR(w.rewards()[0], want, 1e-6);
  EXPECT_NEAR(w.rewards()[1], want, 1e-6);
}

TEST(WorldTest, AucWeightedRewardScalesStepTByTheStepsLeft) {
  // nt = 4 on the ramp: step t pays (4 - t + 1) / 4 of the plain IG reward, and the
  // weighted return is e_0 - AUC / nt when no gain is clipped (moves onto new cells).
  Config plain = Small(3, 3, 1);
  plain.nt = 4;
  Config weighted = plain;
  weighted.auc_weighted_reward = true;
  World a(plain), b(weighted);
  a.ResetTo(Ramp(3, 3), {{0, 0}});
  b.ResetTo(Ramp(3, 3), {{0, 0}});
  const double e0 = b.nrmse();
  const int moves[4] = {kRight, kRight, kDown, kLeft};
  double ret = 0.0;
  for (int t = 1; t <= 4; ++t) {
    a.Step(&moves[t - 1]);
    b.Step(&moves[t - 1]);
    ASSERT_GT(a.rewards()[0], 0.0f);
    EXPECT_NEAR(b.rewards()[0], static_cast<double>(a.rewards()[0]) * (4 - t + 1) / 4.0, 1e-7);
    ret += b.rewards()[0];
  }
  EXPECT_NEAR(ret, e0 - b.auc() / 4.0, 1e-6);
  // The coverage bonus is part of the weighted reward: (IG + bonus, at most 1) x weight.
  plain.coverage_bonus = weighted.coverage_bonus = 0.25;
  World c(plain), d(weighted);
  c.ResetTo(Ramp(3, 3), {{0, 0}});
  d.ResetTo(Ramp(3, 3), {{0, 0}});
  for (int t = 1; t <= 2; ++t) {
    c.Step(&moves[t - 1]);
    d.Step(&moves[t - 1]);
    ASSERT_GT(c.rewards()[0], 0.25f);
    EXPECT_NEAR(d.rewards()[0], static_cast<double>(c.rewards()[0]) * (4 - t + 1) / 4.0, 1e-7);
  }
  // A collision's -1 is not weighted.
  Config two = Small(3, 3, 2);
  two.nt = 4;
  two.auc_weighted_reward = true;
  World w(two);
  w.ResetTo(Ramp(3, 3), {{0, 1}, {1, 0}});
  const int apart[2] = {kRight, kUp};  // to (0,2) and (0,0)
  w.Step(apart);
  ASSERT_FALSE(w.collided()[0]);
  const int meet[2] = {kLeft, kRight};  // both onto (0,1) at step 2 (weight 3/4)
  w.Step(meet);
  ASSERT_TRUE(w.collided()[0]);
  EXPECT_EQ(w.rewards()[0], -1.0f);
  EXPECT_EQ(w.rewards()[1], -1.0f);
}

TEST(WorldTest, RevisitEarnsZeroAndRewardIsClippedAtZero) {
  Config c = Small(1, 3, 1);
  c.noise_std = 1.0;  // noisy repeats can make the estimate worse: the clip keeps r >= 0
  World w(c);
  w.Reset(9);
  int a = kLeft;
  for (int t = 0; t < 40; ++t) {
    w.Step(&a);
    EXPECT_GE(w.rewards()[0], 0.0f);
    EXPECT_LE(w.rewards()[0], 1.0f);
  }
}

TEST(WorldTest, CollisionGivesMinusOneToBothAndCountsBothMeasurements) {
  World w(Small(3, 3, 2));
  w.ResetTo(Ramp(3, 3), {{0, 1}, {1, 0}});
  const int a[2] = {kDown, kRight};  // both onto (1,1)
  w.Step(a);
  EXPECT_EQ(w.rewards()[0], -1.0f);
  EXPECT_EQ(w.rewards()[1], -1.0f);
  EXPECT_TRUE(w.collided()[0]);
  EXPECT_TRUE(w.collided()[1]);
  EXPECT_EQ(w.collisions(), 2);
  EXPECT_EQ(w.estimate().counts()[4], 2);
  // Swapping places is not a collision at eta = 0.
  w.ResetTo(Ramp(3, 3), {{0, 0}, {0, 1}});
  const int swap[2] = {kRight, kLeft};
  w.Step(swap);
  EXPECT_FALSE(w.collided()[0]);
  EXPECT_GE(w.rewards()[0], 0.0f);
}

TEST(WorldTest, CollisionPenaltyReplacesTheRewardOfBothRobots) {
  for (const double penalty : {0.0, 0.25, 4.0}) {
    Config c = Small(3, 3, 3);
    c.collision_penalty = penalty;
    c.coverage_bonus = 0.1;
    World w(c);
    w.ResetTo(Ramp(3, 3), {{0, 1}, {1, 0}, {2, 2}});
    const int a[3] = {kDown, kRight, kUp};  // robots 0 and 1 onto (1,1); robot 2 to (1,2)
    w.Step(a);
    EXPECT_EQ(w.rewards()[0], static_cast<float>(-penalty));
    EXPECT_EQ(w.rewards()[1], static_cast<float>(-penalty));
    EXPECT_GT(w.rewards()[2], 0.0f);  // a new cell: IG plus the coverage bonus
    EXPECT_EQ(w.collisions(), 2);
  }
}

TEST(WorldTest, CollisionDistanceUsesDeltaAndEta) {
  Config c = Small(3, 3, 2);
  c.delta = 0.5;
  c.eta = 1.0;  // 2 cells
  World w(c);
  w.ResetTo(Ramp(3, 3), {{0, 0}, {2, 2}});
  const int stay[2] = {kUp, kDown};  // both bump into the edge: distance sqrt(8)*0.5 > 1
  w.Step(stay);
  EXPECT_FALSE(w.collided()[0]);
  const int closer[2] = {kRight, kUp};  // (0,1) and (1,2): distance sqrt(2)*0.5 <= 1
  w.Step(closer);
  EXPECT_TRUE(w.collided()[0]);
  EXPECT_TRUE(w.collided()[1]);
}

TEST(WorldTest, TruncationAfterNtAndBadActionsLeaveStateUnchanged) {
  Config c = Small(3, 3, 1);
  c.nt = 3;
  World w(c);
  int a = 0;
  EXPECT_THROW(w.Step(&a), std::logic_error);  // before reset
  w.Reset(1);
  int bad = 4;
  EXPECT_THROW(w.Step(&bad), std::invalid_argument);
  bad = -1;
  EXPECT_THROW(w.Step(&bad), std::invalid_argument);
  EXPECT_EQ(w.t(), 0);
  for (int t = 0; t < 3; ++t) {
    EXPECT_FALSE(w.truncated());
    w.Step(&a);
  }
  EXPECT_TRUE(w.truncated());
  const Cell before = w.positions()[0];
  EXPECT_THROW(w.Step(&a), std::logic_error);
  EXPECT_EQ(w.t(), 3);
  EXPECT_EQ(w.positions()[0], before);
  w.Reset();
  EXPECT_EQ(w.t(), 0);
}

TEST(WorldTest, ResetStartsOnDistinctCellsAndSeedsReproduce) {
  Config c = Small(3, 3, 9);  // every cell taken
  World a(c), b(c);
  a.Reset(17);
  b.Reset(17);
  std::vector<int> seen(9, 0);
  for (int m = 0; m < 9; ++m) {
    EXPECT_EQ(a.positions()[m], b.positions()[m]);
    ++seen[a.positions()[m].row * 3 + a.positions()[m].col];
  }
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_TRUE(a.field() == b.field());
  EXPECT_EQ(a.coverage(), 1.0);
  EXPECT_NEAR(a.nrmse(), 0.0, 1e-15);
}

Config SequentialDataset(int rasters) {
  Config c = Small(2, 2, 1);
  c.generator = "dataset";
  c.dataset_order = "sequential";
  auto stack = std::make_shared<std::vector<Grid>>();
  for (int k = 0; k < rasters; ++k) stack->push_back(Ramp(2, 2) * (k + 1));
  c.dataset = stack;
  return c;
}

TEST(WorldTest, SequentialDatasetOrderFollowsTheSeedThenCycles) {
  Config c = SequentialDataset(3);
  World w(c);
  w.Reset(7);  // 7 mod 3
  EXPECT_EQ(w.field_index(), 1);
  w.Reset();  // continuing the stream: the next raster
  EXPECT_EQ(w.field_index(), 2);
  w.Reset();
  EXPECT_EQ(w.field_index(), 0);
  w.Reset(3);
  EXPECT_EQ(w.field_index(), 0);
  // A stride (a VecEnv of B worlds sets B) moves B rasters on per continuing reset.
  w.set_dataset_stride(2);
  w.Reset(0);
  w.Reset();
  EXPECT_EQ(w.field_index(), 2);
  w.Reset();
  EXPECT_EQ(w.field_index(), 1);
  // A fresh world starts at its config's seed.
  c.seed = 5;
  World fresh(c);
  fresh.Reset();
  EXPECT_EQ(fresh.field_index(), 2);
  // Random order reports the raster it drew; ResetTo reports none.
  c.dataset_order = "random";
  World random(c);
  random.Reset(7);
  EXPECT_GE(random.field_index(), 0);
  EXPECT_LT(random.field_index(), 3);
  random.ResetTo(Ramp(2, 2), {{0, 0}});
  EXPECT_EQ(random.field_index(), -1);
  World boxes(Small(3, 3, 1));
  boxes.Reset(1);
  EXPECT_EQ(boxes.field_index(), -1);
}

TEST(WorldTest, ResetToRejectsBadStarts) {
  World w(Small(3, 3, 2));
  EXPECT_THROW(w.ResetTo(Ramp(3, 3), {{0, 0}, {0, 0}}), std::invalid_argument);
  EXPECT_THROW(w.ResetTo(Ramp(3, 3), {{0, 0}, {3, 0}}), std::invalid_argument);
  EXPECT_THROW(w.ResetTo(Ramp(3, 3), {{0, 0}}), std::invalid_argument);
  EXPECT_THROW(w.ResetTo(Ramp(2, 3), {{0, 0}, {1, 1}}), std::invalid_argument);
}

TEST(WorldTest, ObservationsShowMeasurementsAndRobots) {
  World w(Small(3, 3, 2));
  w.ResetTo(Ramp(3, 3), {{0, 0}, {2, 2}});
  std::vector<float> obs(2 * 81);
  w.RenderObservations(obs.data());
  // Cell (1,1) unmeasured: blank. Cell (0,0) row 2 shows the lowest colour.
  EXPECT_EQ(obs[4 * 9 + 4], 1.0f);
  EXPECT_EQ(obs[0], 0.0f);          // observer's bar
  EXPECT_LT(obs[2 * 9 + 0], 0.2f);  // viridis' darkest gray is 30/255
  EXPECT_EQ(obs[81 + 0], 0.0f);     // robot 1 sees robot 0 as a vertical bar
  EXPECT_EQ(obs[81 + 2 * 9 + 2], obs[2 * 9 + 2]);
}

}  // namespace
}  // namespace deepig
