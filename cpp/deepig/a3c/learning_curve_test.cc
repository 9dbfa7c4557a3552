// The learning curve: rows evaluate on the held-out seeds exactly as Evaluate does, the
// CSV has one header and rows in the documented formats, six-column curves stay so.
#include "deepig/a3c/learning_curve.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "deepig/a3c/evaluator.h"
#include "deepig/a3c/policy.h"
#include "deepig/a3c/test_support.h"

namespace deepig::a3c {
namespace {

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::vector<float> InitialParams(const nn::ActorCriticConfig& net) {
  nn::ActorCritic<float> model(net);
  std::vector<float> p(model.num_params());
  model.Initialize(7, p.data());
  return p;
}

TEST(LearningCurveTest, RowsMatchAnIndependentEvaluationAndTheCsv) {
  const TrainerConfig c = testing::TinyConfig();
  const nn::ActorCriticConfig net = testing::NetOf(c);
  const std::vector<float> params = InitialParams(net);
  const std::string path = "/tmp/deepig_curve_" + std::to_string(::getpid()) + ".csv";
  std::remove(path.c_str());
  CurveOptions options;
  options.eval_episodes = 4;
  options.path = path;
  LearningCurve curve(c.env, net, options);
  EXPECT_EQ(curve.num_params(), params.size());
  curve.Start(10.0, 100);
  StatsSummary train;
  train.entropy = 1.25;
  const CurveRow row = curve.Record(params, 12.0, 300, 7, train);
  const EvalResult expected =
      Evaluate(Policy(net, params), c.env, EvalSeeds(4, 1'000'000'007ULL), true);
  EXPECT_DOUBLE_EQ(row.mean_auc, expected.mean_auc);
  EXPECT_DOUBLE_EQ(row.std_auc, expected.std_auc);
  EXPECT_DOUBLE_EQ(row.steps_per_second, 100.0);  // 200 agent-steps in 2 s
  EXPECT_EQ(row.updates, 7);
  const auto lines = Lines(path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], LearningCurve::Header(true));
  char mean[64];
  std::snprintf(mean, sizeof(mean), "%.6f", expected.mean_auc);
  EXPECT_EQ(lines[1].rfind("12.000,300,7," + std::string(mean) + ",", 0), 0u) << lines[1];
  EXPECT_NE(lines[1].find(",100.0,1.250000,"), std::string::npos) << lines[1];
  std::remove(path.c_str());
}

TEST(LearningCurveTest, SixColumnsWithoutTrainingStatsAndOnOldCurves) {
  const TrainerConfig c = testing::TinyConfig();
  const nn::ActorCriticConfig net = testing::NetOf(c);
  const std::vector<float> params = InitialParams(net);
  const std::string path = "/tmp/deepig_curve6_" + std::to_string(::getpid()) + ".csv";
  std::remove(path.c_str());
  CurveOptions options;
  options.eval_episodes = 0;  // rows without an evaluation: AUC columns 0
  options.path = path;
  options.training_stats = false;
  LearningCurve(c.env, net, options).Record(params, 1.0, 10, 1);
  // A trainer that collects the statistics, continuing that curve, keeps six columns.
  options.training_stats = true;
  LearningCurve(c.env, net, options).Record(params, 2.0, 20, 2);
  const auto lines = Lines(path);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate");
  EXPECT_EQ(lines[1], "1.000,10,1,0.000000,0.000000,0.000000");
  EXPECT_EQ(lines[2], "2.000,20,2,0.000000,0.000000,0.000000");
  std::remove(path.c_str());
  // The other way round: a curve begun with the training columns keeps all seventeen.
  options.training_stats = true;
  LearningCurve(c.env, net, options).Record(params, 1.0, 10, 1);
  options.training_stats = false;
  LearningCurve(c.env, net, options).Record(params, 2.0, 20, 2);
  const auto both = Lines(path);
  ASSERT_EQ(both.size(), 3u);
  EXPECT_EQ(both[0], LearningCurve::Header(true));
  // steps_per_second counts from the new curve object's start (0 s, 0 steps): 20 / 2.
  EXPECT_EQ(both[2],
            "2.000,20,2,0.000000,0.000000,0.000000,10.0,0.000000,0,0,0,0,0,0.000000,0.000000,"
            "0.000000,0");
  std::remove(path.c_str());
}

// The training statistics' part of the header, without the columns added later.
constexpr char kHeader14[] =
    "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate,steps_per_second,"
    "entropy,policy_loss,value_loss,value_error,grad_norm,mean_reward,train_collision_rate";

// Records one row with `train` on a curve file that holds only `header`; returns its lines.
std::vector<std::string> RecordOnCurveBegunWith(const std::string& header,
                                                const StatsSummary& train,
                                                const std::string& path) {
  const TrainerConfig c = testing::TinyConfig();
  const nn::ActorCriticConfig net = testing::NetOf(c);
  {
    std::ofstream out(path);
    out << header << "\n";
  }
  CurveOptions options;
  options.eval_episodes = 0;
  options.path = path;
  LearningCurve(c.env, net, options).Record(InitialParams(net), 2.0, 20, 2, train);
  return Lines(path);
}

TEST(LearningCurveTest, ACurveBegunBeforeTheUnsafeMassColumnKeepsFourteen) {
  const TrainerConfig c = testing::TinyConfig();
  const nn::ActorCriticConfig net = testing::NetOf(c);
  const std::string path = "/tmp/deepig_curve14_" + std::to_string(::getpid()) + ".csv";
  StatsSummary train;
  train.unsafe_mass = 0.5;
  const auto lines = RecordOnCurveBegunWith(kHeader14, train, path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], kHeader14);
  EXPECT_EQ(lines[1], "2.000,20,2,0.000000,0.000000,0.000000,10.0,0.000000,0,0,0,0,0,0.000000");
  std::remove(path.c_str());
  // A fresh curve has both columns, with the values.
  train.teacher_prob = 0.25;
  CurveOptions options;
  options.eval_episodes = 0;
  options.path = path;
  LearningCurve(c.env, net, options).Record(InitialParams(net), 2.0, 20, 2, train, 3e-5);
  EXPECT_EQ(Lines(path)[1].substr(Lines(path)[1].size() - 24), ",0.500000,0.250000,3e-05");
  std::remove(path.c_str());
}

TEST(LearningCurveTest, ACurveBegunBeforeTheTeacherColumnKeepsFifteen) {
  const std::string path = "/tmp/deepig_curve15_" + std::to_string(::getpid()) + ".csv";
  const std::string header = std::string(kHeader14) + ",unsafe_mass";
  StatsSummary train;
  train.unsafe_mass = 0.5;
  train.teacher_prob = 0.25;
  const auto lines = RecordOnCurveBegunWith(header, train, path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], header);
  EXPECT_EQ(lines[1],
            "2.000,20,2,0.000000,0.000000,0.000000,10.0,0.000000,0,0,0,0,0,0.000000,0.500000");
  std::remove(path.c_str());
}

TEST(LearningCurveTest, ACurveBegunBeforeTheLrColumnKeepsSixteen) {
  const std::string path = "/tmp/deepig_curve16_" + std::to_string(::getpid()) + ".csv";
  const std::string header = std::string(kHeader14) + ",unsafe_mass,teacher_prob";
  StatsSummary train;
  train.unsafe_mass = 0.5;
  train.teacher_prob = 0.25;
  const auto lines = RecordOnCurveBegunWith(header, train, path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], header);
  EXPECT_EQ(lines[1],
            "2.000,20,2,0.000000,0.000000,0.000000,10.0,0.000000,0,0,0,0,0,0.000000,0.500000,"
            "0.250000");
  std::remove(path.c_str());
}

// A header written with "\r\n" (Python's csv.writer, e.g. a shipped agent's joined
// curve) still has its last column.
TEST(LearningCurveTest, ACurveWithACrlfHeaderKeepsItsLrColumn) {
  const std::string path = "/tmp/deepig_curve17_" + std::to_string(::getpid()) + ".csv";
  const std::string header = LearningCurve::Header(true) + "\r";
  const auto lines = RecordOnCurveBegunWith(header, StatsSummary{}, path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(std::count(lines[1].begin(), lines[1].end(), ','), 16) << lines[1];
  std::remove(path.c_str());
}

TEST(LearningCurveTest, UnwritablePathNamesTheFile) {
  const TrainerConfig c = testing::TinyConfig();
  const nn::ActorCriticConfig net = testing::NetOf(c);
  CurveOptions options;
  options.eval_episodes = 0;
  options.path = "/nonexistent-dir/curve.csv";
  LearningCurve curve(c.env, net, options);
  try {
    curve.Record(InitialParams(net), 1.0, 1, 1);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/curve.csv"), std::string::npos);
  }
}

}  // namespace
}  // namespace deepig::a3c
