#include "deepig/plan/planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "deepig/env/vec_env.h"
#include "deepig/plan/evaluate.h"

namespace deepig::plan {
namespace {

Config SmallConfig(int rows, int cols, int robots) {
  Config c;
  c.rows = rows;
  c.cols = cols;
  c.num_robots = robots;
  c.obs_height = 2 * rows;
  c.obs_width = 2 * cols;
  return c;
}

PlannerOptions GpOptions(double l = 2.0) {
  PlannerOptions o;
  o.has_gp = true;
  o.gp = gp::Hyper{l, 1.0, 0.1};
  return o;
}

std::unique_ptr<Planner> Make(const std::string& name, const Config& c) {
  PlannerOptions o = GpOptions();
  o.seed = 7;
  return MakePlanner(name, c, o);
}

// Moves robot 0 of `world` along `actions` (other robots stay put by off-grid moves:
// only for single-robot worlds here).
void Drive(World* world, const std::vector<int>& actions) {
  for (int a : actions) world->Step(&a);
}

TEST(MeanderTest, CoversEmptyGridFromEveryCorner) {
  for (auto [rows, cols] : {std::pair{10, 10}, std::pair{4, 7}, std::pair{7, 3}}) {
    const Config c = SmallConfig(rows, cols, 1);
    const std::vector<Cell> corners = {{0, 0}, {0, cols - 1}, {rows - 1, 0}, {rows - 1, cols - 1}};
    for (const Cell& start : corners) {
      World w(c);
      w.ResetTo(Grid::Zero(rows, cols), {start});
      auto p = Make("meander", c);
      int a;
      for (int t = 1; t < rows * cols; ++t) {
        EXPECT_LT(w.coverage(), 1.0);
        p->Act(w, &a);
        w.Step(&a);
      }
      EXPECT_EQ(w.coverage(), 1.0)
          << rows << "x" << cols << " from " << start.row << "," << start.col;
      EXPECT_EQ(w.t(), rows * cols - 1);
    }
  }
}

TEST(MeanderTest, StripsSplitTheGrid) {
  // Two robots at the top-left corners of their strips cover 10x10 in 49 steps.
  const Config c = SmallConfig(10, 10, 2);
  World w(c);
  w.ResetTo(Grid::Zero(10, 10), {{5, 0}, {0, 9}});
  auto p = Make("meander", c);
  int a[2];
  for (int t = 1; t < 50; ++t) {
    EXPECT_LT(w.coverage(), 1.0);
    p->Act(w, a);
    w.Step(a);
  }
  EXPECT_EQ(w.coverage(), 1.0);
  EXPECT_EQ(w.collisions(), 0);
}

TEST(MeanderTest, WalksToNearestCornerFirst) {
  const Config c = SmallConfig(6, 6, 1);
  World w(c);
  w.ResetTo(Grid::Zero(6, 6), {{2, 4}});
  auto p = Make("meander", c);
  int a;
  p->Act(w, &a);
  EXPECT_EQ(a, 0);  // up: rows first, towards (0, 5)
  w.Step(&a);
  p->Act(w, &a);
  w.Step(&a);
  p->Act(w, &a);
  EXPECT_EQ(a, 3);  // then right
  w.Step(&a);
  EXPECT_EQ(w.positions()[0], (Cell{0, 5}));
  for (int t = 0; t < 35; ++t) {
    p->Act(w, &a);
    w.Step(&a);
  }
  EXPECT_EQ(w.coverage(), 1.0);
}

TEST(GpEntropyTest, LeavesAClusterOfMeasuredCells) {
  // Measured block rows 2..4 x cols 0..3 of a 7x7 grid; the robot ends on (3, 3): the
  // only unmeasured neighbour, (3, 4), has the largest variance.
  const Config c = SmallConfig(7, 7, 1);
  World w(c);
  w.ResetTo(Grid::Zero(7, 7), {{2, 0}});
  Drive(&w, {3, 3, 3, 2, 1, 1, 1, 2, 3, 3, 3, 0});  // snake through the block to (3, 3)
  ASSERT_EQ(w.positions()[0], (Cell{3, 3}));
  for (uint64_t seed = 0; seed < 5; ++seed) {
    auto p = Make("gp_entropy", c);
    p->Seed(seed);
    int a;
    p->Act(w, &a);
    EXPECT_EQ(a, 3);
  }
}

TEST(GpMiTest, PrefersCentralCellOverCorner) {
  // Robot on (0, 1) of 5x5: neighbours (0, 0) corner, (0, 2) edge, (1, 1) interior, all
  // at distance 1 from the one measured cell: equal sigma^2(y|A); the interior cell is
  // the most predictable from the rest, so it has the largest MI gain.
  const Config c = SmallConfig(5, 5, 1);
  for (uint64_t seed = 0; seed < 5; ++seed) {
    World w(c);
    w.ResetTo(Grid::Zero(5, 5), {{0, 1}});
    auto p = Make("gp_mi", c);
    p->Seed(seed);
    int a;
    p->Act(w, &a);
    EXPECT_EQ(a, 2);
  }
  // The entropy planner sees a three-way tie there and picks each neighbour sometimes.
  std::set<int> seen;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    World w(c);
    w.ResetTo(Grid::Zero(5, 5), {{0, 1}});
    auto p = Make("gp_entropy", c);
    p->Seed(seed);
    int a;
    p->Act(w, &a);
    seen.insert(a);
  }
  EXPECT_EQ(seen, (std::set<int>{1, 2, 3}));
}

TEST(OracleTest, HeadsForTheTallestBox) {
  const Config c = SmallConfig(9, 9, 1);
  Grid field = Grid::Zero(9, 9);
  field.block(3, 0, 3, 2).setConstant(4.0);  // tall box, 3 moves left
  field.block(3, 7, 3, 2).setConstant(1.0);  // short box, 3 moves right
  World w(c);
  w.ResetTo(field, {{4, 4}});
  auto p = Make("oracle", c);
  int a;
  for (int t = 0; t < 3; ++t) {
    p->Act(w, &a);
    EXPECT_EQ(a, 1) << t;
    w.Step(&a);
  }
  EXPECT_EQ(w.positions()[0], (Cell{4, 1}));
  // Mirrored: the tall box on the right.
  World w2(c);
  w2.ResetTo(field.rowwise().reverse(), {{4, 4}});
  p->Act(w2, &a);
  EXPECT_EQ(a, 3);
}

TEST(OracleTest, BeyondTheHorizonHeadsForTheRemainingCells) {
  // Everything near the robot is known; the one informative cell is 7 moves away.
  const Config c = SmallConfig(8, 8, 1);
  Grid field = Grid::Constant(8, 8, -0.5);  // equal to phi: nothing to learn...
  field(7, 7) = 3.0;                        // ...except here
  World w(c);
  w.ResetTo(field, {{0, 0}});
  auto p = Make("oracle", c);
  int a;
  for (int t = 0; t < 14; ++t) {
    p->Act(w, &a);
    w.Step(&a);
  }
  EXPECT_EQ(w.positions()[0], (Cell{7, 7}));
  EXPECT_EQ(w.nrmse(), 0.0);
}

// The oracle's value of a first move by brute force in the real World: the best
// discounted error reduction over every on-grid sequence of `depth` moves that starts
// with it (discount 0.9 per move, the oracle's defaults), each sequence replayed from the
// episode's start.
double BruteForceValue(const Config& c, const Grid& field, const Cell& start,
                       const std::vector<int>& before, int first, int depth) {
  World w(c);
  w.ResetTo(field, {start});
  Drive(&w, before);
  const double e0 = w.nrmse();
  double best = -1.0;
  const int sequences = 1 << (2 * (depth - 1));
  for (int code = 0; code < sequences; ++code) {
    std::vector<int> seq = {first};
    for (int k = 0, rest = code; k < depth - 1; ++k, rest /= 4) seq.push_back(rest % 4);
    World v(c);
    v.ResetTo(field, {start});
    Drive(&v, before);
    double value = 0.0, e = e0, weight = 1.0;
    bool on_grid = true;
    for (int a : seq) {
      const Cell at = v.positions()[0];
      const Cell to = World::MoveTarget(c, at, a);
      if (to == at) on_grid = false;
      Drive(&v, {a});
      value += weight * (e - v.nrmse());
      e = v.nrmse();
      weight *= 0.9;
    }
    if (on_grid) best = std::max(best, value);
  }
  return best;
}

TEST(OracleTest, ScoresEachMoveByItsLookahead) {
  const Config c = SmallConfig(9, 9, 1);
  Grid field = Grid::Zero(9, 9);
  field.block(3, 0, 3, 2).setConstant(4.0);
  field.block(3, 7, 3, 2).setConstant(1.0);
  field(1, 4) = 2.0;
  const Cell start{4, 4};
  const std::vector<int> before = {0, 2};  // up and back: (3, 4) is measured
  World w(c);
  w.ResetTo(field, {start});
  Drive(&w, before);
  auto p = Make("oracle", c);
  ASSERT_TRUE(p->scores_moves());
  int a;
  double scores[World::kNumActions];
  p->Act(w, &a, scores);
  for (int m = 0; m < World::kNumActions; ++m) {
    SCOPED_TRACE(m);
    EXPECT_NEAR(scores[m], BruteForceValue(c, field, start, before, m, 4), 1e-12);
    EXPECT_GE(scores[m], 0.0);
    EXPECT_LE(scores[m], scores[a]);  // the move taken is a best one
  }
  EXPECT_EQ(a, 1);  // towards the tall box
  EXPECT_GT(scores[1], scores[3]);
}

TEST(OracleTest, MovesOffTheGridScoreZero) {
  const Config c = SmallConfig(5, 5, 1);
  const Grid field = Grid::Constant(5, 5, 2.0);
  World w(c);
  w.ResetTo(field, {{0, 0}});
  auto p = Make("oracle", c);
  int a;
  double scores[World::kNumActions];
  p->Act(w, &a, scores);
  EXPECT_EQ(scores[0], 0.0);  // up
  EXPECT_EQ(scores[1], 0.0);  // left
  EXPECT_GT(scores[2], 0.0);
  EXPECT_GT(scores[3], 0.0);
}

TEST(PlannerTest, OnlyTheLookaheadPlannersScoreTheirMoves) {
  const Config c = SmallConfig(5, 5, 2);
  World w(c);
  w.Reset(3);
  for (const std::string& name : PlannerNames()) {
    SCOPED_TRACE(name);
    auto p = Make(name, c);
    int a[2];
    double scores[2 * World::kNumActions];
    EXPECT_EQ(p->scores_moves(), name == "oracle" || name == "posterior");
    if (p->scores_moves()) {
      p->Act(w, a, scores);
      // Robot 1 decides after robot 0's choice, which it treats as measured.
      for (int r = 0; r < 2; ++r) {
        double best = 0.0;
        for (int m = 0; m < World::kNumActions; ++m) best = std::max(best, scores[r * 4 + m]);
        EXPECT_EQ(scores[r * 4 + a[r]], best);
      }
    } else {
      EXPECT_THROW(p->Act(w, a, scores), std::logic_error);
      EXPECT_NO_THROW(p->Act(w, a));
    }
  }
}

TEST(PosteriorTest, BeatsTheMeanderOnBoxes) {
  // 10 x 10 boxes, one robot: the posterior planner, which sees only measurements,
  // has a lower mean AUC than the meander and the smart random walk on the same
  // episodes (RESULTS.md, section 29: about 0.76 of the meander's on 10 x 10).
  Config c = SmallConfig(10, 10, 1);
  c.generator = "boxes";
  std::vector<uint64_t> seeds;
  for (uint64_t s = 0; s < 40; ++s) seeds.push_back(500 + s);
  PlannerOptions o;
  o.seed = 1;
  o.samples = 32;
  auto mean_auc = [&](const std::string& name) {
    auto p = MakePlanner(name, c, o);
    const Evaluation e = Evaluate(c, *p, seeds, 2);
    double sum = 0.0;
    for (int i = 0; i < e.num_episodes; ++i) sum += e.auc[i];
    return sum / e.num_episodes;
  };
  const double posterior = mean_auc("posterior");
  EXPECT_LT(posterior, 0.9 * mean_auc("meander"));
  EXPECT_LT(posterior, 0.8 * mean_auc("smart_random"));
  EXPECT_GT(posterior, mean_auc("oracle"));
}

TEST(PosteriorTest, RefusesOtherTasksAndBadOptions) {
  Config c = SmallConfig(6, 6, 1);
  c.generator = "gaussian";
  EXPECT_THROW(MakePlanner("posterior", c, PlannerOptions{}), std::invalid_argument);
  c.generator = "boxes";
  PlannerOptions o;
  o.samples = 0;
  EXPECT_THROW(MakePlanner("posterior", c, o), std::invalid_argument);
  o = PlannerOptions{};
  o.tail_discount = 1.5;
  EXPECT_THROW(MakePlanner("posterior", c, o), std::invalid_argument);
  o = PlannerOptions{};
  o.depth = 9;
  EXPECT_THROW(MakePlanner("posterior", c, o), std::invalid_argument);
  o = PlannerOptions{};
  o.depth = 8;
  o.samples = 17;  // 17 x 4^8 > 2^20 sequences per decision
  EXPECT_THROW(MakePlanner("posterior", c, o), std::invalid_argument);
  o.samples = 16;
  EXPECT_NO_THROW(MakePlanner("posterior", c, o));
}

TEST(SmartRandomTest, PrefersUnmeasuredCells) {
  const Config c = SmallConfig(5, 5, 1);
  World w(c);
  w.ResetTo(Grid::Zero(5, 5), {{2, 1}});
  Drive(&w, {3});  // (2, 1) and (2, 2) measured; robot on (2, 2)
  std::set<int> seen;
  for (uint64_t seed = 0; seed < 60; ++seed) {
    auto p = Make("smart_random", c);
    p->Seed(seed);
    int a;
    p->Act(w, &a);
    seen.insert(a);
  }
  EXPECT_EQ(seen, (std::set<int>{0, 2, 3}));  // never back left
  // random takes all four.
  seen.clear();
  for (uint64_t seed = 0; seed < 60; ++seed) {
    auto p = Make("random", c);
    p->Seed(seed);
    int a;
    p->Act(w, &a);
    seen.insert(a);
  }
  EXPECT_EQ(seen, (std::set<int>{0, 1, 2, 3}));
}

TEST(PlannerTest, NeverLeavesTheGridOrCollides) {
  for (const std::string& name : PlannerNames()) {
    for (int robots : {2, 3, 4}) {
      Config c = SmallConfig(5, 6, robots);
      c.nt = 60;
      auto p = Make(name, c);
      std::vector<uint64_t> seeds;
      for (uint64_t s = 0; s < 30; ++s) seeds.push_back(1000 * robots + s);
      const Evaluation e = Evaluate(c, *p, seeds, 2);
      for (int i = 0; i < e.num_episodes; ++i) {
        EXPECT_EQ(e.collisions[i], 0) << name << " N=" << robots << " episode " << i;
      }
    }
  }
}

TEST(PlannerTest, OnlyMovesToNeighbours) {
  // Single robot: every planner's move lands on a different cell (never an off-grid
  // stay), so every step is a real move.
  for (const std::string& name : PlannerNames()) {
    const Config c = SmallConfig(6, 6, 1);
    World w(c);
    w.Reset(3);
    auto p = Make(name, c);
    for (int t = 0; t < 40; ++t) {
      int a;
      const Cell before = w.positions()[0];
      p->Act(w, &a);
      w.Step(&a);
      EXPECT_NE(w.positions()[0], before) << name << " t=" << t;
    }
  }
}

TEST(PlannerTest, ResyncsFromHistory) {
  // A planner that is not followed (the world is stepped with other actions) or that is
  // asked twice per step rebuilds its GP from the history: it then chooses exactly what
  // a fresh planner that only sees the current history chooses (no ties here).
  for (const std::string& name : {std::string("gp_entropy"), std::string("gp_mi")}) {
    const Config c = SmallConfig(6, 7, 2);
    World w(c);
    w.Reset(5);
    auto p = Make(name, c);
    Rng rng(1);
    for (int t = 0; t < 30; ++t) {
      int a[2], b[2], extra[2];
      p->Act(w, a);
      if (t % 3 == 0) p->Act(w, extra);  // asked twice
      auto fresh = Make(name, c);
      fresh->Act(w, b);
      EXPECT_EQ(a[0], b[0]) << name << " t=" << t;
      EXPECT_EQ(a[1], b[1]) << name << " t=" << t;
      if (t % 2 == 0) {
        w.Step(a);
      } else {
        int r[2] = {static_cast<int>(rng.UniformInt(0, 3)), static_cast<int>(rng.UniformInt(0, 3))};
        w.Step(r);
      }
    }
  }
}

TEST(PlannerTest, DetectsNewEpisodes) {
  const Config c = SmallConfig(6, 6, 2);
  World w(c);
  auto p = Make("meander", c);
  std::vector<int> first, second;
  for (int episode = 0; episode < 2; ++episode) {
    w.Reset(42);
    std::vector<int>& out = episode == 0 ? first : second;
    for (int t = 0; t < 20; ++t) {
      int a[2];
      p->Act(w, a);
      w.Step(a);
      out.insert(out.end(), a, a + 2);
    }
  }
  EXPECT_EQ(first, second);
}

TEST(PlannerTest, EvaluateIsIndependentOfThreads) {
  Config c = SmallConfig(8, 8, 2);
  c.nt = 40;
  auto p = Make("gp_mi", c);
  std::vector<uint64_t> seeds = {1, 2, 3, 4, 5, 6, 7};
  const gp::Hyper h{2.0, 1.0, 0.1};
  const Evaluation a = Evaluate(c, *p, seeds, 1, &h);
  const Evaluation b = Evaluate(c, *p, seeds, 3, &h);
  EXPECT_EQ(a.nrmse, b.nrmse);
  EXPECT_EQ(a.auc, b.auc);
  EXPECT_EQ(a.entropy, b.entropy);
  ASSERT_EQ(a.nrmse.size(), 7u * 41u);
  for (int i = 0; i < 7; ++i) {
    double auc = 0.0;
    for (int t = 1; t <= 40; ++t) auc += a.nrmse[static_cast<size_t>(i) * 41 + t];
    EXPECT_NEAR(auc, a.auc[i], 1e-12);
    for (int t = 1; t <= 40; ++t) {
      EXPECT_LE(a.entropy[static_cast<size_t>(i) * 41 + t],
                a.entropy[static_cast<size_t>(i) * 41 + t - 1] + 1e-9);
    }
  }
}

TEST(PlannerTest, VecEnvBatchMatchesWorlds) {
  Config c = SmallConfig(6, 6, 2);
  c.nt = 10;
  VecEnv env(c, 3, 1);
  env.Reset(100);
  auto proto = Make("gp_entropy", c);
  PlannerBatch batch(*proto, 3, 2);
  std::vector<int> actions(6);
  for (int t = 0; t < 25; ++t) {  // crosses autoresets
    batch.Act(env, actions.data());
    env.Step(actions.data());
    for (int i = 0; i < 6; ++i) EXPECT_FALSE(env.collided()[i]) << t;
  }
  for (int i = 0; i < 3; ++i) EXPECT_EQ(env.world(i).collisions(), 0);
}

TEST(PlannerTest, BadOptions) {
  const Config c = SmallConfig(5, 5, 1);
  PlannerOptions o;
  EXPECT_THROW(MakePlanner("gp_mi", c, o), std::invalid_argument);
  EXPECT_THROW(MakePlanner("nope", c, o), std::invalid_argument);
  o.depth = 0;
  EXPECT_THROW(MakePlanner("oracle", c, o), std::invalid_argument);
  o.depth = 4;
  o.discount = 1.5;
  EXPECT_THROW(MakePlanner("oracle", c, o), std::invalid_argument);
  o = GpOptions();
  o.gp.sigma_n = 0.0;
  EXPECT_THROW(MakePlanner("gp_entropy", c, o), std::invalid_argument);
  auto p = Make("random", c);
  World w(c);
  int a;
  EXPECT_THROW(p->Act(w, &a), std::logic_error);
  w.Reset(1);
  p->Act(w, &a);
  World other(SmallConfig(6, 5, 1));
  other.Reset(1);
  EXPECT_THROW(p->Act(other, &a), std::invalid_argument);
}

}  // namespace
}  // namespace deepig::plan
