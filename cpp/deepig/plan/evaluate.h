// Running planners on many episodes (paper Figs. 5-7 and the AUC metric), in parallel.
#ifndef DEEPIG_PLAN_EVALUATE_H_
#define DEEPIG_PLAN_EVALUATE_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "deepig/common/thread_pool.h"
#include "deepig/env/episode_recorder.h"
#include "deepig/env/vec_env.h"
#include "deepig/gp/kernel.h"
#include "deepig/plan/planner.h"

namespace deepig::plan {

// Per-episode NRMSE curves, AUC, collisions, coverage, cover steps and (with an
// entropy GP) posterior entropy: see deepig/env/episode_recorder.h.
using Evaluation = EpisodeBatch;

// Runs one episode per seed: episode i is World(config).Reset(seeds[i]) driven by a
// fresh clone of `prototype` reseeded with PlannerSeed(seeds[i], prototype seed), for
// nt steps. Episodes run on num_threads threads (ThreadPool); results never depend on
// the thread count. With entropy_gp, also records the GP posterior entropy
// (GridGp::Entropy) of that GP conditioned on every measurement after each step
// (paper Fig. 7c). Throws std::invalid_argument for bad config, no seeds, or a bad
// entropy_gp.
Evaluation Evaluate(const Config& config, const Planner& prototype,
                    const std::vector<uint64_t>& seeds, int num_threads,
                    const gp::Hyper* entropy_gp = nullptr);

// The planner's own seed for the episode with world seed `seed`: decorrelated from the
// world's stream (which Rng(seed) drives).
uint64_t PlannerSeed(uint64_t seed, uint64_t planner_seed);

// One planner per environment of a VecEnv: Act writes num_envs x num_robots actions.
class PlannerBatch {
 public:
  PlannerBatch(const Planner& prototype, int num_envs, int num_threads);
  // actions: num_envs x num_robots, row-major. env.num_envs() must equal num_envs.
  void Act(const VecEnv& env, int* actions);
  int num_envs() const { return static_cast<int>(planners_.size()); }
  Planner& planner(int i) { return *planners_[static_cast<size_t>(i)]; }

 private:
  std::vector<std::unique_ptr<Planner>> planners_;
  ThreadPool pool_;
};

}  // namespace deepig::plan

#endif  // DEEPIG_PLAN_EVALUATE_H_
