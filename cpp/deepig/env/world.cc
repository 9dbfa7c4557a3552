#include "deepig/env/world.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace deepig {

namespace {

const Config& Validated(const Config& c) {
  c.Validate();
  return c;
}

constexpr int kDr[World::kNumActions] = {-1, 0, 1, 0};
constexpr int kDc[World::kNumActions] = {0, -1, 0, 1};

}  // namespace

World::World(const Config& config)
    : config_(Validated(config)),
      reward_mode_(config.reward_mode_kind()),
      render_kind_(config.render_kind()),
      generator_(config),
      renderer_(config.rows, config.cols, config.obs_height, config.obs_width,
                config.view_kind() == ViewKind::kEgocentric,
                config.others_kind() == OthersKind::kRanked),
      rng_(config.seed) {
  const size_t n = static_cast<size_t>(config.num_robots);
  positions_.resize(n);
  next_.resize(n);
  rewards_.assign(n, 0.0f);
  collided_.assign(n, 0);
  new_cell_.assign(n, 0);
  measurements_.assign(n, 0.0);
  cell_gray_.resize(static_cast<size_t>(config.num_cells()));
  if (config.estimator_kind() == EstimatorKind::kGp) {
    gp_ = std::make_unique<gp::GridGp>(
        config.rows, config.cols,
        gp::Hyper{config.est_lengthscale, config.est_sigma_f, config.est_sigma_n},
        (config.nt + 1) * config.num_robots);
    gp_scratch_.resize(static_cast<size_t>(config.num_cells()));
  }
  if (config.generator_kind() == GeneratorKind::kDataset &&
      config.dataset_order_kind() == DatasetOrder::kSequential) {
    next_raster_ = static_cast<int64_t>(config.seed % config.dataset->size());
  }
  history_.reserve(n * (static_cast<size_t>(config.nt) + 1));
  nrmse_history_.reserve(static_cast<size_t>(config.nt) + 1);
}

void World::Reset(uint64_t seed) {
  rng_.Seed(seed);
  if (next_raster_ >= 0) next_raster_ = static_cast<int64_t>(seed % config_.dataset->size());
  Reset();
}

void World::Reset() {
  field_index_ = generator_.Generate(&rng_, &field_, next_raster_);
  if (next_raster_ >= 0) {
    next_raster_ = (next_raster_ + dataset_stride_) % static_cast<int64_t>(config_.dataset->size());
  }
  // Distinct uniformly random start cells: a partial Fisher-Yates shuffle.
  const int cells = config_.num_cells();
  perm_.resize(static_cast<size_t>(cells));
  for (int i = 0; i < cells; ++i) perm_[i] = i;
  for (int m = 0; m < config_.num_robots; ++m) {
    const int j = static_cast<int>(rng_.UniformInt(m, cells - 1));
    std::swap(perm_[m], perm_[j]);
    positions_[m] = {perm_[m] / config_.cols, perm_[m] % config_.cols};
  }
  StartEpisode();
}

void World::ResetTo(const Grid& field, const std::vector<Cell>& starts) {
  if (field.rows() != config_.rows || field.cols() != config_.cols) {
    throw std::invalid_argument("field must be " + std::to_string(config_.rows) + "x" +
                                std::to_string(config_.cols));
  }
  if (!field.allFinite()) throw std::invalid_argument("field contains NaN or inf");
  if (static_cast<int>(starts.size()) != config_.num_robots) {
    throw std::invalid_argument("starts must hold one cell per robot (" +
                                std::to_string(config_.num_robots) + ")");
  }
  for (size_t m = 0; m < starts.size(); ++m) {
    const Cell& s = starts[m];
    if (s.row < 0 || s.row >= config_.rows || s.col < 0 || s.col >= config_.cols) {
      throw std::invalid_argument("start of robot " + std::to_string(m) + " is off the grid");
    }
    for (size_t k = 0; k < m; ++k) {
      if (starts[k] == s) throw std::invalid_argument("two robots start on the same cell");
    }
  }
  field_ = field;
  field_index_ = -1;
  std::copy(starts.begin(), starts.end(), positions_.begin());
  StartEpisode();
}

double World::Measure(const Cell& c) {
  double z = field_(c.row, c.col);
  if (config_.noise_std > 0.0) z += config_.noise_std * rng_.Normal();
  return z;
}

double World::CurrentNrmse() const {
  return gp_ ? estimate_.NrmseOf(gp_->mean().data()) : estimate_.Nrmse();
}

void World::StartEpisode() {
  estimate_.Reset(field_, config_.phi);
  if (gp_) gp_->Reset();
  for (int m = 0; m < config_.num_robots; ++m) {
    measurements_[m] = Measure(positions_[m]);
    estimate_.Add(Index(positions_[m]), measurements_[m]);
    if (gp_) gp_->Add(Index(positions_[m]), measurements_[m]);
  }
  estimate_.RecomputeError();
  t_ = 0;
  auc_ = 0.0;
  collisions_ = 0;
  std::fill(rewards_.begin(), rewards_.end(), 0.0f);
  std::fill(collided_.begin(), collided_.end(), 0);
  history_.assign(positions_.begin(), positions_.end());
  nrmse_history_.assign(1, CurrentNrmse());
  started_ = true;
}

Cell World::MoveTarget(const Config& config, const Cell& from, int action) {
  const int r = from.row + kDr[action], c = from.col + kDc[action];
  return (r >= 0 && r < config.rows && c >= 0 && c < config.cols) ? Cell{r, c} : from;
}

bool World::WithinCollisionDistance(const Config& config, const Cell& a, const Cell& b) {
  const double dr = a.row - b.row, dc = a.col - b.col;
  return config.delta * std::sqrt(dr * dr + dc * dc) <= config.eta;
}

void World::CheckActions(int num_robots, const int* actions) {
  for (int m = 0; m < num_robots; ++m) {
    if (actions[m] < 0 || actions[m] >= kNumActions) {
      throw std::invalid_argument("action of robot " + std::to_string(m) + " is " +
                                  std::to_string(actions[m]) + "; valid actions are 0..3");
    }
  }
}

void World::Step(const int* actions) {
  const int n = config_.num_robots;
  CheckActions(n, actions);
  if (!started_) throw std::logic_error("step() called before reset()");
  if (truncated()) {
    throw std::logic_error("step() called after the episode was truncated (t = nt = " +
                           std::to_string(config_.nt) + "); call reset() first");
  }
  for (int m = 0; m < n; ++m) next_[m] = MoveTarget(config_, positions_[m], actions[m]);
  positions_.swap(next_);

  const double e_prev = nrmse_history_.back();
  for (int m = 0; m < n; ++m) measurements_[m] = Measure(positions_[m]);
  if (reward_mode_ == RewardMode::kIndividual) {
    for (int m = 0; m < n; ++m) {
      double e_m;
      if (gp_) {
        gp_->MeanIfAdded(Index(positions_[m]), measurements_[m], gp_scratch_.data());
        e_m = estimate_.NrmseOf(gp_scratch_.data());
      } else {
        e_m = estimate_.NrmseIfAdded(Index(positions_[m]), measurements_[m]);
      }
      rewards_[m] = static_cast<float>(std::clamp(e_prev - e_m, 0.0, 1.0));
    }
  }
  if (config_.coverage_bonus > 0) {
    // Whether each robot's cell was unmeasured before this step (new_cell_ as scratch).
    for (int m = 0; m < n; ++m) {
      new_cell_[m] = estimate_.counts()[static_cast<size_t>(Index(positions_[m]))] == 0;
    }
  }
  for (int m = 0; m < n; ++m) {
    estimate_.Add(Index(positions_[m]), measurements_[m]);
    if (gp_) gp_->Add(Index(positions_[m]), measurements_[m]);
  }
  estimate_.RecomputeError();
  const double e_t = CurrentNrmse();
  if (reward_mode_ == RewardMode::kTeam) {
    std::fill(rewards_.begin(), rewards_.end(),
              static_cast<float>(std::clamp(e_prev - e_t, 0.0, 1.0)));
  }

  if (config_.coverage_bonus > 0) {
    for (int m = 0; m < n; ++m) {
      if (new_cell_[m]) {
        rewards_[m] = std::min(1.0f, rewards_[m] + static_cast<float>(config_.coverage_bonus));
      }
    }
  }

  if (config_.auc_weighted_reward) {
    // This is step t = t_ + 1: its gain lowers e_t, ..., e_nt, the nt - t_ terms of the
    // AUC it enters (docs/semantics.md, "AUC-weighted reward").
    const float weight = static_cast<float>(config_.nt - t_) / static_cast<float>(config_.nt);
    for (int m = 0; m < n; ++m) rewards_[m] *= weight;
  }

  std::fill(collided_.begin(), collided_.end(), 0);
  for (int m = 0; m < n; ++m) {
    for (int k = m + 1; k < n; ++k) {
      if (WithinCollisionDistance(config_, positions_[m], positions_[k])) {
        collided_[m] = collided_[k] = 1;
      }
    }
  }
  for (int m = 0; m < n; ++m) {
    if (collided_[m]) {
      rewards_[m] = -static_cast<float>(config_.collision_penalty);
      ++collisions_;
    }
  }

  ++t_;
  auc_ += e_t;
  nrmse_history_.push_back(e_t);
  history_.insert(history_.end(), positions_.begin(), positions_.end());
}

void World::RenderObservations(float* out) const {
  const bool all_cells = render_kind_ == RenderKind::kEstimate;
  const double* values = all_cells ? estimate_values().data() : estimate_.values().data();
  ObservationRenderer::CellGray(values, estimate_.counts().data(), config_.num_cells(), all_cells,
                                cell_gray_.data());
  renderer_.Render(cell_gray_.data(), positions_.data(), config_.num_robots, out);
}

}  // namespace deepig
