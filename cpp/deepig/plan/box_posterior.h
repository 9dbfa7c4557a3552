// The exact posterior of a boxes field given noise-free measurements (docs/semantics.md, Baselines,
// "posterior"), for the posterior planner.
//
// The boxes generator (env/field_generator.cc) draws N ~ U{boxes_min..boxes_max} boxes,
// each with sides U{lo..hi} (scaled with the grid), a position fully inside the grid and
// a height U(box_height_min, box_height_max) A; the field is their maximum, floor 0.
// Heights are continuous, so each distinct positive value measured is one box's height
// (a "seen" box): that box covers every cell measured at its height and no cell measured
// lower. A box not yet seen, of height g, covers no cell measured below g. Given the
// heights these conditions are independent between boxes, so
//   P(N | data) ~ P(N) N! / (N - k)! q^(N - k)     (k seen boxes, N >= k),
// q = the prior chance that one box, height included, fits as an unseen box; each seen
// box's rectangle is drawn among those that fit it (prior weights), and each unseen box's
// height interval (between seen heights), height and rectangle likewise.
//
// Measurements the generator cannot make (a field given to World::ResetTo) are kept as
// measured, and what contradicts them is dropped: a seen height no box fits adds only
// its measured cells, and more seen heights than boxes_max leaves no unseen box.
#ifndef DEEPIG_PLAN_BOX_POSTERIOR_H_
#define DEEPIG_PLAN_BOX_POSTERIOR_H_

#include <vector>

#include "deepig/common/rng.h"
#include "deepig/env/config.h"

namespace deepig::plan {

class BoxPosterior {
 public:
  // The most box placements (rectangles) enumerated: each decision scans them all.
  static constexpr int kMaxRects = 100'000;

  // Throws std::invalid_argument unless config's generator is boxes with noise_std 0
  // and box_height_max > box_height_min (heights tell the boxes apart), and for a grid
  // with more than kMaxRects box placements: the tasks the posterior can model, checked
  // without building it (the trainer checks a posterior teacher's task this way).
  static void CheckTask(const Config& config);
  // Throws as CheckTask.
  explicit BoxPosterior(const Config& config);

  // Conditions on the measured cells: counts[v] > 0 marks cell v (row-major) measured
  // with value values[v] (a noise-free measurement, so the cell's value).
  void Condition(const int* counts, const double* values);
  // Writes one field drawn from the posterior (num_cells values, row-major); the
  // measured cells take their values. Condition must have been called.
  void Sample(Rng* rng, double* field) const;

  // After Condition: the seen heights (ascending) and the posterior of N over
  // [n_first(), n_first() + n_probs().size()).
  const std::vector<double>& seen_heights() const { return heights_; }
  int n_first() const { return n_first_; }
  const std::vector<double>& n_probs() const { return n_probs_; }
  int num_rects() const { return static_cast<int>(rects_.size()); }

 private:
  struct Rect {
    int r0, c0, h, w;
    double prior;
  };
  // A set of rectangles to draw from: cumulative weights over rect indices.
  struct Choice {
    std::vector<int> rect;
    std::vector<double> cum;
    double total() const { return cum.empty() ? 0.0 : cum.back(); }
    int Draw(Rng* rng) const;
  };
  // Summed-area table of the cells measured below `level` (n_rows + 1 x n_cols + 1).
  void CountBelow(double level);
  // How many cells of r the summed-area table counts.
  int ForbiddenIn(const Rect& r) const {
    const int w = cols_ + 1;
    const int r1 = r.r0 + r.h, c1 = r.c0 + r.w;
    return sat_[r1 * w + c1] - sat_[r.r0 * w + c1] - sat_[r1 * w + r.c0] + sat_[r.r0 * w + r.c0];
  }
  // candidates_ = the rectangles with no cell measured below `level` (in index order):
  // with `level` at or below every level Fitting is asked for in one Condition, the only
  // rectangles Fitting can return, so it scans these instead of all (the floor cells
  // measured so far rule out most placements; the choices are the same).
  void SetCandidates(double level);
  // The rectangles among candidates_ with no cell measured below `level` that cover rows
  // [rmin, rmax] and columns [cmin, cmax] (none by default: an empty range).
  Choice Fitting(double level, int rmin = 1 << 30, int rmax = -1, int cmin = 1 << 30,
                 int cmax = -1);

  int rows_, cols_;
  int n_lo_, n_hi_;
  double h_lo_, h_hi_, same_;
  std::vector<Rect> rects_;

  const int* counts_ = nullptr;
  const double* values_ = nullptr;
  std::vector<int> sat_;
  std::vector<int> candidates_;  // rect indices, ascending (SetCandidates)
  std::vector<double> heights_;
  std::vector<Choice> seen_;    // one per seen height that a box fits
  std::vector<double> seen_h_;  // their heights
  std::vector<Choice> unseen_;  // one per height interval
  std::vector<double> cut_lo_, cut_hi_;
  std::vector<double> interval_cum_;
  int n_first_ = 0;
  std::vector<double> n_probs_;
  std::vector<double> n_cum_;
  std::vector<int> measured_;  // cells measured
  std::vector<double> measured_v_;
};

}  // namespace deepig::plan

#endif  // DEEPIG_PLAN_BOX_POSTERIOR_H_
