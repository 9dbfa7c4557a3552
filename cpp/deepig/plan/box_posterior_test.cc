#include "deepig/plan/box_posterior.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "deepig/common/fields.h"
#include "deepig/env/field_generator.h"

namespace deepig::plan {
namespace {

Config Boxes(int rows, int cols) {
  Config c;
  c.rows = rows;
  c.cols = cols;
  c.obs_height = 2 * rows;
  c.obs_width = 2 * cols;
  c.generator = "boxes";
  return c;
}

// Per-cell P(box) and E[field] of `draws` posterior samples.
void PosteriorMoments(const BoxPosterior& post, int n, int draws, std::vector<double>* p_box,
                      std::vector<double>* mean) {
  Rng rng(5);
  std::vector<double> f(static_cast<size_t>(n));
  p_box->assign(static_cast<size_t>(n), 0.0);
  mean->assign(static_cast<size_t>(n), 0.0);
  for (int i = 0; i < draws; ++i) {
    post.Sample(&rng, f.data());
    for (int v = 0; v < n; ++v) {
      (*p_box)[v] += f[v] > 0.0 ? 1.0 / draws : 0.0;
      (*mean)[v] += f[v] / draws;
    }
  }
}

// The same moments by rejection from the generator itself: fields whose cells in
// `measured` lie within `tol` of `values`.
int RejectionMoments(const Config& c, const std::vector<int>& measured,
                     const std::vector<double>& values, double tol, int accept,
                     std::vector<double>* p_box, std::vector<double>* mean) {
  const FieldGenerator gen(c);
  Rng rng(11);
  Grid f;
  const int n = c.rows * c.cols;
  std::vector<double> pb(static_cast<size_t>(n), 0.0), m(static_cast<size_t>(n), 0.0);
  int kept = 0, tries = 0;
  while (kept < accept && tries < 50'000'000) {
    ++tries;
    gen.Generate(&rng, &f);
    bool ok = true;
    for (size_t i = 0; i < measured.size() && ok; ++i) {
      ok = std::abs(f.data()[measured[i]] - values[i]) <= tol;
    }
    if (!ok) continue;
    ++kept;
    for (int v = 0; v < n; ++v) {
      pb[v] += f.data()[v] > 0.0 ? 1.0 : 0.0;
      m[v] += f.data()[v];
    }
  }
  for (int v = 0; v < n; ++v) {
    (*p_box).push_back(pb[v] / kept);
    (*mean).push_back(m[v] / kept);
  }
  return kept;
}

TEST(BoxPosteriorTest, RefusesOtherGeneratorsAndNoise) {
  Config c = Boxes(6, 6);
  c.generator = "gaussian";
  EXPECT_THROW(BoxPosterior{c}, std::invalid_argument);
  c = Boxes(6, 6);
  c.noise_std = 0.1;
  EXPECT_THROW(BoxPosterior{c}, std::invalid_argument);
  EXPECT_THROW(BoxPosterior(Boxes(6, 6)).Sample(nullptr, nullptr), std::logic_error);
  c = Boxes(6, 6);
  c.box_height_min = c.box_height_max = 0.5;  // every box one height: heights tell nothing
  EXPECT_THROW(BoxPosterior{c}, std::invalid_argument);
  // 50 x 50 scales the sides to 5..20: 616^2 placements, more than the limit.
  EXPECT_THROW(BoxPosterior{Boxes(50, 50)}, std::invalid_argument);
  EXPECT_NO_THROW(BoxPosterior{Boxes(36, 36)});
  EXPECT_THROW(BoxPosterior{Boxes(37, 37)}, std::invalid_argument);
}

TEST(BoxPosteriorTest, CountsTheGeneratorsRectangles) {
  // 10 x 10, sides 1..4: (10 + 9 + 8 + 7)^2 placements.
  EXPECT_EQ(BoxPosterior(Boxes(10, 10)).num_rects(), 34 * 34);
  // 6 x 6 scales the sides to 1..2 (lround(0.6), lround(2.4)): (6 + 5)^2.
  EXPECT_EQ(BoxPosterior(Boxes(6, 6)).num_rects(), 11 * 11);
}

TEST(BoxPosteriorTest, NothingMeasuredIsThePrior) {
  // With nothing measured P(N) is the prior's uniform one and samples match the
  // generator's per-cell moments.
  const Config c = Boxes(6, 6);
  BoxPosterior post(c);
  const std::vector<int> counts(36, 0);
  const std::vector<double> values(36, 0.0);
  post.Condition(counts.data(), values.data());
  ASSERT_EQ(post.n_first(), 2);
  ASSERT_EQ(post.n_probs().size(), 4u);
  for (double p : post.n_probs()) EXPECT_NEAR(p, 0.25, 1e-12);
  std::vector<double> pb, mean, rb, rm;
  PosteriorMoments(post, 36, 20000, &pb, &mean);
  RejectionMoments(c, {}, {}, 0.0, 20000, &rb, &rm);
  for (int v = 0; v < 36; ++v) {
    EXPECT_NEAR(pb[v], rb[v], 0.02) << v;
    EXPECT_NEAR(mean[v], rm[v], 0.06) << v;
  }
}

TEST(BoxPosteriorTest, MatchesRejectionFromTheGenerator) {
  // Measurements of one generated field: a box cell and some floor cells. Rejection
  // keeps the generator's fields that agree (the box cell within 0.02 of its height).
  const Config c = Boxes(6, 6);
  const std::vector<int> measured = {14, 0, 5, 20, 21, 30};
  const std::vector<double> values = {2.5, 0.0, 0.0, 0.0, 0.0, 0.0};
  std::vector<int> counts(36, 0);
  std::vector<double> vals(36, 0.0);
  for (size_t i = 0; i < measured.size(); ++i) {
    counts[measured[i]] = 1;
    vals[measured[i]] = values[i];
  }
  BoxPosterior post(c);
  post.Condition(counts.data(), vals.data());
  ASSERT_EQ(post.seen_heights().size(), 1u);
  std::vector<double> pb, mean, rb, rm;
  PosteriorMoments(post, 36, 20000, &pb, &mean);
  const int kept = RejectionMoments(c, measured, values, 0.02, 5000, &rb, &rm);
  ASSERT_EQ(kept, 5000);
  for (int v = 0; v < 36; ++v) {
    if (counts[v] > 0) continue;
    EXPECT_NEAR(pb[v], rb[v], 0.035) << v;
    EXPECT_NEAR(mean[v], rm[v], 0.1) << v;
  }
}

TEST(BoxPosteriorTest, ASeenBoxCoversItsCellsAndAvoidsLowerOnes) {
  const Config c = Boxes(10, 10);
  std::vector<int> counts(100, 0);
  std::vector<double> vals(100, 0.0);
  // Two cells at height 3 on row 2, columns 2 and 4; a floor cell below (3, 3).
  for (int v : {22, 24, 33}) counts[v] = 1;
  vals[22] = vals[24] = 3.0;
  BoxPosterior post(c);
  post.Condition(counts.data(), vals.data());
  Rng rng(3);
  std::vector<double> f(100);
  for (int i = 0; i < 500; ++i) {
    post.Sample(&rng, f.data());
    EXPECT_GE(f[23], 3.0);  // the box spans the cells between
    // and stops above the floor cell (33): a box of height 3 over row 3 would cover it.
    EXPECT_NE(f[32], 3.0);
    EXPECT_NE(f[34], 3.0);
    for (int v = 0; v < 100; ++v) EXPECT_GE(f[v], 0.0);
  }
}

TEST(BoxPosteriorTest, ATallerBoxMayHidePartOfALowerOne) {
  // An L of height 2 round a cell measured at 3: the fields overlap by their maximum, so
  // a 2x2 box of height 2 under a taller box over (3, 3) explains it, and both seen
  // boxes are kept (with boxes_min 1, a dropped one would leave N from 1).
  Config c = Boxes(10, 10);
  c.boxes_min = 1;
  std::vector<int> counts(100, 0);
  std::vector<double> vals(100, 0.0);
  for (int v : {22, 23, 32, 33, 21, 12}) counts[v] = 1;
  vals[22] = vals[23] = vals[32] = 2.0;
  vals[33] = 3.0;  // 21 and 12 are floor: the lower box starts at row 2, column 2
  BoxPosterior post(c);
  post.Condition(counts.data(), vals.data());
  ASSERT_EQ(post.seen_heights().size(), 2u);
  EXPECT_EQ(post.n_first(), 2);
  EXPECT_EQ(post.n_probs().size(), 4u);
  Rng rng(2);
  std::vector<double> f(100);
  for (int i = 0; i < 300; ++i) {
    post.Sample(&rng, f.data());
    // The lower box spans rows 2.. and columns 2..: nothing at 2 above or left of it.
    for (int v = 0; v < 100; ++v) {
      if (v / 10 < 2 || v % 10 < 2) {
        EXPECT_NE(f[v], 2.0) << v;
      }
    }
  }
}

TEST(BoxPosteriorTest, MeasurementsTheGeneratorCannotMakeAreKept) {
  // An L of one height round a floor cell: no rectangle fits it; the samples keep the
  // measured cells and stay finite.
  const Config c = Boxes(6, 6);
  std::vector<int> counts(36, 0);
  std::vector<double> vals(36, 0.0);
  for (int v : {0, 1, 6, 7}) counts[v] = 1;
  vals[0] = vals[1] = vals[6] = 2.0;  // cell 7 is floor
  BoxPosterior post(c);
  post.Condition(counts.data(), vals.data());
  EXPECT_TRUE(post.seen_heights().size() == 1u);
  // The height no rectangle fits is dropped: no seen box, so N keeps its prior range.
  EXPECT_EQ(post.n_first(), 2);
  EXPECT_EQ(post.n_probs().size(), 4u);
  Rng rng(1);
  std::vector<double> f(36);
  for (int i = 0; i < 100; ++i) {
    post.Sample(&rng, f.data());
    EXPECT_EQ(f[0], 2.0);                                    // measured cells keep values
    for (int v = 8; v < 36; ++v) EXPECT_NE(f[v], 2.0) << v;  // nothing paints 2 beyond
    for (double x : f) EXPECT_TRUE(std::isfinite(x));
  }
}

}  // namespace
}  // namespace deepig::plan
