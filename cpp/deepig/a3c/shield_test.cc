#include "deepig/a3c/shield.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "deepig/a3c/evaluator.h"
#include "deepig/a3c/test_support.h"
#include "deepig/env/world.h"

namespace deepig::a3c {
namespace {

using testing::Grid;

// log pi for one robot from unnormalised preferences.
std::vector<float> LogSoftmax(const std::vector<double>& p) {
  double z = 0.0;
  for (double v : p) z += v;
  std::vector<float> out;
  for (double v : p) out.push_back(static_cast<float>(std::log(v / z)));
  return out;
}

std::vector<float> Concat(const std::vector<std::vector<float>>& rows) {
  std::vector<float> out;
  for (const auto& r : rows) out.insert(out.end(), r.begin(), r.end());
  return out;
}

// log pi for two robots, from each one's unnormalised preferences.
std::vector<float> TwoRobots(const std::vector<double>& robot0, const std::vector<double>& robot1) {
  return Concat({LogSoftmax(robot0), LogSoftmax(robot1)});
}

// Two robots in row 2 with the cell (2,2) between them: most tests below set robot 0
// moving right and robot 1 left, onto that cell.
std::vector<Cell> Facing() { return {{2, 1}, {2, 3}}; }

TEST(ShieldTest, TheHigherRankGivesWayWithItsNextBestMove) {
  // Robots at (2,1) and (2,3) both choose the cell (2,2): robot 0 right, robot 1 left.
  const Config c = Grid(2);
  const std::vector<Cell> pos = Facing();
  // Robot 1 prefers left (1), then down (2), then up (0), then right (3).
  const std::vector<float> lp = TwoRobots({0.1, 0.1, 0.1, 0.7}, {0.2, 0.4, 0.3, 0.1});
  int actions[2] = {3, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, /*greedy=*/true, nullptr, actions), 1);
  EXPECT_EQ(actions[0], 3);  // robot 0 decides first and keeps its move
  EXPECT_EQ(actions[1], 2);  // robot 1's most probable clear move: down
}

TEST(ShieldTest, ClearMovesAndSwapsAreKept) {
  // Swapping two cells is not a collision (they never share a cell after the step).
  const Config c = Grid(2);
  const std::vector<Cell> pos = {{2, 1}, {2, 2}};
  const std::vector<float> lp = TwoRobots({0.25, 0.25, 0.25, 0.25}, {0.25, 0.25, 0.25, 0.25});
  int actions[2] = {3, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, actions), 0);
  EXPECT_EQ(actions[0], 3);
  EXPECT_EQ(actions[1], 1);
}

TEST(ShieldTest, AStayingMoveOntoAClaimedCellIsReplaced) {
  // Robot 1 in the corner (0,0): up and left leave the grid and keep it on (0,0), which
  // robot 0 (at (0,1), moving left) claims; down and right are clear.
  const Config c = Grid(2);
  const std::vector<Cell> pos = {{0, 1}, {0, 0}};
  const std::vector<float> lp = TwoRobots({0.1, 0.7, 0.1, 0.1}, {0.6, 0.3, 0.06, 0.04});
  int actions[2] = {1, 0};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, actions), 1);
  EXPECT_EQ(actions[1], 2);  // down to (1,0); right is (0,1), clear too but less probable
}

TEST(ShieldTest, ARobotWithNoClearMoveKeepsItsOwn) {
  // Robot 3 in the corner (0,0) reaches (0,0) (up, left: off the grid), (1,0) and (0,1).
  // Robot 0 claims (0,1), robot 1 (1,0) and robot 2 (0,0): robot 3 has no clear move.
  const Config c = Grid(4);
  const std::vector<Cell> pos = {{0, 2}, {2, 0}, {1, 0}, {0, 0}};
  const std::vector<float> u = LogSoftmax({0.25, 0.25, 0.25, 0.25});
  const std::vector<float> lp = Concat({u, u, u, u});
  int actions[4] = {1, 0, 0, 3};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, actions), 0);
  EXPECT_EQ(actions[0], 1);
  EXPECT_EQ(actions[1], 0);
  EXPECT_EQ(actions[2], 0);
  EXPECT_EQ(actions[3], 3);
  // With robot 1 heading elsewhere (right, to (2,1)), robot 3 takes (1,0).
  int freed[4] = {1, 3, 0, 3};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, freed), 1);
  EXPECT_EQ(freed[3], 2);
}

TEST(ShieldTest, TheCollisionDistanceIsTheWorlds) {
  // eta = 2 delta (the paper's lab): cells two apart in a line collide, a knight's move
  // (sqrt 5) does not.
  const Config c = Grid(2, 2.0);
  EXPECT_TRUE(World::WithinCollisionDistance(c, {0, 0}, {0, 2}));
  EXPECT_FALSE(World::WithinCollisionDistance(c, {0, 0}, {1, 2}));
  const std::vector<Cell> pos = {{2, 0}, {2, 4}};
  const std::vector<float> lp = TwoRobots({0.1, 0.1, 0.1, 0.7}, {0.3, 0.4, 0.2, 0.1});
  int actions[2] = {3, 1};  // (2,1) and (2,3): two apart, a collision at eta = 2
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, actions), 1);
  EXPECT_EQ(actions[1], 0);  // up to (1,4): sqrt(1 + 9) > 2
}

TEST(ShieldTest, SampledReplacementsFollowTheRenormalisedPolicy) {
  const Config c = Grid(2);
  const std::vector<Cell> pos = Facing();
  const std::vector<double> pref = {0.2, 0.5, 0.1, 0.2};  // robot 1: left is blocked
  const std::vector<float> lp = TwoRobots({0.1, 0.1, 0.1, 0.7}, pref);
  Rng rng(3);
  int counts[4] = {0, 0, 0, 0};
  const int draws = 40000;
  for (int i = 0; i < draws; ++i) {
    int actions[2] = {3, 1};
    ShieldActions(c, pos, lp.data(), 4, /*greedy=*/false, &rng, actions);
    ++counts[actions[1]];
  }
  EXPECT_EQ(counts[1], 0);
  // Up 0.2 / 0.5, down 0.1 / 0.5, right 0.2 / 0.5; chi-square with 2 degrees of freedom
  // below 13.8 (p = 0.001).
  double chi2 = 0.0;
  for (int a : {0, 2, 3}) {
    const double expected = draws * pref[static_cast<size_t>(a)] / 0.5;
    chi2 += (counts[a] - expected) * (counts[a] - expected) / expected;
  }
  EXPECT_LT(chi2, 13.8);
}

TEST(ShieldTest, TiesGoToTheFirstClearAction) {
  // Uniform policy: robot 1's blocked left move is replaced by up (0), the first of the
  // equally probable clear moves, as greedy ChooseAction breaks ties.
  const Config c = Grid(2);
  const std::vector<Cell> pos = Facing();
  const std::vector<float> u = LogSoftmax({0.25, 0.25, 0.25, 0.25});
  const std::vector<float> lp = Concat({u, u});
  int actions[2] = {3, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, actions), 1);
  EXPECT_EQ(actions[1], 0);
  // In the corner (0,0) with (0,1) and (1,0) claimed, up and left (both staying) tie:
  // up, the first.
  const std::vector<Cell> corner = {{0, 2}, {2, 0}, {0, 0}};
  const std::vector<float> lp3 = Concat({u, u, u});
  int acts[3] = {1, 0, 3};  // (0,1), (1,0); robot 2's right -> (0,1) is claimed
  EXPECT_EQ(ShieldActions(Grid(3), corner, lp3.data(), 4, true, nullptr, acts), 1);
  EXPECT_EQ(acts[2], 0);
}

TEST(ShieldTest, ThePositionsRuleGivesWayToEveryCellALowerRankCanReach) {
  // Robots at (2,1) and (2,3); robot 0 moves up to (1,1), robot 1 left to (2,2). Under
  // the intent rule that is clear (robot 0 claims only (1,1)); under the positions rule
  // robot 0 claims all it can reach, (1,1), (2,0), (3,1) and (2,2), so robot 1 gives way
  // with its most probable move whose cell none of these is: down to (3,3).
  const Config c = Grid(2);
  const std::vector<Cell> pos = Facing();
  const std::vector<float> lp = TwoRobots({0.7, 0.1, 0.1, 0.1}, {0.2, 0.4, 0.3, 0.1});
  int intent[2] = {0, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, intent, ShieldRule::kIntent), 0);
  EXPECT_EQ(intent[1], 1);
  int positions[2] = {0, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, positions, ShieldRule::kPositions),
            1);
  EXPECT_EQ(positions[0], 0);  // robot 0 never gives way
  EXPECT_EQ(positions[1], 2);
  // Robot 1 moving up to (1,3) lands on none of the cells robot 0 can reach: kept.
  int far[2] = {0, 0};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, far, ShieldRule::kPositions), 0);
  EXPECT_EQ(far[1], 0);
}

TEST(ShieldTest, UnderThePositionsRuleAGreedyRobotOnAnothersCellSamples) {
  // Robots 0 and 1 on one cell (after a collision) with the same policy: robot 1 can
  // reach only cells robot 0 claims, so it has no clear move. Under the intent rule it
  // gives way (robot 0 claims one cell); under the positions rule a greedy robot 1
  // samples its action from pi, so the two separate: over many draws its actions follow
  // pi, and without an rng it keeps its own.
  const Config c = Grid(2);
  const std::vector<Cell> pos = {{2, 2}, {2, 2}};
  const std::vector<double> pi = {0.1, 0.6, 0.2, 0.1};
  const std::vector<float> lp = Concat({LogSoftmax(pi), LogSoftmax(pi)});
  int intent[2] = {1, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, intent, ShieldRule::kIntent), 1);
  EXPECT_EQ(intent[1], 2);  // the next most probable move
  int kept[2] = {1, 1};
  EXPECT_EQ(ShieldActions(c, pos, lp.data(), 4, true, nullptr, kept, ShieldRule::kPositions), 0);
  EXPECT_EQ(kept[1], 1);
  Rng rng(3);
  const int draws = 20000;
  int counts[4] = {0, 0, 0, 0};
  for (int k = 0; k < draws; ++k) {
    int actions[2] = {1, 1};
    ShieldActions(c, pos, lp.data(), 4, true, &rng, actions, ShieldRule::kPositions);
    EXPECT_EQ(actions[0], 1);
    ++counts[actions[1]];
  }
  for (int a = 0; a < 4; ++a) {
    const double sd = std::sqrt(draws * pi[a] * (1 - pi[a]));
    EXPECT_NEAR(counts[a], draws * pi[a], 5 * sd) << "action " << a;
  }
}

TEST(ShieldTest, RuleNames) {
  EXPECT_EQ(ParseShieldRule("intent"), ShieldRule::kIntent);
  EXPECT_EQ(ParseShieldRule("positions"), ShieldRule::kPositions);
  EXPECT_STREQ(ShieldRuleName(ShieldRule::kPositions), "positions");
  EXPECT_STREQ(ShieldRuleName(ShieldRule::kIntent), "intent");
  EXPECT_THROW(ParseShieldRule("nearest"), std::invalid_argument);
  ASSERT_EQ(ShieldRuleNames().size(), 2u);
  for (const std::string& name : ShieldRuleNames()) {
    EXPECT_EQ(ShieldRuleName(ParseShieldRule(name)), name);
  }
}

TEST(ShieldTest, RejectsBadArguments) {
  const Config c = Grid(1);
  const std::vector<float> lp(5, -1.6f);
  int action = 0;
  EXPECT_THROW(ShieldActions(c, {{0, 0}}, lp.data(), 5, true, nullptr, &action),
               std::invalid_argument);
  int bad = 4;
  EXPECT_THROW(ShieldActions(c, {{0, 0}}, lp.data(), 4, true, nullptr, &bad),
               std::invalid_argument);
  EXPECT_THROW(ShieldActions(c, {{0, 0}}, lp.data(), 4, false, nullptr, &action),
               std::invalid_argument);
}

TEST(ShieldTest, ShieldedEvaluationsDoNotCollide) {
  // An untrained policy at four robots on a small grid collides often (2370 collision
  // robot-steps greedy, 392 sampled, over these 40 episodes); with the intent rule never
  // (every robot has a clear move whenever a free cell is next to it or under it). The
  // positions rule claims four cells per robot, so on this crowded grid a robot is
  // sometimes left with no clear move and keeps its own: far fewer collisions (272 and
  // 12), not none.
  Config c = Grid(4);
  c.rows = 6;
  c.cols = 6;
  c.nt = 30;
  c.obs_height = 16;
  c.obs_width = 16;
  const Policy policy = testing::RandomPolicy(c, 11);
  const std::vector<uint64_t> seeds = EvalSeeds(40, 500);
  for (bool greedy : {true, false}) {
    const EpisodeBatch plain = EvaluateEpisodes(policy, c, seeds, greedy, 9, 2);
    int plain_total = 0;
    for (int e = 0; e < 40; ++e) plain_total += plain.collisions[static_cast<size_t>(e)];
    EXPECT_GT(plain_total, 100) << "greedy=" << greedy;
    for (ShieldRule rule : {ShieldRule::kIntent, ShieldRule::kPositions}) {
      const EpisodeBatch shielded =
          EvaluateEpisodes(policy, c, seeds, greedy, 9, 2, nullptr, true, rule);
      int shielded_total = 0;
      for (int e = 0; e < 40; ++e) shielded_total += shielded.collisions[static_cast<size_t>(e)];
      if (rule == ShieldRule::kIntent) {
        EXPECT_EQ(shielded_total, 0) << "greedy=" << greedy;
      } else {
        EXPECT_LT(shielded_total * 5, plain_total) << "greedy=" << greedy;
      }
    }
  }
}

}  // namespace
}  // namespace deepig::a3c
