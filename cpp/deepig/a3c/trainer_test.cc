// Short MR-A3C runs: counters advance from every worker, the curve is written, a
// checkpoint resumes. Also built under ThreadSanitizer by `make test`.
#include "deepig/a3c/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>

#include "deepig/a3c/test_support.h"

namespace deepig::a3c {
namespace {

TrainerConfig Tiny() {
  TrainerConfig c = testing::TinyConfig();
  c.threads = 2;
  c.max_agent_steps = 800;
  c.eval_episodes = 3;
  c.eval_interval_seconds = 0.05;
  return c;
}

TEST(TrainerTest, TrainsResumesAndWritesCurve) {
  const std::string dir = "/tmp/deepig_trainer_" + std::to_string(::getpid());
  TrainerConfig c = Tiny();
  c.curve_path = dir + "_curve.csv";
  c.checkpoint_path = dir + ".ckpt";
  std::remove(c.curve_path.c_str());
  Trainer trainer(c);
  const auto before = trainer.params();
  int ticks = 0;
  const auto rows = trainer.Train([&](const Progress& p) {
    ++ticks;
    EXPECT_GE(p.budget_fraction, 0.0);
    return true;
  });
  EXPECT_GE(trainer.env_steps(), 800);
  // Each rollout is at most tmax steps of 2 units x 2 robots.
  EXPECT_GE(trainer.updates(), 800 / (5 * 4));
  EXPECT_NE(before, trainer.params());
  ASSERT_GE(rows.size(), 2u);
  EXPECT_GT(rows.back().mean_auc, 0.0);
  std::ifstream curve(c.curve_path);
  std::string header;
  std::getline(curve, header);
  EXPECT_EQ(header,
            "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate,steps_per_second,"
            "entropy,policy_loss,value_loss,value_error,grad_norm,mean_reward,"
            "train_collision_rate,unsafe_mass,teacher_prob,lr");
  // A trained row carries the updates' statistics (TrainingStats).
  EXPECT_GT(rows.back().train.updates, 0);
  EXPECT_GT(rows.back().train.entropy, 0.0);
  EXPECT_GT(rows.back().train.grad_norm, 0.0);
  EXPECT_GT(rows.back().steps_per_second, 0.0);
  // Two robots on 4 x 4 meet: an untrained policy puts probability on unsafe moves.
  EXPECT_GT(rows.back().train.unsafe_mass, 0.0);
  EXPECT_LE(rows.back().train.unsafe_mass, 1.0);
  EXPECT_EQ(rows.back().train.teacher_prob, 0.0);             // no teacher
  for (const CurveRow& r : rows) EXPECT_EQ(r.lr, c.adam.lr);  // the constant schedule

  Trainer resumed(c);
  resumed.Resume(c.checkpoint_path);
  EXPECT_EQ(resumed.updates(), trainer.updates());
  EXPECT_EQ(resumed.params(), trainer.params());
  resumed.Train({});
  EXPECT_GT(resumed.updates(), trainer.updates());

  TrainerConfig other = Tiny();
  other.env.obs_height = 16;
  other.env.obs_width = 16;
  Trainer wrong(other);
  EXPECT_THROW(wrong.Resume(c.checkpoint_path), std::invalid_argument);
  std::remove(c.curve_path.c_str());
  std::remove(c.checkpoint_path.c_str());
}

// A curve begun by an older version (six columns) keeps six columns when resumed.
TEST(TrainerTest, OldCurveKeepsItsColumns) {
  TrainerConfig c = Tiny();
  c.curve_path = ::testing::TempDir() + "/old_curve.csv";
  {
    std::ofstream old(c.curve_path);
    old << "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate\n"
        << "0.000,0,0,1.0,0.0,0.0\n";
  }
  Trainer trainer(c);
  trainer.Train({});
  std::ifstream curve(c.curve_path);
  std::string line;
  int lines = 0;
  while (std::getline(curve, line)) {
    ++lines;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 5) << line;
  }
  EXPECT_GE(lines, 3);
  std::remove(c.curve_path.c_str());
}

// A linear schedule on a time budget: every periodic row's rate is the line at the
// row's own time (the trainer sets the rate and makes the row from one clock reading),
// the start row's is lr, and a second call starts again from lr.
TEST(TrainerTest, TheLearningRateFollowsTheSchedule) {
  TrainerConfig c = Tiny();
  c.max_agent_steps = 0;
  c.max_seconds = 3.0;
  c.eval_interval_seconds = 0.3;
  c.lr_schedule = "linear";
  c.adam.lr = 1e-3;
  c.lr_final = 1e-4;
  Trainer trainer(c);
  const auto rows = trainer.Train({});
  ASSERT_GE(rows.size(), 3u) << "no periodic row in 3 s";
  EXPECT_EQ(rows.front().lr, 1e-3);
  for (size_t i = 1; i + 1 < rows.size(); ++i) {
    const double f = rows[i].wall_seconds / c.max_seconds;
    EXPECT_NEAR(rows[i].lr, 1e-3 + (1e-4 - 1e-3) * f, 1e-12) << "row " << i << " at f " << f;
    EXPECT_LT(rows[i].lr, rows[i - 1].lr);
  }
  // The last row has the last tick's rate: at or below the previous row's.
  EXPECT_LE(rows.back().lr, rows[rows.size() - 2].lr);
  EXPECT_GE(rows.back().lr, 1e-4);
  EXPECT_EQ(trainer.Train({}).front().lr, 1e-3);
}

TEST(TrainerTest, TickCanStopEarly) {
  TrainerConfig c = Tiny();
  c.max_agent_steps = 0;
  c.max_seconds = 60;
  Trainer trainer(c);
  int ticks = 0;
  trainer.Train([&](const Progress&) { return ++ticks < 3; });
  EXPECT_EQ(ticks, 3);
}

TEST(TrainerTest, RejectsBadOptions) {
  TrainerConfig c = Tiny();
  c.threads = 0;
  EXPECT_THROW(Trainer{c}, std::invalid_argument);
  c = Tiny();
  c.max_agent_steps = 0;
  c.max_seconds = 0;
  EXPECT_THROW(Trainer{c}, std::invalid_argument);
  c = Tiny();
  c.hyper.gamma = 1.5;
  EXPECT_THROW(Trainer{c}, std::invalid_argument);
  // The schedule's options, each refused by name.
  const auto refuses = [](const TrainerConfig& bad, const std::string& name) {
    try {
      bad.Validate();
      ADD_FAILURE() << "accepted a bad " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  c = Tiny();
  c.lr_schedule = "step";
  refuses(c, "lr_schedule");
  try {
    c.Validate();
  } catch (const std::invalid_argument& e) {  // common/choice.h's wording
    EXPECT_STREQ(e.what(), "lr_schedule must be one of constant, linear, cosine; got 'step'");
  }
  c = Tiny();
  c.lr_schedule = "cosine";
  c.lr_final = 2 * c.adam.lr;  // a schedule that falls: lr_final <= lr
  refuses(c, "lr_final");
  c.lr_final = -1e-5;
  refuses(c, "lr_final");
  c = Tiny();
  c.lr_final = 1e-5;  // an end without a schedule that reaches it
  refuses(c, "lr_final");
  // The posterior teacher's sample count: in [1, 4096], and only for that teacher.
  c = Tiny();
  c.imitation_coef = 1.0;
  c.imitation_teacher = "posterior";
  for (int bad : {0, -1, kMaxTeacherSamples + 1}) {
    c.teacher_samples = bad;
    refuses(c, "teacher_samples");
  }
  c.teacher_samples = kMaxTeacherSamples;
  c.Validate();
  // It models the boxes generator only: another task is refused by the config check.
  c.teacher_samples = 64;
  c.env.generator = "gaussian";
  refuses(c, "imitation_teacher");
  c.env.generator = "boxes";
  c.env.noise_std = 0.1;
  refuses(c, "imitation_teacher");
  c.env.noise_std = 0.0;
  c.teacher_samples = 128;
  c.imitation_teacher = "oracle";
  refuses(c, "teacher_samples");
  c.teacher_samples = 64;
  c.Validate();
  // Rollouts beyond the memory limit are refused by name before anything is allocated.
  c = Tiny();
  c.units_per_thread = 4096;
  c.tmax = 10000;
  try {
    c.Validate();
    FAIL() << "accepted rollouts of hundreds of GB";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("units_per_thread"), std::string::npos) << e.what();
  }
  c = Tiny();
  c.env.rows = c.env.cols = 200;
  c.env.obs_height = c.env.obs_width = 4096;
  c.units_per_thread = 1;
  c.tmax = 1;
  c.threads = 256;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace deepig::a3c
