#include "deepig/env/vec_env.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace deepig {

double VecEnv::BytesNeeded(const Config& c, int num_envs) {
  const double cells = static_cast<double>(c.num_cells());
  const double robots = c.num_robots;
  const double plane = static_cast<double>(c.obs_height) * c.obs_width;
  const double steps = static_cast<double>(c.nt) + 1;
  double world = cells * 48 + steps * robots * 24 + plane * 4;  // grids, histories, canvas
  if (c.estimator == "gp") world += steps * robots * (cells + steps * robots) * 8;
  const double batch = robots * plane * 4 * 2 + robots * 64;  // observations, per-robot
  return static_cast<double>(num_envs) * (world + batch);
}

double VecEnv::MemoryLimit() {
  constexpr double kCap = 16.0 * (1ULL << 30);
  double memory = kCap * 2;
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) memory = static_cast<double>(pages) * static_cast<double>(page);
  // A container's own limit (cgroup v2, then v1) when it is below the machine's RAM.
  for (const char* path :
       {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    if (FILE* f = std::fopen(path, "r")) {
      double limit = 0;
      if (std::fscanf(f, "%lf", &limit) == 1 && limit > 0) memory = std::min(memory, limit);
      std::fclose(f);
    }
  }
  return std::min(kCap, 0.5 * memory);
}

void VecEnv::CheckMemory(const Config& c, int num_envs) {
  const double need = BytesNeeded(c, num_envs), limit = MemoryLimit();
  if (need > limit) {
    char msg[256];
    std::snprintf(msg, sizeof(msg),
                  "num_envs: %d environments of this config need about %.2f GB, more than the "
                  "limit of %.2f GB (half this machine's memory, at most 16 GiB)",
                  num_envs, need / 1e9, limit / 1e9);
    throw std::length_error(msg);
  }
}

int VecEnv::ValidatedThreads(const Config& config, int num_envs, int num_threads) {
  if (num_envs < 1)
    throw std::invalid_argument("num_envs must be >= 1, got " + std::to_string(num_envs));
  if (num_threads < 1) {
    throw std::invalid_argument("num_threads must be >= 1, got " + std::to_string(num_threads));
  }
  config.Validate();
  CheckMemory(config, num_envs);
  return std::min({num_threads, num_envs, kMaxThreads});
}

VecEnv::VecEnv(const Config& config, int num_envs, int num_threads, bool autoreset)
    : config_(config),
      num_envs_(num_envs),
      autoreset_(autoreset),
      plane_(static_cast<size_t>(config.obs_height) * config.obs_width),
      pool_(ValidatedThreads(config, num_envs, num_threads)) {
  worlds_.reserve(static_cast<size_t>(num_envs));
  for (int i = 0; i < num_envs; ++i) {
    Config c = config_;
    c.seed = config_.seed + static_cast<uint64_t>(i);
    worlds_.push_back(std::make_unique<World>(c));
    worlds_.back()->set_dataset_stride(num_envs);
  }
  const size_t b = static_cast<size_t>(num_envs), n = static_cast<size_t>(config_.num_robots);
  observations_.assign(b * n * plane_, 1.0f);
  final_observations_.assign(b * n * plane_, 1.0f);
  rewards_.assign(b * n, 0.0f);
  collided_.assign(b * n, 0);
  measurements_.assign(b * n, 0.0);
  positions_.assign(b * n * 2, 0);
  nrmse_.assign(b, 1.0);
  steps_.assign(b, 0);
  truncated_.assign(b, 0);
  episode_auc_.assign(b, 0.0);
  episode_collisions_.assign(b, 0);
  coverage_.assign(b, 0.0);
}

void VecEnv::Reset(uint64_t seed) {
  std::vector<uint64_t> seeds(static_cast<size_t>(num_envs_));
  for (int i = 0; i < num_envs_; ++i) seeds[i] = seed + static_cast<uint64_t>(i);
  Reset(seeds);
}

std::unique_lock<std::mutex> VecEnv::Exclusive() {
  std::unique_lock<std::mutex> lock(call_mu_, std::try_to_lock);
  if (!lock.owns_lock()) {
    throw std::logic_error("VecEnv is already being stepped or reset from another thread");
  }
  return lock;
}

Grid VecEnv::FieldCopy(int i) {
  auto lock = Exclusive();
  return worlds_[static_cast<size_t>(i)]->field();
}

Grid VecEnv::EstimateCopy(int i) {
  auto lock = Exclusive();
  const World& w = *worlds_[static_cast<size_t>(i)];
  return Eigen::Map<const Grid>(w.estimate_values().data(), config_.rows, config_.cols);
}

void VecEnv::Reset() {
  auto lock = Exclusive();
  pending_seeds_.clear();
  pool_.ParallelFor(num_envs_, [this](int begin, int end) { ResetRange(begin, end, nullptr); });
  started_ = true;
}

void VecEnv::Reset(const std::vector<uint64_t>& seeds) {
  auto lock = Exclusive();
  if (static_cast<int>(seeds.size()) != num_envs_) {
    throw std::invalid_argument("seeds must hold one seed per environment (" +
                                std::to_string(num_envs_) + "), got " +
                                std::to_string(seeds.size()));
  }
  pending_seeds_ = seeds;
  pool_.ParallelFor(num_envs_, [this](int begin, int end) { ResetRange(begin, end, nullptr); });
  started_ = true;
}

void VecEnv::ResetRange(int begin, int end, float* obs_out) {
  for (int i = begin; i < end; ++i) {
    World& w = *worlds_[i];
    if (pending_seeds_.empty()) {
      w.Reset();
    } else {
      w.Reset(pending_seeds_[i]);
    }
    const size_t n = static_cast<size_t>(config_.num_robots);
    std::fill(rewards_.begin() + i * n, rewards_.begin() + (i + 1) * n, 0.0f);
    truncated_[i] = 0;
    episode_auc_[i] = 0.0;
    episode_collisions_[i] = 0;
    WriteState(i, obs_out);
  }
}

// Writes the world's per-robot state (observations, positions, flags of the last step).
void VecEnv::WriteState(int i, float* obs_out) {
  const World& w = *worlds_[i];
  const size_t n = static_cast<size_t>(config_.num_robots);
  float* obs = (obs_out ? obs_out : observations_.data()) + i * n * plane_;
  w.RenderObservations(obs);
  for (size_t m = 0; m < n; ++m) {
    positions_[(i * n + m) * 2] = w.positions()[m].row;
    positions_[(i * n + m) * 2 + 1] = w.positions()[m].col;
    collided_[i * n + m] = w.collided()[m];
    measurements_[i * n + m] = w.measurements()[m];
  }
  nrmse_[i] = w.nrmse();
  steps_[i] = w.t();
  coverage_[i] = w.coverage();
}

void VecEnv::Step(const int* actions, float* obs_out) {
  auto lock = Exclusive();
  const int n = config_.num_robots;
  const long total = static_cast<long>(num_envs_) * n;
  for (long k = 0; k < total; ++k) {
    if (actions[k] < 0 || actions[k] >= World::kNumActions) {
      throw std::invalid_argument("action of environment " + std::to_string(k / n) + ", robot " +
                                  std::to_string(k % n) + " is " + std::to_string(actions[k]) +
                                  "; valid actions are 0..3");
    }
  }
  if (!started_) throw std::logic_error("step() called before reset()");
  if (!autoreset_) {
    for (int i = 0; i < num_envs_; ++i) {
      if (worlds_[i]->truncated()) {
        throw std::logic_error("environment " + std::to_string(i) +
                               " was truncated and autoreset is off; call reset() first");
      }
    }
  }
  float* obs_base = obs_out ? obs_out : observations_.data();
  pool_.ParallelFor(num_envs_, [&](int begin, int end) {
    const size_t nn = static_cast<size_t>(n);
    for (int i = begin; i < end; ++i) {
      World& w = *worlds_[i];
      w.Step(actions + static_cast<size_t>(i) * nn);
      std::copy(w.rewards().begin(), w.rewards().end(), rewards_.begin() + i * nn);
      const bool done = w.truncated();
      truncated_[i] = done ? 1 : 0;
      if (done) {
        episode_auc_[i] = w.auc();
        episode_collisions_[i] = w.collisions();
        if (autoreset_) {
          // Per-robot state and scalars describe the step just taken; observations and
          // positions the fresh episode.
          WriteState(i, final_observations_.data());
          w.Reset();
          const size_t base = static_cast<size_t>(i) * nn;
          w.RenderObservations(obs_base + base * plane_);
          for (size_t m = 0; m < nn; ++m) {
            positions_[(base + m) * 2] = w.positions()[m].row;
            positions_[(base + m) * 2 + 1] = w.positions()[m].col;
          }
          continue;
        }
      }
      WriteState(i, obs_base);
    }
  });
}

}  // namespace deepig
