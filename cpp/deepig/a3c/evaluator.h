// Monte Carlo evaluation of a policy on fixed held-out seeds: every episode's AUC
// (sum of e_t, t = 1..nt) and collisions, all episodes stepped in lockstep so that one
// batched forward serves every robot of every episode.
#ifndef DEEPIG_A3C_EVALUATOR_H_
#define DEEPIG_A3C_EVALUATOR_H_

#include <cstdint>
#include <vector>

#include "deepig/a3c/policy.h"
#include "deepig/a3c/shield.h"
#include "deepig/env/config.h"
#include "deepig/env/episode_recorder.h"
#include "deepig/gp/kernel.h"

namespace deepig::a3c {

struct EvalResult {
  std::vector<double> auc;      // per episode
  std::vector<int> collisions;  // robot-steps with a collision, per episode
  double mean_auc = 0.0;
  double std_auc = 0.0;
  double collision_rate = 0.0;  // share of episodes with at least one collision
  double collisions_per_episode = 0.0;
};

// Runs one episode per seed (World::Reset(seed)) and records every metric of
// EpisodeBatch (with entropy_gp, the GP posterior entropy too). Episodes run in
// batches of kEvalBatch, one batched forward per step for all their robots, the
// batches spread over num_threads threads. greedy: argmax actions; otherwise each
// episode samples from its own stream, seeded from its world seed and `action_seed`,
// so results never depend on the thread count. Throws std::invalid_argument for a
// config the policy cannot read (observation size), bad hyperparameters or
// num_threads < 1. shield: the robots' actions pass through the rank-order collision
// shield (shield.h) with the rule shield_rule before each step.
EpisodeBatch EvaluateEpisodes(const Policy& policy, const Config& env,
                              const std::vector<uint64_t>& seeds, bool greedy,
                              uint64_t action_seed = 0, int num_threads = 1,
                              const gp::Hyper* entropy_gp = nullptr, bool shield = false,
                              ShieldRule shield_rule = ShieldRule::kIntent);
inline constexpr int kEvalBatch = 32;

// The action stream seed of the episode with world seed `world_seed`.
uint64_t EpisodeActionSeed(uint64_t world_seed, uint64_t action_seed);

// EvaluateEpisodes on one thread, summarised (the trainer's learning-curve rows).
EvalResult Evaluate(const Policy& policy, const Config& env, const std::vector<uint64_t>& seeds,
                    bool greedy, uint64_t action_seed = 0, bool shield = false,
                    ShieldRule shield_rule = ShieldRule::kIntent);

// The fixed held-out evaluation seeds: base + i for i < count (base far from the
// training seeds).
std::vector<uint64_t> EvalSeeds(int count, uint64_t base = 1'000'000'007ULL);

}  // namespace deepig::a3c

#endif  // DEEPIG_A3C_EVALUATOR_H_
