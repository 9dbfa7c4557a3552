// B independent DeepIG worlds x N robots, stepped in parallel on a thread pool
// (envpool-style). Workers write observations, rewards and flags straight into
// preallocated batch buffers, which the Python bindings expose as numpy arrays without
// copying.
//
// Seeding: Reset(seed) seeds world i with seed + i, so world i of a VecEnv replays
// exactly what a single World reset with seed + i does (the Gymnasium vector-env
// convention); results never depend on the thread count.
//
// Autoreset (same-step): when a step truncates world i, that step's scalars (rewards,
// nrmse, truncated, episode_auc, ...) describe the finished episode, the final
// observations go to final_observations, and the world is reset at once, so
// observations and positions already belong to the next episode.
#ifndef DEEPIG_ENV_VEC_ENV_H_
#define DEEPIG_ENV_VEC_ENV_H_

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "deepig/common/thread_pool.h"
#include "deepig/env/world.h"

namespace deepig {

class VecEnv {
 public:
  VecEnv(const Config& config, int num_envs, int num_threads, bool autoreset = true);

  // Reseeds world i with seed + i and resets every world.
  void Reset(uint64_t seed);
  // Reseeds world i with seeds[i] (one per world) and resets every world.
  void Reset(const std::vector<uint64_t>& seeds);
  // Resets every world, continuing each world's own random stream.
  void Reset();
  // actions: num_envs x num_robots, row-major. obs_out: where to write observations
  // (num_envs x num_robots x H x W floats); null means the internal buffer.
  // Throws std::invalid_argument for an action outside [0, 4), std::logic_error before
  // reset or (without autoreset) when a world's episode is over; state is then unchanged.
  // Reset and Step may be called from any thread but not concurrently: a concurrent call
  // throws std::logic_error instead of racing.
  void Step(const int* actions, float* obs_out = nullptr);

  // Approximate bytes num_envs worlds of config and their batch buffers take, and the
  // limit the constructor enforces (std::length_error naming num_envs beyond it).
  static double BytesNeeded(const Config& config, int num_envs);
  static double MemoryLimit();
  static void CheckMemory(const Config& config, int num_envs);
  // Worker threads are capped at min(num_threads, num_envs, kMaxThreads).
  static constexpr int kMaxThreads = 256;

  int num_envs() const { return num_envs_; }
  int num_robots() const { return config_.num_robots; }
  int num_threads() const { return pool_.num_threads(); }
  bool autoreset() const { return autoreset_; }
  const Config& config() const { return config_; }
  size_t obs_plane() const { return plane_; }
  // Not synchronised: only while no other thread steps this VecEnv.
  const World& world(int i) const { return *worlds_[static_cast<size_t>(i)]; }
  // Copies of world i's field and estimate (rows x cols), taken under the call lock.
  Grid FieldCopy(int i);
  Grid EstimateCopy(int i);

  // Batch buffers (row-major; shapes in comments).
  std::vector<float>& observations() { return observations_; }                // B,N,H,W
  std::vector<float>& final_observations() { return final_observations_; }    // B,N,H,W
  std::vector<float>& rewards() { return rewards_; }                          // B,N
  std::vector<uint8_t>& collided() { return collided_; }                      // B,N
  std::vector<double>& measurements() { return measurements_; }               // B,N
  std::vector<int32_t>& positions() { return positions_; }                    // B,N,2
  std::vector<double>& nrmse() { return nrmse_; }                             // B
  std::vector<int32_t>& steps() { return steps_; }                            // B
  std::vector<uint8_t>& truncated() { return truncated_; }                    // B
  std::vector<double>& episode_auc() { return episode_auc_; }                 // B
  std::vector<int32_t>& episode_collisions() { return episode_collisions_; }  // B
  std::vector<double>& coverage() { return coverage_; }                       // B

 private:
  // Validates the arguments and the config (before any allocation); the thread count.
  static int ValidatedThreads(const Config& config, int num_envs, int num_threads);

  void WriteState(int i, float* obs_out);
  void ResetRange(int begin, int end, float* obs_out);
  std::unique_lock<std::mutex> Exclusive();

  Config config_;
  int num_envs_;
  bool autoreset_;
  bool started_ = false;
  size_t plane_;  // H * W
  std::vector<std::unique_ptr<World>> worlds_;
  std::vector<uint64_t> pending_seeds_;
  ThreadPool pool_;
  std::mutex call_mu_;

  std::vector<float> observations_, final_observations_, rewards_;
  std::vector<uint8_t> collided_, truncated_;
  std::vector<double> measurements_, nrmse_, episode_auc_, coverage_;
  std::vector<int32_t> positions_, steps_, episode_collisions_;
};

}  // namespace deepig

#endif  // DEEPIG_ENV_VEC_ENV_H_
