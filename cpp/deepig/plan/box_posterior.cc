#include "deepig/plan/box_posterior.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "deepig/env/field_generator.h"

namespace deepig::plan {

namespace {

// Measured values closer than this share of the amplitude are one box's height
// (measurements are noise-free).
constexpr double kSameShare = 1e-9;

}  // namespace

int BoxPosterior::Choice::Draw(Rng* rng) const {
  const double u = rng->Uniform() * cum.back();
  const auto it = std::upper_bound(cum.begin(), cum.end(), u);
  const size_t i = std::min(static_cast<size_t>(it - cum.begin()), cum.size() - 1);
  return rect[i];
}

void BoxPosterior::CheckTask(const Config& config) {
  if (config.generator_kind() != GeneratorKind::kBoxes || config.noise_std != 0.0) {
    throw std::invalid_argument(
        "planner 'posterior' models the boxes generator with noise-free measurements: "
        "it needs generator 'boxes' and noise_std 0, got generator '" +
        config.generator + "', noise_std " + std::to_string(config.noise_std));
  }
  const BoxSides s = BoxSideRange(config);
  double placements_h = 0.0, placements_w = 0.0;
  for (int h = s.h_lo; h <= s.h_hi; ++h) placements_h += config.rows - h + 1;
  for (int w = s.w_lo; w <= s.w_hi; ++w) placements_w += config.cols - w + 1;
  if (placements_h * placements_w > kMaxRects) {
    throw std::invalid_argument(
        "planner 'posterior' enumerates every box placement: " +
        std::to_string(static_cast<int64_t>(placements_h * placements_w)) + " for this " +
        std::to_string(config.rows) + "x" + std::to_string(config.cols) +
        " grid and its box sides, more than its limit " + std::to_string(kMaxRects) +
        " (square grids up to 36x36 with the default sides)");
  }
  const double lo = config.box_height_min * config.amplitude;
  const double hi = config.box_height_max * config.amplitude;
  if (!(hi - lo > 1e3 * kSameShare * config.amplitude)) {
    throw std::invalid_argument(
        "planner 'posterior' tells boxes apart by their heights, so it needs box_height_max > "
        "box_height_min, got " +
        std::to_string(config.box_height_min) + " and " + std::to_string(config.box_height_max));
  }
}

BoxPosterior::BoxPosterior(const Config& config) : rows_(config.rows), cols_(config.cols) {
  CheckTask(config);
  const BoxSides s = BoxSideRange(config);
  const double sides = static_cast<double>(s.h_hi - s.h_lo + 1) * (s.w_hi - s.w_lo + 1);
  for (int h = s.h_lo; h <= s.h_hi; ++h) {
    for (int w = s.w_lo; w <= s.w_hi; ++w) {
      const double p = 1.0 / (sides * (rows_ - h + 1) * (cols_ - w + 1));
      for (int r0 = 0; r0 + h <= rows_; ++r0) {
        for (int c0 = 0; c0 + w <= cols_; ++c0) rects_.push_back({r0, c0, h, w, p});
      }
    }
  }
  n_lo_ = config.boxes_min;
  n_hi_ = config.boxes_max;
  h_lo_ = config.box_height_min * config.amplitude;
  h_hi_ = config.box_height_max * config.amplitude;
  same_ = kSameShare * config.amplitude;
  sat_.assign(static_cast<size_t>((rows_ + 1) * (cols_ + 1)), 0);
}

void BoxPosterior::CountBelow(double level) {
  const int w = cols_ + 1;
  for (int r = 0; r < rows_; ++r) {
    int run = 0;
    for (int c = 0; c < cols_; ++c) {
      const int v = r * cols_ + c;
      run += (counts_[v] > 0 && values_[v] < level) ? 1 : 0;
      sat_[(r + 1) * w + c + 1] = sat_[r * w + c + 1] + run;
    }
  }
}

void BoxPosterior::SetCandidates(double level) {
  CountBelow(level);
  candidates_.clear();
  for (int i = 0; i < num_rects(); ++i) {
    if (ForbiddenIn(rects_[i]) == 0) candidates_.push_back(i);
  }
}

BoxPosterior::Choice BoxPosterior::Fitting(double level, int rmin, int rmax, int cmin, int cmax) {
  CountBelow(level);
  Choice choice;
  double cum = 0.0;
  for (const int i : candidates_) {
    const Rect& r = rects_[i];
    if (r.r0 > rmin || r.r0 + r.h - 1 < rmax || r.c0 > cmin || r.c0 + r.w - 1 < cmax) continue;
    if (ForbiddenIn(r) > 0) continue;
    cum += r.prior;
    choice.rect.push_back(i);
    choice.cum.push_back(cum);
  }
  return choice;
}

void BoxPosterior::Condition(const int* counts, const double* values) {
  counts_ = counts;
  values_ = values;
  const int n = rows_ * cols_;
  measured_.clear();
  measured_v_.clear();
  heights_.clear();
  for (int v = 0; v < n; ++v) {
    if (counts[v] <= 0) continue;
    measured_.push_back(v);
    measured_v_.push_back(values[v]);
    if (values[v] > same_) heights_.push_back(values[v]);
  }
  std::sort(heights_.begin(), heights_.end());
  heights_.erase(std::unique(heights_.begin(), heights_.end(),
                             [this](double a, double b) { return std::abs(a - b) <= same_; }),
                 heights_.end());

  // Every level below is at least the lowest box height (unseen boxes) or a seen height
  // less same_ (seen boxes): the rectangles free of cells measured below that are the
  // only ones any level admits.
  SetCandidates(heights_.empty() ? h_lo_ : std::min(h_lo_, heights_.front() - same_));

  // Seen boxes: a rectangle covering the bounding box of the cells at that height and
  // no cell measured below it.
  seen_.clear();
  seen_h_.clear();
  for (const double h : heights_) {
    int rmin = rows_, rmax = -1, cmin = cols_, cmax = -1;
    for (size_t i = 0; i < measured_.size(); ++i) {
      if (std::abs(measured_v_[i] - h) > same_) continue;
      const int r = measured_[i] / cols_, c = measured_[i] % cols_;
      rmin = std::min(rmin, r);
      rmax = std::max(rmax, r);
      cmin = std::min(cmin, c);
      cmax = std::max(cmax, c);
    }
    Choice choice = Fitting(h - same_, rmin, rmax, cmin, cmax);
    if (choice.total() > 0.0) {
      seen_.push_back(std::move(choice));
      seen_h_.push_back(h);
    }
  }

  // Unseen boxes: the height range cut at the seen heights; in each interval a box
  // avoids every cell measured below it.
  cut_lo_.clear();
  cut_hi_.clear();
  unseen_.clear();
  interval_cum_.clear();
  double q = 0.0;
  double lo = h_lo_;
  const double span = h_hi_ - h_lo_;
  for (size_t j = 0; j <= heights_.size(); ++j) {
    double hi = j < heights_.size() ? heights_[j] : h_hi_;
    if (hi <= lo) continue;
    hi = std::min(hi, h_hi_);
    Choice choice = Fitting(0.5 * (lo + hi));
    if (choice.total() > 0.0) {
      q += (hi - lo) / span * choice.total();
      cut_lo_.push_back(lo);
      cut_hi_.push_back(hi);
      unseen_.push_back(std::move(choice));
      interval_cum_.push_back(q);
    }
    lo = hi;
    if (lo >= h_hi_) break;
  }

  // P(N | data) ~ N! / (N - k)! q^(N - k) over N in [max(n_lo, k), n_hi] (uniform P(N)).
  const int k = static_cast<int>(seen_.size());
  n_first_ = std::max(n_lo_, k);
  n_probs_.clear();
  n_cum_.clear();
  if (n_first_ > n_hi_ || q <= 0.0) {
    n_first_ = k;  // impossible under the generator: no unseen box
    n_probs_.push_back(1.0);
  } else {
    std::vector<double> logw;
    double top = -INFINITY;
    for (int m = n_first_; m <= n_hi_; ++m) {
      // log(m! / (m - k)!) summed directly: std::lgamma writes the global signgam, a
      // data race when planners decide on several threads.
      double lw = (m - k) * std::log(q);
      for (int i = m - k + 1; i <= m; ++i) lw += std::log(static_cast<double>(i));
      logw.push_back(lw);
      top = std::max(top, lw);
    }
    double total = 0.0;
    for (const double lw : logw) {
      n_probs_.push_back(std::exp(lw - top));
      total += n_probs_.back();
    }
    for (double& p : n_probs_) p /= total;
  }
  double cum = 0.0;
  for (const double p : n_probs_) n_cum_.push_back(cum += p);
}

void BoxPosterior::Sample(Rng* rng, double* field) const {
  if (counts_ == nullptr) throw std::logic_error("BoxPosterior::Sample before Condition");
  const int n = rows_ * cols_;
  std::fill_n(field, n, 0.0);
  auto paint = [&](const Rect& r, double h) {
    for (int rr = r.r0; rr < r.r0 + r.h; ++rr) {
      double* row = field + rr * cols_;
      for (int cc = r.c0; cc < r.c0 + r.w; ++cc) row[cc] = std::max(row[cc], h);
    }
  };
  for (size_t j = 0; j < seen_.size(); ++j) paint(rects_[seen_[j].Draw(rng)], seen_h_[j]);
  const double u = rng->Uniform() * n_cum_.back();
  const size_t pick = std::min(
      static_cast<size_t>(std::upper_bound(n_cum_.begin(), n_cum_.end(), u) - n_cum_.begin()),
      n_cum_.size() - 1);
  const int extra = n_first_ + static_cast<int>(pick) - static_cast<int>(seen_.size());
  for (int b = 0; b < extra && !unseen_.empty(); ++b) {
    const double ui = rng->Uniform() * interval_cum_.back();
    const size_t j = std::min(
        static_cast<size_t>(std::upper_bound(interval_cum_.begin(), interval_cum_.end(), ui) -
                            interval_cum_.begin()),
        interval_cum_.size() - 1);
    const double g = rng->Uniform(cut_lo_[j], cut_hi_[j]);
    paint(rects_[unseen_[j].Draw(rng)], g);
  }
  for (size_t i = 0; i < measured_.size(); ++i) field[measured_[i]] = measured_v_[i];
}

}  // namespace deepig::plan
