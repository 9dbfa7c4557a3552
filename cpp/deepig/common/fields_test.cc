// The field tables: names are unique, references reach the struct's own members, and the
// defaults read through the table are the struct's initialisers.
#include "deepig/common/fields.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "deepig/a3c/trainer_config.h"
#include "deepig/env/config.h"

namespace deepig {
namespace {

template <typename S>
void ExpectUniqueNamesWithDocs() {
  std::set<std::string> names;
  for (const FieldSpec<S>& f : S::Fields()) {
    EXPECT_TRUE(names.insert(f.name).second) << "duplicate field " << f.name;
    EXPECT_GT(std::string(f.doc).size(), 3u) << f.name;
  }
}

TEST(FieldsTest, NamesAreUniqueAndDocumented) {
  ExpectUniqueNamesWithDocs<Config>();
  ExpectUniqueNamesWithDocs<a3c::TrainerConfig>();
  EXPECT_EQ(Config::Fields().size(), 40u);  // every Config member but dataset
}

TEST(FieldsTest, RolloutAndAdamOptionsAreTrainerFields) {
  for (const std::string& name : a3c::TrainerConfig::RolloutOptionNames()) {
    EXPECT_NE(FindField(a3c::TrainerConfig::Fields(), name), nullptr) << name;
  }
  for (const std::string& name : a3c::TrainerConfig::AdamOptionNames()) {
    EXPECT_NE(FindField(a3c::TrainerConfig::Fields(), name), nullptr) << name;
    // A GradientWorker never takes an optimiser option, a ParameterServer only those.
    const auto& rollout = a3c::TrainerConfig::RolloutOptionNames();
    EXPECT_EQ(std::find(rollout.begin(), rollout.end(), name), rollout.end()) << name;
  }
}

TEST(FieldsTest, ReferencesReachTheMembers) {
  Config c;
  const FieldSpec<Config>* nt = FindField(Config::Fields(), "nt");
  ASSERT_NE(nt, nullptr);
  std::get<int& (*)(Config&)>(nt->ref)(c) = 77;
  EXPECT_EQ(c.nt, 77);
  EXPECT_EQ(FindField(Config::Fields(), "dataset"), nullptr);
  EXPECT_EQ(FindField(Config::Fields(), "nope"), nullptr);

  a3c::TrainerConfig t;
  const FieldSpec<a3c::TrainerConfig>* gamma = FindField(a3c::TrainerConfig::Fields(), "gamma");
  ASSERT_NE(gamma, nullptr);
  double& g = std::get<double& (*)(a3c::TrainerConfig&)>(gamma->ref)(t);
  EXPECT_EQ(&g, &t.hyper.gamma);
  EXPECT_DOUBLE_EQ(g, 0.7);  // Table I
  const FieldSpec<a3c::TrainerConfig>* lr = FindField(a3c::TrainerConfig::Fields(), "lr");
  ASSERT_NE(lr, nullptr);
  EXPECT_EQ(&std::get<double& (*)(a3c::TrainerConfig&)>(lr->ref)(t), &t.adam.lr);
  const FieldSpec<a3c::TrainerConfig>* seed = FindField(a3c::TrainerConfig::Fields(), "seed");
  ASSERT_NE(seed, nullptr);
  EXPECT_EQ(&std::get<uint64_t& (*)(a3c::TrainerConfig&)>(seed->ref)(t), &t.seed);
}

}  // namespace
}  // namespace deepig
