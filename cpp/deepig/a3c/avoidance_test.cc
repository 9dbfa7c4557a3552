#include "deepig/a3c/avoidance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "deepig/a3c/test_support.h"

namespace deepig::a3c {
namespace {

// Actions: 0 up, 1 left, 2 down, 3 right (World::kDr / kDc).
using testing::Grid;

std::vector<int> Safe(const Config& c, const std::vector<Cell>& pos, int m,
                      const int* moves = nullptr) {
  uint8_t safe[4];
  SafeMoves(c, pos, m, moves ? AvoidanceRule::kMoves : AvoidanceRule::kReachable, moves, safe);
  return {safe[0], safe[1], safe[2], safe[3]};
}

TEST(AvoidanceTest, TheCellBetweenTwoRobotsIsUnsafeForBoth) {
  const Config c = Grid(2);
  const std::vector<Cell> pos = {{2, 1}, {2, 3}};
  EXPECT_EQ(Safe(c, pos, 0), (std::vector<int>{1, 1, 1, 0}));  // right leads to (2,2)
  EXPECT_EQ(Safe(c, pos, 1), (std::vector<int>{1, 0, 1, 1}));  // left leads to (2,2)
  uint8_t safe[4];
  EXPECT_EQ(SafeMoves(c, pos, 0, AvoidanceRule::kReachable, nullptr, safe), 3);
}

TEST(AvoidanceTest, AMoveIntoAWallKeepsTheCellAndCanBeUnsafe) {
  // Robot 1 at (0,2) can reach (0,1), (1,2), (0,3) and, moving up into the wall, (0,2).
  // Robot 0 at (0,1): up keeps it at (0,1), reachable by robot 1's left move; right leads
  // to (0,2), which robot 1 keeps with its up move.
  const Config c = Grid(2);
  const std::vector<Cell> pos = {{0, 1}, {0, 2}};
  EXPECT_EQ(Safe(c, pos, 0), (std::vector<int>{0, 1, 1, 0}));
}

TEST(AvoidanceTest, RobotsFarApartOrAloneAreSafeEverywhere) {
  EXPECT_EQ(Safe(Grid(2), {{0, 0}, {4, 4}}, 0), (std::vector<int>{1, 1, 1, 1}));
  EXPECT_EQ(Safe(Grid(1), {{2, 2}}, 0), (std::vector<int>{1, 1, 1, 1}));
}

TEST(AvoidanceTest, TheCollisionDistanceWidensTheUnsafeCells) {
  // eta 1: a cell next to one the other robot can reach is unsafe too.
  const std::vector<Cell> pos = {{2, 0}, {2, 3}};
  EXPECT_EQ(Safe(Grid(2, 0.0), pos, 0), (std::vector<int>{1, 1, 1, 1}));
  EXPECT_EQ(Safe(Grid(2, 1.0), pos, 0), (std::vector<int>{1, 1, 1, 0}));
}

TEST(AvoidanceTest, EveryOtherRobotCounts) {
  const Config c = Grid(3);
  const std::vector<Cell> pos = {{2, 2}, {2, 4}, {0, 2}};
  // Robot 1 can reach (2,3), robot 2 (1,2): robot 0's right and up are unsafe.
  EXPECT_EQ(Safe(c, pos, 0), (std::vector<int>{0, 1, 1, 0}));
}

TEST(AvoidanceTest, TheMovesRuleCountsOnlyWhereTheOthersGo) {
  const Config c = Grid(3);
  const std::vector<Cell> pos = {{2, 2}, {2, 4}, {0, 2}};
  // Robot 1 moves left to (2,3), robot 2 right to (0,3): only robot 0's right move
  // meets one of them (the reachable rule also bars its up move, EveryOtherRobotCounts).
  const int moves[3] = {0, 1, 3};
  EXPECT_EQ(Safe(c, pos, 0, moves), (std::vector<int>{1, 1, 1, 0}));
  // Robot 1 moving away (right, into the wall: it stays at (2,4)): robot 0 is safe
  // everywhere; robot 2 moving down to (1,2) bars robot 0's up.
  const int away[3] = {0, 3, 2};
  EXPECT_EQ(Safe(c, pos, 0, away), (std::vector<int>{0, 1, 1, 1}));
  // Robot 1 meets a robot 0 moving right onto (2,3) only with its left move.
  const int right[3] = {3, 1, 3};
  EXPECT_EQ(Safe(c, pos, 1, right), (std::vector<int>{1, 0, 1, 1}));
}

TEST(AvoidanceTest, RuleNamesRoundTripAndTheMovesRuleNeedsMoves) {
  for (AvoidanceRule r : {AvoidanceRule::kReachable, AvoidanceRule::kMoves}) {
    EXPECT_EQ(ParseAvoidanceRule(AvoidanceRuleName(r)), r);
  }
  EXPECT_THROW(ParseAvoidanceRule("nearest"), std::invalid_argument);
  uint8_t safe[4];
  EXPECT_THROW(SafeMoves(Grid(2), {{0, 0}, {4, 4}}, 0, AvoidanceRule::kMoves, nullptr, safe),
               std::invalid_argument);
}

TEST(AvoidanceTest, ARobotOutsideTheTeamIsRefused) {
  uint8_t safe[4];
  const AvoidanceRule r = AvoidanceRule::kReachable;
  EXPECT_THROW(SafeMoves(Grid(2), {{0, 0}, {4, 4}}, 2, r, nullptr, safe), std::out_of_range);
  EXPECT_THROW(SafeMoves(Grid(2), {{0, 0}, {4, 4}}, -1, r, nullptr, safe), std::out_of_range);
}

TEST(AvoidanceTest, TheTermAndItsGradientByHand) {
  // p = (0.1, 0.2, 0.3, 0.4), safe = {0, 2}: P_safe = 0.4, the term -c log 0.4 and
  // dz_j = c (p_j - 1[j safe] p_j / 0.4) = c (-0.15, 0.2, -0.45, 0.4).
  const float lp[4] = {std::log(0.1f), std::log(0.2f), std::log(0.3f), std::log(0.4f)};
  const uint8_t safe[4] = {1, 0, 1, 0};
  float dz[4] = {1.0f, 1.0f, 1.0f, 1.0f};  // the term adds to what is there
  const double c = 0.5;
  EXPECT_NEAR(AvoidanceTerm(lp, safe, 4, c, dz), -c * std::log(0.4), 1e-6);
  const double want[4] = {-0.15, 0.2, -0.45, 0.4};
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(dz[j], 1.0 + c * want[j], 1e-6) << j;
}

TEST(AvoidanceTest, TheGradientMatchesFiniteDifferencesOfTheLogits) {
  const double z[4] = {0.3, -1.2, 2.0, 0.5};
  const uint8_t safe[4] = {0, 1, 1, 0};
  auto term = [&](const double* logits) {
    double norm = 0.0;
    for (int j = 0; j < 4; ++j) norm += std::exp(logits[j]);
    float lp[4];
    for (int j = 0; j < 4; ++j) lp[j] = static_cast<float>(logits[j] - std::log(norm));
    float dz[4] = {0, 0, 0, 0};
    return AvoidanceTerm(lp, safe, 4, 2.0, dz);
  };
  double norm = 0.0;
  for (double v : z) norm += std::exp(v);
  float lp[4], dz[4] = {0, 0, 0, 0};
  for (int j = 0; j < 4; ++j) lp[j] = static_cast<float>(z[j] - std::log(norm));
  AvoidanceTerm(lp, safe, 4, 2.0, dz);
  const double h = 1e-3;
  for (int j = 0; j < 4; ++j) {
    double up[4], down[4];
    for (int k = 0; k < 4; ++k) up[k] = down[k] = z[k];
    up[j] += h;
    down[j] -= h;
    EXPECT_NEAR(dz[j], (term(up) - term(down)) / (2 * h), 1e-3) << j;
  }
}

TEST(AvoidanceTest, TheUnsafeMassIsWhatPiPutsOnUnsafeMoves) {
  const float lp[4] = {std::log(0.1f), std::log(0.2f), std::log(0.3f), std::log(0.4f)};
  const uint8_t safe[4] = {1, 0, 1, 0}, all[4] = {1, 1, 1, 1}, none[4] = {0, 0, 0, 0};
  EXPECT_NEAR(UnsafeMass(lp, safe, 4), 0.6, 1e-6);
  EXPECT_EQ(UnsafeMass(lp, all, 4), 0.0);
  EXPECT_NEAR(UnsafeMass(lp, none, 4), 1.0, 1e-6);
}

TEST(AvoidanceTest, NothingWhenEveryMoveOrNoneIsSafe) {
  const float lp[4] = {std::log(0.25f), std::log(0.25f), std::log(0.25f), std::log(0.25f)};
  float dz[4] = {0, 0, 0, 0};
  const uint8_t all[4] = {1, 1, 1, 1}, none[4] = {0, 0, 0, 0};
  EXPECT_EQ(AvoidanceTerm(lp, all, 4, 1.0, dz), 0.0);
  EXPECT_EQ(AvoidanceTerm(lp, none, 4, 1.0, dz), 0.0);
  for (float g : dz) EXPECT_EQ(g, 0.0f);
}

TEST(AvoidanceTest, ATinySafeProbabilityStaysFinite) {
  const float lp[4] = {-90.0f, -1e-30f, -95.0f, -100.0f};  // nearly all mass on move 1
  const uint8_t safe[4] = {1, 0, 1, 1};
  float dz[4] = {0, 0, 0, 0};
  const double term = AvoidanceTerm(lp, safe, 4, 1.0, dz);
  EXPECT_TRUE(std::isfinite(term));
  EXPECT_NEAR(term, 90.0 - std::log(1.0 + std::exp(-5.0) + std::exp(-10.0)), 1e-4);
  for (float g : dz) EXPECT_TRUE(std::isfinite(g));
}

}  // namespace
}  // namespace deepig::a3c
