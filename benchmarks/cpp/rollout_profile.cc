// One-thread profile of an MR-A3C worker: rollouts (forward, loss, BPTT, clipping) plus
// the Adam step, on the default task (boxes, 10x10, N = 1), without Python. For `perf`:
//   cmake -S . -B build/bench -DDEEPIG_BUILD_BENCHMARKS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
//   cmake --build build/bench --target rollout_profile
//   perf record -g build/bench/rollout_profile 10 8
// Arguments: seconds (default 5), units (default 8). Prints agent-steps per second.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "deepig/a3c/global_network.h"
#include "deepig/a3c/gradient_worker.h"
#include "deepig/nn/actor_critic.h"

int main(int argc, char** argv) {
  using deepig::a3c::GradientWorker;
  using deepig::a3c::TrainerConfig;
  const double seconds = argc > 1 ? std::atof(argv[1]) : 5.0;
  TrainerConfig config;
  config.units_per_thread = argc > 2 ? std::atoi(argv[2]) : 8;
  config.threads = 1;
  GradientWorker worker(config, 0);
  std::vector<float> init(worker.num_params());
  deepig::nn::ActorCritic<float>(worker.layout().config()).Initialize(1, init.data());
  deepig::a3c::GlobalNetwork global(worker.layout(), init, config.adam);
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  long long steps = 0;
  double elapsed = 0.0;
  while (elapsed < seconds) {
    global.CopyParams(worker.mutable_params());
    steps += worker.Rollout().agent_steps;
    global.ApplyGradients(worker.grads().data());
    elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  }
  std::printf("%lld agent-steps in %.2f s: %.0f agent-steps/s (1 thread, %d units)\n", steps,
              elapsed, static_cast<double>(steps) / elapsed, config.units_per_thread);
  return 0;
}
