// One-thread profile of an MR-A3C worker: rollouts (forward, loss, BPTT, clipping) plus
// the Adam step, on the default task (boxes, 10x10, N = 1), without Python. For `perf`:
//   cmake -S . -B build/bench -DDEEPIG_BUILD_BENCHMARKS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
//   cmake --build build/bench --target rollout_profile
//   perf record -g build/bench/rollout_profile 10 8
// Arguments: seconds (default 5), units (default 8), threads (default 1: each thread a
// worker of its own on one shared GlobalNetwork, as in the trainer). Prints agent-steps
// per second, and the rate of the thread's fastest tenth of rollouts (the 10th percentile
// of the time per agent-step): on a shared machine it moves far less from run to run than
// the mean, so it is the number to compare two builds by.
#include <algorithm>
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
  // Seconds per agent-step of every rollout, per thread.
  std::vector<std::vector<double>> per_step(static_cast<size_t>(config.threads));
  // Start time (seconds since the run began) of every rollout, for DEEPIG_ROLLOUT_TRACE.
  std::vector<std::vector<double>> begin_at(static_cast<size_t>(config.threads));
  std::vector<std::thread> threads;
  for (int i = 0; i < config.threads; ++i) {
    threads.emplace_back([&, i] {
      RolloutWorker& w = *workers[static_cast<size_t>(i)];
      while (std::chrono::duration<double>(Clock::now() - start).count() < seconds) {
        const auto t0 = Clock::now();
        const int n = w.RunRollout();
        const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
        steps[static_cast<size_t>(i)] += n;
        if (n > 0) {
          per_step[static_cast<size_t>(i)].push_back(dt / n);
          begin_at[static_cast<size_t>(i)].push_back(
              std::chrono::duration<double>(t0 - start).count());
        }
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
  // DEEPIG_ROLLOUT_TRACE=path writes "thread start_s agent_steps_per_s" per rollout, to
  // see whether slow rollouts come in phases shared by the threads.
  if (const char* trace = std::getenv("DEEPIG_ROLLOUT_TRACE")) {
    if (FILE* f = std::fopen(trace, "w")) {
      for (size_t t = 0; t < per_step.size(); ++t) {
        for (size_t r = 0; r < per_step[t].size(); ++r) {
          std::fprintf(f, "%zu %.6f %.1f\n", t, begin_at[t][r], 1.0 / per_step[t][r]);
        }
      }
      std::fclose(f);
    }
  }
  std::vector<double> all;
  for (const auto& v : per_step) all.insert(all.end(), v.begin(), v.end());
  if (!all.empty()) {
    std::sort(all.begin(), all.end());
    const auto at = [&all](double q) {
      return 1.0 / all[static_cast<size_t>(q * static_cast<double>(all.size() - 1))];
    };
    std::printf("fastest tenth of %zu rollouts: %.0f agent-steps/s per thread\n", all.size(),
                at(0.1));
    std::printf("per-thread rate by rollout: median %.0f, p90 %.0f, slowest %.0f\n", at(0.5),
                at(0.9), at(1.0));
  }
  return 0;
}
