#include "deepig/plan/planner.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include "deepig/plan/factories.h"

namespace deepig::plan {

namespace {

constexpr int kDr[World::kNumActions] = {-1, 0, 1, 0};
constexpr int kDc[World::kNumActions] = {0, -1, 0, 1};

}  // namespace

void Planner::Reset(const World& world) {
  if (!world.started()) throw std::logic_error("planner: the world has not been reset yet");
  const Config& c = world.config();
  if (rows_ < 0) {
    rows_ = c.rows;
    cols_ = c.cols;
  } else if (c.rows != rows_ || c.cols != cols_) {
    throw std::invalid_argument("planner was built for a " + std::to_string(rows_) + "x" +
                                std::to_string(cols_) + " grid, the world is " +
                                std::to_string(c.rows) + "x" + std::to_string(c.cols));
  }
  const auto& hist = world.position_history();
  const int n = world.num_robots();
  OnEpisode(world);
  first_.assign(hist.begin(), hist.begin() + n);
  pending_.clear();
  synced_t_ = 0;
  synced_ = true;
  if (tracks_measurements()) {
    // Replay the whole history up to now.
    const int t = world.t();
    for (int s = 0; s <= t; ++s) {
      for (int m = 0; m < n; ++m) {
        const Cell& p = hist[static_cast<size_t>(s) * n + m];
        OnMeasured(p.row * cols_ + p.col);
      }
    }
  }
  synced_t_ = world.t();
}

void Planner::Sync(const World& world) {
  if (!world.started()) throw std::logic_error("planner: the world has not been reset yet");
  const auto& hist = world.position_history();
  const int n = world.num_robots();
  bool fresh = !synced_ || world.t() < synced_t_ || static_cast<int>(first_.size()) != n;
  for (int m = 0; !fresh && m < n; ++m) fresh = !(hist[m] == first_[m]);
  if (fresh || world.config().rows != rows_ || world.config().cols != cols_) {
    Reset(world);
    return;
  }
  if (!tracks_measurements()) {
    synced_t_ = world.t();
    return;
  }
  const int t = world.t();
  // The targets chosen at the last Act were committed as measurements already; they
  // must be exactly what the world did in the next step, else start over from history.
  if (!pending_.empty()) {
    bool match = t > synced_t_;
    for (int m = 0; match && m < n; ++m) {
      const Cell& p = hist[static_cast<size_t>(synced_t_ + 1) * n + m];
      match = p.row * cols_ + p.col == pending_[m];
    }
    if (!match) {
      Reset(world);
      return;
    }
    ++synced_t_;
    pending_.clear();
  }
  for (int s = synced_t_ + 1; s <= t; ++s) {
    for (int m = 0; m < n; ++m) {
      const Cell& p = hist[static_cast<size_t>(s) * n + m];
      OnMeasured(p.row * cols_ + p.col);
    }
  }
  synced_t_ = t;
}

void Planner::Act(const World& world, int* actions, double* scores) {
  if (scores != nullptr && !scores_moves()) {
    throw std::logic_error(std::string("planner ") + name() + " does not score its moves");
  }
  Sync(world);
  const Config& c = world.config();
  const int n = world.num_robots();
  const auto& pos = world.positions();
  chosen_.clear();
  held_.assign(pos.begin(), pos.end());  // robot k's held cell: chosen target (k < m) or current
  auto is_held = [&](const Cell& target, int m) {
    for (int k = 0; k < n; ++k) {
      if (k == m) continue;
      const double dr = target.row - held_[k].row, dc = target.col - held_[k].col;
      if (c.delta * std::sqrt(dr * dr + dc * dc) <= c.eta) return true;
    }
    return false;
  };
  Move moves[World::kNumActions];
  for (int m = 0; m < n; ++m) {
    const Cell& p = pos[m];
    bool any_free = false;
    for (int a = 0; a < World::kNumActions; ++a) {
      Move& mv = moves[a];
      mv.action = a;
      const int r = p.row + kDr[a], cc = p.col + kDc[a];
      mv.on_grid = r >= 0 && r < c.rows && cc >= 0 && cc < c.cols;
      mv.target = mv.on_grid ? Cell{r, cc} : p;
      mv.cell = mv.target.row * c.cols + mv.target.col;
      mv.free = !is_held(mv.target, m);
      any_free = any_free || (mv.on_grid && mv.free);
    }
    int a = -1;
    double* robot_scores = scores != nullptr ? scores + m * World::kNumActions : nullptr;
    if (robot_scores != nullptr) std::fill_n(robot_scores, World::kNumActions, 0.0);
    if (any_free) {
      move_scores_ = robot_scores;
      a = Choose(world, m, moves, chosen_);
      move_scores_ = nullptr;
      if (a < 0 || a >= World::kNumActions || !moves[a].free) {
        throw std::logic_error(std::string("planner ") + name() + " chose a held cell");
      }
    } else {
      // Boxed in: stay (a move off the grid) if on the border, else the first move that
      // at least avoids the cells chosen this step (best effort; needs N > 4 or eta > 0).
      for (int b = 0; b < World::kNumActions && a < 0; ++b) {
        if (!moves[b].on_grid) a = b;
      }
      for (int b = 0; b < World::kNumActions && a < 0; ++b) {
        bool taken = false;
        for (int k = 0; k < m; ++k) taken = taken || held_[k] == moves[b].target;
        if (!taken) a = b;
      }
      if (a < 0) a = 0;
    }
    actions[m] = a;
    held_[m] = moves[a].target;
    chosen_.push_back(moves[a].cell);
    if (tracks_measurements()) OnMeasured(moves[a].cell);
  }
  if (tracks_measurements()) pending_ = chosen_;
}

int Planner::ArgmaxRandomTie(const double* score, const bool* allowed, int n) {
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    if (allowed[i] && score[i] > best) best = score[i];
  }
  const double tol = 1e-12 * std::abs(best);
  ties_.clear();
  for (int i = 0; i < n; ++i) {
    if (allowed[i] && score[i] >= best - tol) ties_.push_back(i);
  }
  if (ties_.empty()) return -1;
  const int64_t count = static_cast<int64_t>(ties_.size());
  return ties_[count == 1 ? 0 : static_cast<size_t>(rng_.UniformInt(0, count - 1))];
}

int Planner::LookaheadMove(const World& world, int m, const Move* moves, const double* score,
                           const bool* ok, const std::function<double(int)>& cell_gain) {
  double best = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < World::kNumActions; ++a) {
    if (ok[a]) best = std::max(best, score[a]);
  }
  if (move_scores_ != nullptr) {
    // The lookahead values (>= 0: a noise-free measurement never raises the error).
    for (int a = 0; a < World::kNumActions; ++a) move_scores_[a] = ok[a] ? score[a] : 0.0;
  }
  if (best > 1e-12) return ArgmaxRandomTie(score, ok, World::kNumActions);

  // Nothing to gain within the horizon: head for the best discounted single cell.
  const int n = world.config().num_cells(), cols = world.config().cols;
  const Cell& p = world.positions()[m];
  cell_score_.assign(static_cast<size_t>(n), 0.0);
  if (cell_ok_size_ < n) {
    cell_ok_ = std::make_unique<bool[]>(static_cast<size_t>(n));
    cell_ok_size_ = n;
  }
  std::fill_n(cell_ok_.get(), n, false);
  bool any = false;
  for (int v = 0; v < n; ++v) {
    const int d = std::abs(v / cols - p.row) + std::abs(v % cols - p.col);
    if (d == 0) continue;
    const double gain = cell_gain(v);
    cell_score_[v] = std::pow(options_.discount, d - 1) * gain;
    cell_ok_[v] = true;
    any = any || gain > 1e-15;
  }
  if (!any) return ArgmaxRandomTie(score, ok, World::kNumActions);
  const int goal = ArgmaxRandomTie(cell_score_.data(), cell_ok_.get(), n);
  const Cell g{goal / cols, goal % cols};
  const int here = std::abs(g.row - p.row) + std::abs(g.col - p.col);
  double closer[World::kNumActions];
  for (int a = 0; a < World::kNumActions; ++a) {
    const Cell& t = moves[a].target;
    closer[a] = (std::abs(g.row - t.row) + std::abs(g.col - t.col)) < here ? 1.0 : 0.0;
  }
  return ArgmaxRandomTie(closer, ok, World::kNumActions);
}

namespace {

// The oracle's and the posterior's lookahead options.
void CheckLookahead(const std::string& name, const PlannerOptions& options) {
  if (options.depth < 1 || options.depth > 8) {
    throw std::invalid_argument(name + " depth must be in 1..8, got " +
                                std::to_string(options.depth));
  }
  if (!(options.discount > 0.0 && options.discount <= 1.0)) {
    throw std::invalid_argument(name + " discount must be in (0, 1], got " +
                                std::to_string(options.discount));
  }
}

}  // namespace

const std::vector<std::string>& PlannerNames() {
  static const std::vector<std::string> names = {"random", "smart_random", "meander",  "gp_entropy",
                                                 "gp_mi",  "oracle",       "posterior"};
  return names;
}

std::unique_ptr<Planner> MakePlanner(const std::string& name, const Config& config,
                                     const PlannerOptions& options) {
  config.Validate();
  if (name == "random") return MakeRandom(config, options);
  if (name == "smart_random") return MakeSmartRandom(config, options);
  if (name == "meander") return MakeMeander(config, options);
  if (name == "gp_entropy" || name == "gp_mi") {
    if (!options.has_gp) {
      throw std::invalid_argument("planner '" + name +
                                  "' needs GP hyperparameters (lengthscale, sigma_f, sigma_n); "
                                  "learn them with deepig.gp.fit on sample fields");
    }
    options.gp.Validate();
    return name == "gp_entropy" ? MakeGpEntropy(config, options) : MakeGpMi(config, options);
  }
  if (name == "oracle") {
    CheckLookahead(name, options);
    return MakeOracle(config, options);
  }
  if (name == "posterior") {
    CheckLookahead(name, options);
    if (options.samples < 1 || options.samples > kMaxPosteriorSamples) {
      throw std::invalid_argument("posterior samples must be in 1.." +
                                  std::to_string(kMaxPosteriorSamples) + ", got " +
                                  std::to_string(options.samples));
    }
    // Each decision scores samples x 4^depth sequences: at most 2^20 (16 samples at depth
    // 8, 4096 at depth 4), so that a decision stays within about a second.
    if (static_cast<double>(options.samples) * std::pow(4.0, options.depth) > 1048576.0) {
      throw std::invalid_argument("posterior samples x 4^depth must be <= 1048576, got " +
                                  std::to_string(options.samples) + " x 4^" +
                                  std::to_string(options.depth));
    }
    if (!(options.tail_discount >= 0.0 && options.tail_discount <= 1.0)) {
      throw std::invalid_argument("posterior tail_discount must be in [0, 1], got " +
                                  std::to_string(options.tail_discount));
    }
    return MakePosterior(config, options);
  }
  std::string known;
  for (const auto& n : PlannerNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown planner '" + name + "'; known planners: " + known);
}

}  // namespace deepig::plan
