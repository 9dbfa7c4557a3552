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
