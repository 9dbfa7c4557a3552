// posterior: sees only what the robots measured, as a learned agent does, and knows how
// the boxes generator makes its fields (docs/semantics.md, Baselines, "posterior"). Each decision
// draws `samples` fields from the exact posterior given the measurements
// (plan/box_posterior.h) and scores every sequence of `depth` moves as the oracle does
// on each of them (oracle.cc: the discounted NRMSE reductions, discount `discount`),
// averaged over the samples, plus beyond the horizon
//   discount^depth max_c tail_discount^d(end, c) g(c),
// g(c) = the samples' mean NRMSE reduction of measuring cell c alone now, over the cells
// c off the sequence (tail_discount 0: no tail). The robot takes the first move of the
// best sequence, replanning every step; cells chosen this step by earlier robots count
// as measured (planner.h). Where no sequence gains, it heads for the cell maximising
// discount^(d - 1) g(c), as the oracle does. It scores its moves (Planner::Act): each
// free first move's value above.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "deepig/plan/box_posterior.h"
#include "deepig/plan/factories.h"

namespace deepig::plan {

namespace {

constexpr int kDr[World::kNumActions] = {-1, 0, 1, 0};
constexpr int kDc[World::kNumActions] = {0, -1, 0, 1};

class PosteriorPlanner : public Planner {
 public:
  PosteriorPlanner(const Config& config, const PlannerOptions& options)
      : Planner(options), config_(config), posterior_(config), phi_(config.phi) {}
  const char* name() const override { return "posterior"; }
  bool scores_moves() const override { return true; }
  std::unique_ptr<Planner> Clone() const override {
    return std::make_unique<PosteriorPlanner>(config_, options_);
  }

 protected:
  int Choose(const World& world, int m, const Move* moves,
             const std::vector<int>& chosen) override {
    const Config& c = world.config();
    rows_ = c.rows;
    cols_ = c.cols;
    const int n = c.num_cells();
    const int k = options_.samples;
    k_ = k;
    const int* counts = world.estimate().counts().data();
    posterior_.Condition(counts, world.estimate().values().data());

    // gain_[v * k + s]: sample s's squared error at cell v while it is unmeasured.
    known_.assign(static_cast<size_t>(n), 0);
    for (int v = 0; v < n; ++v) known_[v] = counts[v] > 0;
    for (int v : chosen) known_[v] = 1;
    field_.resize(static_cast<size_t>(n));
    gain_.resize(static_cast<size_t>(n) * k);
    inv_norm_.assign(static_cast<size_t>(k), 0.0);
    sse_.assign(static_cast<size_t>(k) * (options_.depth + 1), 0.0);
    for (int s = 0; s < k; ++s) {
      posterior_.Sample(&rng_, field_.data());
      double norm = 0.0, sse = 0.0;
      for (int v = 0; v < n; ++v) {
        const double d2 = (field_[v] - phi_) * (field_[v] - phi_);
        norm += d2;
        const double g = known_[v] ? 0.0 : d2;
        gain_[static_cast<size_t>(v) * k + s] = g;
        sse += g;
      }
      inv_norm_[s] = norm > 0.0 ? 1.0 / norm : 0.0;
      sse_[s] = sse;
    }
    e0_ = 0.0;
    for (int s = 0; s < k; ++s) e0_ += std::sqrt(sse_[s] * inv_norm_[s]);
    e0_ /= k;
    // g(c): the mean NRMSE reduction of measuring c alone now.
    cell_gain_.assign(static_cast<size_t>(n), 0.0);
    for (int v = 0; v < n; ++v) {
      if (known_[v]) continue;
      double sum = 0.0;
      const double* g = &gain_[static_cast<size_t>(v) * k];
      for (int s = 0; s < k; ++s) {
        sum += (std::sqrt(sse_[s]) - std::sqrt(std::max(sse_[s] - g[s], 0.0))) *
               std::sqrt(inv_norm_[s]);
      }
      cell_gain_[v] = sum / k;
    }
    ++stamp_;  // the tail bests of the last decision are stale
    tail_.resize(static_cast<size_t>(n));
    tail_pow_.resize(static_cast<size_t>(rows_ + cols_ + 1));
    for (size_t d = 0; d < tail_pow_.size(); ++d) {
      tail_pow_[d] = std::pow(options_.tail_discount, static_cast<double>(d));
    }

    double score[World::kNumActions];
    bool ok[World::kNumActions];
    path_.clear();
    for (int a = 0; a < World::kNumActions; ++a) {
      ok[a] = moves[a].on_grid && moves[a].free;
      score[a] = -std::numeric_limits<double>::infinity();
      if (!ok[a]) continue;
      score[a] = Search(moves[a].target, 1, e0_);
    }
    return LookaheadMove(world, m, moves, score, ok, [&](int v) { return cell_gain_[v]; });
  }

 private:
  // Value of moving onto `at` as move `step` (1-based) of a sequence and the best
  // continuation; e_prev: the samples' mean NRMSE before this move. sse_ row step - 1
  // holds each sample's SSE before it; row step receives the SSE after it.
  double Search(const Cell& at, int step, double e_prev) {
    const int cell = at.row * cols_ + at.col;
    const double* before = &sse_[static_cast<size_t>(step - 1) * k_];
    double* after = &sse_[static_cast<size_t>(step) * k_];
    const bool fresh = !known_[cell] && std::find(path_.begin(), path_.end(), cell) == path_.end();
    double e = e_prev;
    if (fresh) {
      const double* g = &gain_[static_cast<size_t>(cell) * k_];
      double sum = 0.0;
      for (int s = 0; s < k_; ++s) {
        after[s] = std::max(before[s] - g[s], 0.0);
        sum += std::sqrt(after[s] * inv_norm_[s]);
      }
      e = sum / k_;
    } else {
      std::copy(before, before + k_, after);
    }
    path_.push_back(cell);
    double rest = 0.0;
    if (step < options_.depth) {
      bool any = false;
      for (int a = 0; a < World::kNumActions; ++a) {
        const int r = at.row + kDr[a], cc = at.col + kDc[a];
        if (r < 0 || r >= rows_ || cc < 0 || cc >= cols_) continue;
        const double v = Search({r, cc}, step + 1, e);
        if (!any || v > rest) rest = v;
        any = true;
      }
    } else if (options_.tail_discount > 0.0) {
      // The best tail cell off the path: among the end cell's depth + 1 best (the path
      // holds at most depth cells), the first not on it.
      const TailBest& top = Tail(at);
      for (int i = 0; i < top.size; ++i) {
        if (std::find(path_.begin(), path_.end(), top.cell[i]) == path_.end()) {
          rest = top.value[i];
          break;
        }
      }
    }
    path_.pop_back();
    return (e_prev - e) + options_.discount * rest;
  }

  // The kMaxTail best cells by tail_discount^d(end, c) g(c) from one end cell,
  // descending (cells with g(c) > 0 only).
  static constexpr int kMaxTail = 9;  // depth (<= 8) + 1
  struct TailBest {
    int stamp = -1;
    int size = 0;
    int cell[kMaxTail];
    double value[kMaxTail];
  };
  const TailBest& Tail(const Cell& end) {
    TailBest& top = tail_[static_cast<size_t>(end.row * cols_ + end.col)];
    if (top.stamp == stamp_) return top;
    top.stamp = stamp_;
    top.size = 0;
    const int keep = options_.depth + 1;
    for (int v = 0; v < rows_ * cols_; ++v) {
      if (cell_gain_[v] <= 0.0) continue;
      const int d = std::abs(v / cols_ - end.row) + std::abs(v % cols_ - end.col);
      const double x = tail_pow_[d] * cell_gain_[v];
      if (top.size == keep && x <= top.value[keep - 1]) continue;
      int i = top.size < keep ? top.size++ : keep - 1;
      for (; i > 0 && top.value[i - 1] < x; --i) {
        top.value[i] = top.value[i - 1];
        top.cell[i] = top.cell[i - 1];
      }
      top.value[i] = x;
      top.cell[i] = v;
    }
    return top;
  }

  Config config_;
  BoxPosterior posterior_;
  double phi_;
  int rows_ = 0, cols_ = 0, k_ = 0;
  double e0_ = 0.0;
  std::vector<char> known_;
  std::vector<double> field_, gain_, inv_norm_, sse_, cell_gain_, tail_pow_;
  std::vector<int> path_;
  std::vector<TailBest> tail_;
  int stamp_ = 0;
};

}  // namespace

std::unique_ptr<Planner> MakePosterior(const Config& config, const PlannerOptions& options) {
  return std::make_unique<PosteriorPlanner>(config, options);
}

}  // namespace deepig::plan
