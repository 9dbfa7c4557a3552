// oracle: knows the field P; picks the move that maximises the discounted reduction of
// the world's NRMSE over a lookahead of `depth` moves (default 4) with discount
// `discount` (default 0.9):
//   value(a_1..a_D) = sum_{k=1..D} discount^(k-1) (e_{k-1} - e_k),
// e_k = NRMSE of the estimate after the first k moves of the sequence, each measuring
// its cell with the noise-free value P(cell) (the expected measurement), the estimate
// being the world's model-free estimate (mean of a cell's measurements, phi where
// unmeasured). Every sequence of on-grid moves is searched (4^D at most); the first
// move must be free, later ones ignore the other robots. The robot takes the first move
// of the best sequence (ties uniformly at random).
// Beyond the horizon: when no sequence reduces the error (every cell within D moves is
// already known), the robot heads for the cell c maximising
// discount^(d(c)-1) (e - e(c measured)), d = Manhattan distance, by a free
// distance-reducing move (random among ties; any free move if none reduces it).
// Not deployable (it reads P): it is the ceiling. It scores its moves (Planner::Act's
// scores): each free first move's lookahead value above, for teacher-guided training
// (a3c/imitation.h, TeacherValueTerm).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "deepig/plan/factories.h"

namespace deepig::plan {

namespace {

constexpr int kDr[World::kNumActions] = {-1, 0, 1, 0};
constexpr int kDc[World::kNumActions] = {0, -1, 0, 1};

class OraclePlanner : public Planner {
 public:
  using Planner::Planner;
  const char* name() const override { return "oracle"; }
  bool scores_moves() const override { return true; }
  std::unique_ptr<Planner> Clone() const override {
    return std::make_unique<OraclePlanner>(options_);
  }

 protected:
  int Choose(const World& world, int m, const Move* moves,
             const std::vector<int>& chosen) override {
    const Config& c = world.config();
    rows_ = c.rows;
    cols_ = c.cols;
    truth_ = world.field().data();
    values_ = world.estimate().values().data();
    counts_ = world.estimate().counts().data();
    phi_ = c.phi;
    const int n = c.num_cells();
    sse_phi_ = 0.0;
    double sse = 0.0;
    for (int v = 0; v < n; ++v) {
      sse_phi_ += (phi_ - truth_[v]) * (phi_ - truth_[v]);
      sse += (values_[v] - truth_[v]) * (values_[v] - truth_[v]);
    }
    overlay_.clear();
    for (int cell : chosen) sse = Measure(cell, sse);  // earlier robots' targets
    const double e0 = Nrmse(sse);

    double score[World::kNumActions];
    bool ok[World::kNumActions];
    for (int a = 0; a < World::kNumActions; ++a) {
      ok[a] = moves[a].on_grid && moves[a].free;
      score[a] = -std::numeric_limits<double>::infinity();
      if (!ok[a]) continue;
      const size_t mark = overlay_.size();
      const double s1 = Measure(moves[a].cell, sse);
      const double e1 = Nrmse(s1);
      score[a] = (e0 - e1) + options_.discount * Search(moves[a].target, 2, s1, e1);
      overlay_.resize(mark);
    }
    // Beyond the horizon: what measuring cell v alone now would gain.
    return LookaheadMove(world, m, moves, score, ok, [&](int v) {
      const size_t mark = overlay_.size();
      const double gain = e0 - Nrmse(Measure(v, sse));
      overlay_.resize(mark);
      return gain;
    });
  }

 private:
  struct Entry {
    int cell;
    double sum;
    int count;
  };

  double Nrmse(double sse) const {
    return sse_phi_ > 0.0 ? std::sqrt(std::max(sse, 0.0) / sse_phi_) : 0.0;
  }

  // Measures `cell` with its true value on top of the overlay; returns the new SSE.
  double Measure(int cell, double sse) {
    double sum;
    int count;
    size_t i = overlay_.size();
    while (i > 0 && overlay_[i - 1].cell != cell) --i;
    if (i > 0) {
      sum = overlay_[i - 1].sum;
      count = overlay_[i - 1].count;
    } else {
      count = counts_[cell];
      sum = count > 0 ? values_[cell] * count : 0.0;
    }
    const double p = truth_[cell];
    const double before = count > 0 ? sum / count : phi_;
    sum += p;
    ++count;
    const double after = sum / count;
    overlay_.push_back({cell, sum, count});
    return sse + (after - p) * (after - p) - (before - p) * (before - p);
  }

  // Best discounted value of moves k..depth from `at` (sse, e: the state after move k-1).
  double Search(const Cell& at, int k, double sse, double e) {
    if (k > options_.depth) return 0.0;
    double best = 0.0;
    bool any = false;
    for (int a = 0; a < World::kNumActions; ++a) {
      const int r = at.row + kDr[a], cc = at.col + kDc[a];
      if (r < 0 || r >= rows_ || cc < 0 || cc >= cols_) continue;
      const size_t mark = overlay_.size();
      const double s = Measure(r * cols_ + cc, sse);
      const double en = Nrmse(s);
      const double v = (e - en) + options_.discount * Search({r, cc}, k + 1, s, en);
      overlay_.resize(mark);
      if (!any || v > best) best = v;
      any = true;
    }
    return best;
  }

  int rows_ = 0, cols_ = 0;
  const double* truth_ = nullptr;
  const double* values_ = nullptr;
  const int* counts_ = nullptr;
  double phi_ = 0.0, sse_phi_ = 0.0;
  std::vector<Entry> overlay_;
};

}  // namespace

std::unique_ptr<Planner> MakeOracle(const Config&, const PlannerOptions& options) {
  return std::make_unique<OraclePlanner>(options);
}

}  // namespace deepig::plan
