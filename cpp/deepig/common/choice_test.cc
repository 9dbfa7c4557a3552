#include "deepig/common/choice.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace deepig {
namespace {

const std::vector<std::string> kRules = {"intent", "positions", "reachable"};

TEST(ChoiceTest, ReturnsTheIndexOfEachName) {
  for (size_t i = 0; i < kRules.size(); ++i) EXPECT_EQ(ChoiceIndex("rule", kRules[i], kRules), i);
}

TEST(ChoiceTest, RefusesAnotherNameNamingTheOptionAndEveryChoice) {
  for (const std::string bad : {"Intent", "intent ", "", "position", "nearest"}) {
    try {
      ChoiceIndex("shield_rule", bad, kRules);
      FAIL() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()),
                "shield_rule must be one of intent, positions, reachable; "
                "got '" +
                    bad + "'");
    }
  }
}

TEST(ChoiceTest, AnEmptyListAcceptsNothing) {
  EXPECT_THROW(ChoiceIndex("x", "a", {}), std::invalid_argument);
  EXPECT_EQ(JoinChoices({}), "");
  EXPECT_EQ(JoinChoices({"a"}), "a");
  EXPECT_EQ(JoinChoices({"a", "b"}), "a, b");
}

}  // namespace
}  // namespace deepig
