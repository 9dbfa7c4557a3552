#include "deepig/plan/evaluate.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace deepig::plan {

uint64_t PlannerSeed(uint64_t seed, uint64_t planner_seed) {
  uint64_t s = seed ^ 0x6a09e667f3bcc909ull;
  uint64_t a = SplitMix64(&s);
  uint64_t t = planner_seed ^ 0xbb67ae8584caa73bull;
  return a ^ SplitMix64(&t);
}

Evaluation Evaluate(const Config& config, const Planner& prototype,
                    const std::vector<uint64_t>& seeds, int num_threads,
                    const gp::Hyper* entropy_gp) {
  config.Validate();
  if (seeds.empty()) throw std::invalid_argument("evaluate: no seeds given");
  if (num_threads < 1) throw std::invalid_argument("evaluate: num_threads must be >= 1");
  if (entropy_gp) entropy_gp->Validate();
  const int b = static_cast<int>(seeds.size());
  const int nt = config.nt;
  Evaluation out;
  out.Allocate(b, nt, entropy_gp != nullptr);

  ThreadPool pool(std::min(num_threads, b));
  pool.ParallelFor(b, [&](int begin, int end) {
    World world(config);
    std::unique_ptr<Planner> planner = prototype.Clone();
    EpisodeRecorder recorder(config, entropy_gp);
    std::vector<int> actions(static_cast<size_t>(config.num_robots));
    for (int i = begin; i < end; ++i) {
      world.Reset(seeds[i]);
      planner->Seed(PlannerSeed(seeds[i], prototype.options().seed));
      planner->Reset(world);
      recorder.Begin(world);
      for (int t = 1; t <= nt; ++t) {
        planner->Act(world, actions.data());
        world.Step(actions.data());
        recorder.Step(world);
      }
      recorder.Finish(world, i, &out);
    }
  });
  return out;
}

PlannerBatch::PlannerBatch(const Planner& prototype, int num_envs, int num_threads)
    : pool_(std::max(1, std::min(num_threads, std::max(num_envs, 1)))) {
  if (num_envs < 1) throw std::invalid_argument("PlannerBatch: num_envs must be >= 1");
  for (int i = 0; i < num_envs; ++i) {
    planners_.push_back(prototype.Clone());
    planners_.back()->Seed(PlannerSeed(static_cast<uint64_t>(i), prototype.options().seed));
  }
}

void PlannerBatch::Act(const VecEnv& env, int* actions) {
  if (env.num_envs() != num_envs()) {
    throw std::invalid_argument("PlannerBatch holds " + std::to_string(num_envs()) +
                                " planners, the VecEnv has " + std::to_string(env.num_envs()) +
                                " environments");
  }
  const int n = env.num_robots();
  pool_.ParallelFor(num_envs(), [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      planners_[static_cast<size_t>(i)]->Act(env.world(i), actions + static_cast<size_t>(i) * n);
    }
  });
}

}  // namespace deepig::plan
