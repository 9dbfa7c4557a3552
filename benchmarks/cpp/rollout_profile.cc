// One-thread profile of an MR-A3C worker: rollouts (forward, loss, BPTT, clipping) plus
// the Adam step, on the default task (boxes, 10x10, N = 1), without Python. For `perf`:
//   cmake -S . -B build/bench -DDEEPIG_BUILD_BENCHMARKS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
//   cmake --build build/bench --target rollout_profile
//   perf record -g build/bench/rollout_profile 10 8
// Arguments: seconds (default 5), units (default 8), threads (default 1: each thread a
// worker of its own on one shared GlobalNetwork, as in the trainer). Prints agent-steps
// per second.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>
#include <vector>

#include "deepig/a3c/global_network.h"
#include "deepig/a3c/gradient_worker.h"
#include "deepig/a3c/rollout_worker.h"
#include "deepig/nn/actor_critic.h"

int main(int argc, char** argv) {
  using deepig::a3c::GradientWorker;
  using deepig::a3c::RolloutWorker;
  using deepig::a3c::TrainerConfig;
  const double seconds = argc > 1 ? std::atof(argv[1]) : 5.0;
  TrainerConfig config;
  config.units_per_thread = argc > 2 ? std::atoi(argv[2]) : 8;
  config.threads = argc > 3 ? std::atoi(argv[3]) : 1;
  // The trainer's worker loop (RolloutWorker::RunRollout: re-sync, rollout, update).
  const GradientWorker probe(config, 0);
  std::vector<float> init(probe.num_params());
  deepig::nn::ActorCritic<float>(probe.layout().config()).Initialize(1, init.data());
  deepig::a3c::GlobalNetwork global(probe.layout(), init, config.adam);
  std::vector<std::unique_ptr<RolloutWorker>> workers;
  for (int i = 0; i < config.threads; ++i) {
    workers.push_back(std::make_unique<RolloutWorker>(config, &global, i));
  }
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::vector<long long> steps(static_cast<size_t>(config.threads), 0);
  std::vector<std::thread> threads;
  for (int i = 0; i < config.threads; ++i) {
    threads.emplace_back([&, i] {
      RolloutWorker& w = *workers[static_cast<size_t>(i)];
      while (std::chrono::duration<double>(Clock::now() - start).count() < seconds) {
        steps[static_cast<size_t>(i)] += w.RunRollout();
      }
    });
  }
  for (auto& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  long long total = 0;
  for (long long s : steps) total += s;
  std::printf("%lld agent-steps in %.2f s: %.0f agent-steps/s (%d threads, %d units each)\n", total,
              elapsed, static_cast<double>(total) / elapsed, config.threads,
              config.units_per_thread);
  return 0;
}
