// The learning-rate schedules against hand-computed values.
#include "deepig/a3c/lr_schedule.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace deepig::a3c {
namespace {

TEST(LrScheduleTest, NamesParseInOrderAndABadOneIsNamed) {
  ASSERT_EQ(LrScheduleNames().size(), 3u);
  EXPECT_EQ(LrScheduleNames()[0], "constant");
  EXPECT_EQ(ParseLrSchedule("constant"), LrSchedule::kConstant);
  EXPECT_EQ(ParseLrSchedule("linear"), LrSchedule::kLinear);
  EXPECT_EQ(ParseLrSchedule("cosine"), LrSchedule::kCosine);
  try {
    ParseLrSchedule("Linear");
    FAIL() << "accepted 'Linear'";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("lr_schedule"), std::string::npos) << what;
    EXPECT_NE(what.find("constant, linear, cosine"), std::string::npos) << what;
  }
}

TEST(LrScheduleTest, ValuesAtHandComputedFractions) {
  const double lr = 1e-4, end = 1e-5;
  for (double f : {0.0, 0.25, 0.5, 1.0}) {
    EXPECT_EQ(ScheduledLr(LrSchedule::kConstant, lr, end, f), lr);
  }
  EXPECT_DOUBLE_EQ(ScheduledLr(LrSchedule::kLinear, lr, end, 0.0), 1e-4);
  EXPECT_DOUBLE_EQ(ScheduledLr(LrSchedule::kLinear, lr, end, 0.5), 5.5e-5);
  EXPECT_DOUBLE_EQ(ScheduledLr(LrSchedule::kLinear, lr, end, 1.0), 1e-5);
  EXPECT_DOUBLE_EQ(ScheduledLr(LrSchedule::kCosine, lr, end, 0.0), 1e-4);
  // cos(pi / 2) = 0: halfway down.
  EXPECT_NEAR(ScheduledLr(LrSchedule::kCosine, lr, end, 0.5), 5.5e-5, 1e-18);
  // cos(pi / 4) = sqrt(2) / 2: (1 + 0.7071) / 2 of the way from the end.
  EXPECT_NEAR(ScheduledLr(LrSchedule::kCosine, lr, end, 0.25),
              1e-5 + 9e-5 * (1 + std::sqrt(0.5)) / 2, 1e-18);
  EXPECT_DOUBLE_EQ(ScheduledLr(LrSchedule::kCosine, lr, end, 1.0), 1e-5);
}

TEST(LrScheduleTest, FractionsOutsideTheBudgetAreClamped) {
  const double lr = 1e-3, end = 0.0;
  EXPECT_EQ(ScheduledLr(LrSchedule::kLinear, lr, end, -0.5), lr);
  EXPECT_EQ(ScheduledLr(LrSchedule::kLinear, lr, end, 1.5), end);
  EXPECT_EQ(ScheduledLr(LrSchedule::kCosine, lr, end, 7.0), end);
  EXPECT_EQ(ScheduledLr(LrSchedule::kLinear, lr, end, std::numeric_limits<double>::quiet_NaN()),
            end);
}

}  // namespace
}  // namespace deepig::a3c
