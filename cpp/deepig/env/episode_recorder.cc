#include "deepig/env/episode_recorder.h"

#include <algorithm>
#include <stdexcept>

namespace deepig {

void EpisodeBatch::Allocate(int b, int steps, bool with_entropy) {
  if (b < 0 || steps < 0) throw std::invalid_argument("EpisodeBatch: negative size");
  num_episodes = b;
  nt = steps;
  const size_t rows = static_cast<size_t>(b);
  const size_t width = static_cast<size_t>(steps) + 1;
  nrmse.assign(rows * width, 0.0);
  auc.assign(rows, 0.0);
  collisions.assign(rows, 0);
  coverage.assign(rows, 0.0);
  cover_step.assign(rows, -1);
  entropy.assign(with_entropy ? rows * width : 0, 0.0);
}

EpisodeRecorder::EpisodeRecorder(const Config& config, const gp::Hyper* entropy_gp)
    : nt_(config.nt) {
  if (entropy_gp) {
    entropy_gp->Validate();
    gp_ = std::make_unique<gp::GridGp>(config.rows, config.cols, *entropy_gp,
                                       (config.nt + 1) * config.num_robots);
    entropy_.reserve(static_cast<size_t>(config.nt) + 1);
  }
}

void EpisodeRecorder::Begin(const World& world) {
  if (!world.started() || world.t() != 0) {
    throw std::logic_error("EpisodeRecorder::Begin: call it right after World::Reset");
  }
  cover_step_ = -1;
  entropy_.clear();
  if (gp_) gp_->Reset();
  Record(world);
}

void EpisodeRecorder::Step(const World& world) { Record(world); }

void EpisodeRecorder::Record(const World& world) {
  const int t = world.t();
  if (cover_step_ < 0 && world.coverage() >= 1.0) cover_step_ = t;
  if (!gp_) return;
  const int n = world.num_robots();
  const int cols = world.config().cols;
  const auto& hist = world.position_history();
  for (int m = 0; m < n; ++m) {
    const Cell& p = hist[static_cast<size_t>(t) * n + m];
    gp_->Add(p.row * cols + p.col, world.measurements()[static_cast<size_t>(m)]);
  }
  entropy_.push_back(gp_->Entropy());
}

void EpisodeRecorder::Finish(const World& world, int i, EpisodeBatch* out) const {
  if (out->nt != nt_ || i < 0 || i >= out->num_episodes) {
    throw std::invalid_argument("EpisodeRecorder::Finish: row or batch size out of range");
  }
  const auto& history = world.nrmse_history();
  if (static_cast<int>(history.size()) != nt_ + 1) {
    throw std::logic_error("EpisodeRecorder::Finish: the episode has not run nt steps");
  }
  const size_t width = static_cast<size_t>(nt_) + 1;
  const size_t row = static_cast<size_t>(i);
  std::copy(history.begin(), history.end(),
            out->nrmse.begin() + static_cast<std::ptrdiff_t>(row * width));
  out->auc[row] = world.auc();
  out->collisions[row] = world.collisions();
  out->coverage[row] = world.coverage();
  out->cover_step[row] = cover_step_;
  if (gp_ && !out->entropy.empty()) {
    std::copy(entropy_.begin(), entropy_.end(),
              out->entropy.begin() + static_cast<std::ptrdiff_t>(row * width));
  }
}

}  // namespace deepig
