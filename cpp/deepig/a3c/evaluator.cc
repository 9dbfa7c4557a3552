#include "deepig/a3c/evaluator.h"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "deepig/a3c/shield.h"
#include "deepig/common/thread_pool.h"
#include "deepig/env/world.h"

namespace deepig::a3c {

std::vector<uint64_t> EvalSeeds(int count, uint64_t base) {
  std::vector<uint64_t> seeds(static_cast<size_t>(std::max(count, 0)));
  for (size_t i = 0; i < seeds.size(); ++i) seeds[i] = base + i;
  return seeds;
}

EpisodeBatch EvaluateEpisodes(const Policy& policy, const Config& env,
                              const std::vector<uint64_t>& seeds, bool greedy, uint64_t action_seed,
                              int num_threads, const gp::Hyper* entropy_gp, bool shield,
                              ShieldRule shield_rule) {
  env.Validate();
  if (env.obs_height != policy.net().in_height || env.obs_width != policy.net().in_width) {
    throw std::invalid_argument(
        "the policy's input size (" + std::to_string(policy.net().in_height) + "x" +
        std::to_string(policy.net().in_width) + ") does not match the observation size (" +
        std::to_string(env.obs_height) + "x" + std::to_string(env.obs_width) + ")");
  }
  if (num_threads < 1) throw std::invalid_argument("num_threads must be >= 1");
  if (entropy_gp) entropy_gp->Validate();
  const int episodes = static_cast<int>(seeds.size());
  EpisodeBatch out;
  out.Allocate(episodes, env.nt, entropy_gp != nullptr);
  if (episodes == 0) return out;
  const int n = env.num_robots;
  const int na = policy.net().actions;
  const size_t plane = static_cast<size_t>(env.obs_height) * env.obs_width;
  const int num_batches = (episodes + kEvalBatch - 1) / kEvalBatch;

  ThreadPool pool(std::min(num_threads, num_batches));
  pool.ParallelFor(num_batches, [&](int first, int last) {
    // One network scratch per thread: Policy::Act serialises calls on one instance.
    const Policy local(policy.net(), policy.params());
    std::vector<std::unique_ptr<World>> worlds;
    std::vector<EpisodeRecorder> recorders;
    std::vector<Rng> rngs;
    for (int j = 0; j < kEvalBatch; ++j) {
      worlds.push_back(std::make_unique<World>(env));
      recorders.emplace_back(env, entropy_gp);
      rngs.emplace_back(0);
    }
    const size_t max_batch = static_cast<size_t>(kEvalBatch) * n;
    std::vector<float> obs(max_batch * plane), h(max_batch * policy.hidden());
    std::vector<float> c(h.size()), log_probs(max_batch * na);
    std::vector<int> actions(max_batch);
    for (int bi = first; bi < last; ++bi) {
      const int e0 = bi * kEvalBatch;
      const int count = std::min(kEvalBatch, episodes - e0);
      const int batch = count * n;
      for (int j = 0; j < count; ++j) {
        const uint64_t seed = seeds[static_cast<size_t>(e0 + j)];
        worlds[j]->Reset(seed);
        recorders[j].Begin(*worlds[j]);
        rngs[j].Seed(EpisodeActionSeed(seed, action_seed));
      }
      std::fill(h.begin(), h.end(), 0.0f);
      std::fill(c.begin(), c.end(), 0.0f);
      for (int t = 0; t < env.nt; ++t) {
        for (int j = 0; j < count; ++j) {
          worlds[j]->RenderObservations(obs.data() + static_cast<size_t>(j) * n * plane);
        }
        local.Act(batch, obs.data(), h.data(), c.data(), /*greedy=*/true, nullptr, actions.data(),
                  nullptr, log_probs.data());
        for (int j = 0; j < count; ++j) {
          int* act = actions.data() + static_cast<size_t>(j) * n;
          if (!greedy) {
            for (int m = 0; m < n; ++m) {
              act[m] = ChooseAction(log_probs.data() + (static_cast<size_t>(j) * n + m) * na, na,
                                    false, &rngs[j]);
            }
          }
          if (shield) {
            ShieldActions(env, worlds[j]->positions(),
                          log_probs.data() + static_cast<size_t>(j) * n * na, na, greedy, &rngs[j],
                          act, shield_rule);
          }
          worlds[j]->Step(act);
          recorders[j].Step(*worlds[j]);
        }
      }
      for (int j = 0; j < count; ++j) recorders[j].Finish(*worlds[j], e0 + j, &out);
    }
  });
  return out;
}

uint64_t EpisodeActionSeed(uint64_t world_seed, uint64_t action_seed) {
  uint64_t s = world_seed ^ 0x3c6ef372fe94f82bull;
  uint64_t a = SplitMix64(&s);
  uint64_t t = action_seed ^ 0xa54ff53a5f1d36f1ull;
  return a ^ SplitMix64(&t);
}

EvalResult Evaluate(const Policy& policy, const Config& env, const std::vector<uint64_t>& seeds,
                    bool greedy, uint64_t action_seed, bool shield, ShieldRule shield_rule) {
  EvalResult result;
  if (seeds.empty()) return result;
  const EpisodeBatch batch =
      EvaluateEpisodes(policy, env, seeds, greedy, action_seed, 1, nullptr, shield, shield_rule);
  const int episodes = batch.num_episodes;
  double sum = 0.0, sum2 = 0.0;
  int with_collision = 0, total_collisions = 0;
  for (int e = 0; e < episodes; ++e) {
    const double auc = batch.auc[static_cast<size_t>(e)];
    const int collisions = batch.collisions[static_cast<size_t>(e)];
    result.auc.push_back(auc);
    result.collisions.push_back(collisions);
    sum += auc;
    sum2 += auc * auc;
    with_collision += collisions > 0 ? 1 : 0;
    total_collisions += collisions;
  }
  result.mean_auc = sum / episodes;
  result.std_auc = std::sqrt(std::max(0.0, sum2 / episodes - result.mean_auc * result.mean_auc));
  result.collision_rate = static_cast<double>(with_collision) / episodes;
  result.collisions_per_episode = static_cast<double>(total_collisions) / episodes;
  return result;
}

}  // namespace deepig::a3c
