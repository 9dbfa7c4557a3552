#include "deepig/a3c/imitation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "deepig/a3c/test_support.h"
#include "deepig/env/world.h"

namespace deepig::a3c {
namespace {

// -coef * log_softmax(z)[t], in double.
double Term(const std::vector<double>& z, int t, double coef) {
  double top = z[0];
  for (double v : z) top = std::max(top, v);
  double sum = 0.0;
  for (double v : z) sum += std::exp(v - top);
  return -coef * (z[t] - top - std::log(sum));
}

std::vector<float> LogSoftmax(const std::vector<double>& z) {
  double top = z[0];
  for (double v : z) top = std::max(top, v);
  double sum = 0.0;
  for (double v : z) sum += std::exp(v - top);
  std::vector<float> lp;
  for (double v : z) lp.push_back(static_cast<float>(v - top - std::log(sum)));
  return lp;
}

TEST(ImitationTest, TheGradientIsTheCrossEntropysByFiniteDifferences) {
  const std::vector<double> z = {0.3, -1.2, 2.0, 0.1};
  for (int t = 0; t < 4; ++t) {
    SCOPED_TRACE(t);
    const std::vector<float> lp = LogSoftmax(z);
    std::vector<float> dz(4, 0.25f);  // the term adds to what is there
    const double term = ImitationTerm(lp.data(), t, 4, 0.7, dz.data());
    EXPECT_NEAR(term, Term(z, t, 0.7), 1e-6);
    EXPECT_GT(term, 0.0);
    for (int a = 0; a < 4; ++a) {
      std::vector<double> up = z, down = z;
      up[a] += 1e-5;
      down[a] -= 1e-5;
      const double fd = (Term(up, t, 0.7) - Term(down, t, 0.7)) / 2e-5;
      EXPECT_NEAR(dz[a] - 0.25f, fd, 1e-5);
    }
  }
}

// coef * (max q - sum_a softmax(z)_a q_a), in double.
double ValueTerm(const std::vector<double>& z, const std::vector<double>& q, double coef) {
  double top = z[0];
  for (double v : z) top = std::max(top, v);
  double sum = 0.0;
  for (double v : z) sum += std::exp(v - top);
  double expected = 0.0, best = q[0];
  for (size_t a = 0; a < z.size(); ++a) {
    expected += std::exp(z[a] - top) / sum * q[a];
    best = std::max(best, q[a]);
  }
  return coef * (best - expected);
}

TEST(ImitationTest, TheValueTermsGradientByFiniteDifferences) {
  const std::vector<double> z = {0.3, -1.2, 2.0, 0.1};
  const std::vector<double> q = {0.02, 0.0, 0.05, 0.031};
  const std::vector<float> lp = LogSoftmax(z);
  std::vector<float> dz(4, -0.5f);  // the term adds to what is there
  const double term = TeacherValueTerm(lp.data(), q.data(), 4, 30.0, dz.data());
  EXPECT_NEAR(term, ValueTerm(z, q, 30.0), 1e-6);
  EXPECT_GT(term, 0.0);
  for (int a = 0; a < 4; ++a) {
    std::vector<double> up = z, down = z;
    up[a] += 1e-5;
    down[a] -= 1e-5;
    const double fd = (ValueTerm(up, q, 30.0) - ValueTerm(down, q, 30.0)) / 2e-5;
    EXPECT_NEAR(dz[a] + 0.5f, fd, 1e-5) << a;
  }
}

TEST(ImitationTest, TheValueTermVanishesWhereEveryMoveIsWorthTheSame) {
  const std::vector<float> lp = LogSoftmax({0.3, -1.2, 2.0, 0.1});
  const double q[4] = {0.01, 0.01, 0.01, 0.01};
  std::vector<float> dz(4, 0.0f);
  EXPECT_NEAR(TeacherValueTerm(lp.data(), q, 4, 100.0, dz.data()), 0.0, 1e-9);
  for (float g : dz) EXPECT_NEAR(g, 0.0f, 1e-7f);
  const double bad[4] = {0.0, std::nan(""), 0.0, 0.0};
  EXPECT_THROW(TeacherValueTerm(lp.data(), bad, 4, 1.0, dz.data()), std::invalid_argument);
}

TEST(ImitationTest, TheValueTermPrefersTheMoveOfTheHighestAverageValue) {
  // Two fields the learner cannot tell apart, equally likely. In the first move 0 is
  // worth 0.03 and move 1 0.02, in the second move 0 nothing and move 1 0.025: move 0
  // is the teacher's best in half of them, as often as move 1, but move 1 is worth more
  // on average (0.0225 against 0.015). Gradient descent on the two fields' term moves
  // the policy onto move 1.
  const double q1[4] = {0.03, 0.02, 0.0, 0.0};
  const double q2[4] = {0.0, 0.025, 0.0, 0.0};
  std::vector<double> z = {0.0, 0.0, 0.0, 0.0};
  for (int step = 0; step < 4000; ++step) {
    const std::vector<float> lp = LogSoftmax(z);
    std::vector<float> dz(4, 0.0f);
    TeacherValueTerm(lp.data(), q1, 4, 50.0, dz.data());
    TeacherValueTerm(lp.data(), q2, 4, 50.0, dz.data());
    for (int a = 0; a < 4; ++a) z[a] -= 0.5 * dz[a];
  }
  const std::vector<float> lp = LogSoftmax(z);
  EXPECT_GT(std::exp(lp[1]), 0.9);
}

TEST(ImitationTest, ATeacherOutsideTheActionsThrows) {
  const std::vector<float> lp = LogSoftmax({0, 0, 0, 0});
  std::vector<float> dz(4, 0.0f);
  EXPECT_THROW(ImitationTerm(lp.data(), 4, 4, 1.0, dz.data()), std::out_of_range);
  EXPECT_THROW(ImitationTerm(lp.data(), -1, 4, 1.0, dz.data()), std::out_of_range);
  for (float g : dz) EXPECT_EQ(g, 0.0f);
}

TEST(ImitationTest, TeachersAreThePlannersThatNeedNoGp) {
  const Config c = testing::TinyConfig(1, 6).env;
  for (const std::string& name : TeacherNames()) {
    EXPECT_NO_THROW(CheckTeacherName(name));
    EXPECT_EQ(MakeTeacher(name, c, 1)->name(), name);
  }
  for (const char* bad : {"gp_mi", "gp_entropy", "deepig", ""}) {
    try {
      CheckTeacherName(bad);
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("imitation_teacher"), std::string::npos);
    }
  }
}

TEST(ImitationTest, TheOracleTeacherActsAsTheOraclePlanner) {
  // The same world, the same tie-breaking seed: the teacher is the planner.
  const Config c = testing::TinyConfig(2, 6).env;
  World w(c);
  w.Reset();
  auto teacher = MakeTeacher("oracle", c, 5);
  plan::PlannerOptions options;
  options.seed = 5;
  auto oracle = plan::MakePlanner("oracle", c, options);
  for (int t = 0; t < 10; ++t) {
    int a[2], b[2];
    teacher->Act(w, a);
    oracle->Act(w, b);
    EXPECT_EQ(a[0], b[0]);
    EXPECT_EQ(a[1], b[1]);
    w.Step(a);
  }
}

}  // namespace
}  // namespace deepig::a3c
