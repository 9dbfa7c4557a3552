// The parameter server: the trainer's initial network, Adam steps and counters;
// checkpoints in the trainer's format that resume the optimiser exactly and that Trainer
// and ParameterServer read from each other; concurrent Apply / CopyParams / Save from
// several threads (also built under ThreadSanitizer by `make cpp-tsan`).
#include "deepig/a3c/parameter_server.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "deepig/a3c/gradient_worker.h"
#include "deepig/a3c/test_support.h"
#include "deepig/a3c/trainer.h"

namespace deepig::a3c {
namespace {

using testing::NetOf;
using testing::Ramp;

TrainerConfig Tiny() {
  TrainerConfig c = testing::TinyConfig();
  c.threads = 2;
  c.max_agent_steps = 400;
  c.eval_episodes = 2;
  c.seed = 3;
  return c;
}

std::string TempPath(const std::string& name) {
  return "/tmp/deepig_ps_" + std::to_string(::getpid()) + "_" + name;
}

TEST(ParameterServerTest, StartsFromTheTrainersNetworkAndCounts) {
  const TrainerConfig c = Tiny();
  ParameterServer server(NetOf(c), c.adam, c.seed, "{\"x\": 1}");
  Trainer trainer(c);
  EXPECT_EQ(server.Params(), trainer.params());
  EXPECT_EQ(server.num_params(), trainer.params().size());
  const auto before = server.Params();
  EXPECT_EQ(server.Apply(Ramp(server.num_params(), 1e-3f).data(), 40, 0), 1);
  EXPECT_EQ(server.Apply(Ramp(server.num_params(), 1e-3f).data(), 40, 2), 2);
  EXPECT_EQ(server.updates(), 2);
  EXPECT_EQ(server.env_steps(), 80);
  EXPECT_EQ(server.episodes(), 2);
  EXPECT_NE(server.Params(), before);
  EXPECT_EQ(server.metadata(), "{\"x\": 1}");
  nn::AdamConfig bad = c.adam;
  bad.lr = -1;
  EXPECT_THROW(ParameterServer(NetOf(c), bad, 0), std::invalid_argument);
}

TEST(ParameterServerTest, CheckpointResumesTheOptimiserExactly) {
  const TrainerConfig c = Tiny();
  const std::string path = TempPath("resume.ckpt");
  ParameterServer a(NetOf(c), c.adam, c.seed, "meta");
  for (int i = 0; i < 3; ++i)
    a.Apply(Ramp(a.num_params(), 1e-2f * static_cast<float>(i + 1)).data(), 10, 1);
  a.set_wall_seconds(12.5);
  a.Save(path);

  ParameterServer b(NetOf(c), c.adam, /*seed=*/99);
  b.Resume(path);
  EXPECT_EQ(b.Params(), a.Params());
  EXPECT_EQ(b.updates(), 3);
  EXPECT_EQ(b.env_steps(), 30);
  EXPECT_EQ(b.episodes(), 3);
  EXPECT_DOUBLE_EQ(b.wall_seconds(), 12.5);
  // The same next gradient gives the same parameters only if the Adam moments and step
  // counts came back too (a fresh Adam would take a step of lr in every coordinate).
  const auto g = Ramp(a.num_params(), -3e-2f);
  a.Apply(g.data(), 0, 0);
  b.Apply(g.data(), 0, 0);
  EXPECT_EQ(b.Params(), a.Params());
  const Checkpoint ck = LoadCheckpoint(path);
  ASSERT_TRUE(ck.has_optimizer);
  EXPECT_EQ(ck.metadata, "meta");
  std::remove(path.c_str());
}

TEST(ParameterServerTest, TrainerAndServerReadEachOthersCheckpoints) {
  TrainerConfig c = Tiny();
  const std::string from_server = TempPath("server.ckpt"), from_trainer = TempPath("trainer.ckpt");
  ParameterServer server(NetOf(c), c.adam, c.seed);
  server.Apply(Ramp(server.num_params(), 1e-2f).data(), 20, 0);
  server.Save(from_server);
  Trainer trainer(c);
  trainer.Resume(from_server);
  EXPECT_EQ(trainer.params(), server.Params());
  EXPECT_EQ(trainer.updates(), 1);
  trainer.Train({});
  trainer.Save(from_trainer);
  ParameterServer back(NetOf(c), c.adam, 0);
  back.Resume(from_trainer);
  EXPECT_EQ(back.Params(), trainer.params());
  EXPECT_EQ(back.updates(), trainer.updates());
  EXPECT_EQ(back.env_steps(), trainer.env_steps());

  nn::ActorCriticConfig other = NetOf(c);
  other.in_height = other.in_width = 16;
  ParameterServer wrong(other, c.adam, 0);
  EXPECT_THROW(wrong.Resume(from_server), std::invalid_argument);
  EXPECT_THROW(back.Resume(TempPath("missing.ckpt")), std::invalid_argument);
  std::remove(from_server.c_str());
  std::remove(from_trainer.c_str());
}

// The distributed structure in one process: two workers pull, roll out and push to one
// server while a third thread snapshots and checkpoints it.
TEST(ParameterServerTest, ConcurrentWorkersAndCheckpoints) {
  const TrainerConfig c = Tiny();
  const std::string path = TempPath("concurrent.ckpt");
  ParameterServer server(NetOf(c), c.adam, c.seed);
  constexpr int kRollouts = 6;
  std::vector<std::thread> threads;
  for (int w = 0; w < 2; ++w) {
    threads.emplace_back([&server, &c, w] {
      GradientWorker worker(c, w);
      for (int i = 0; i < kRollouts; ++i) {
        server.CopyParams(worker.mutable_params());
        const RolloutResult r = worker.Rollout();
        server.Apply(worker.grads().data(), r.agent_steps, r.episodes);
      }
    });
  }
  std::atomic<int> saves{0};
  threads.emplace_back([&] {
    std::vector<float> snapshot(server.num_params());
    while (server.updates() < 2 * kRollouts) {
      server.CopyParams(snapshot.data());
      server.set_wall_seconds(1.0 + saves.load());
      server.Save(path);
      saves.fetch_add(1);
    }
  });
  for (auto& t : threads) t.join();
  EXPECT_EQ(server.updates(), 2 * kRollouts);
  // 6 rollouts of 5, 5, 2, 5, 5, 2 steps per worker, 2 units x 2 robots each.
  EXPECT_EQ(server.env_steps(), 2 * 24 * 4);
  EXPECT_EQ(server.episodes(), 2 * 2 * 2);
  EXPECT_GE(saves.load(), 1);
  ParameterServer loaded(NetOf(c), c.adam, 0);
  EXPECT_NO_THROW(loaded.Resume(path));  // never a torn file
  std::remove(path.c_str());
}

}  // namespace
}  // namespace deepig::a3c
