// Field generators (behaviour spec, section Generators): one ground-truth field P per
// episode with values in [0, A].
//   boxes    2-5 axis-aligned boxes, sides 1-4 cells, heights U(0.2, 1)A, max on overlap
//   gaussian 1-4 isotropic bumps, sigma U(1, 3) cells, weights U(0.3, 1), max scaled to A
//   gp       a zero-mean SE-kernel GP sample, min-max scaled to [0, A]
//   dataset  a random window of the user's rasters, block-averaged, min-max scaled
// Sizes are for 10x10 and scale with the grid side when Config::scale_with_grid is set.
#ifndef DEEPIG_ENV_FIELD_GENERATOR_H_
#define DEEPIG_ENV_FIELD_GENERATOR_H_

#include <cstdint>

#include "deepig/common/rng.h"
#include "deepig/env/config.h"

namespace deepig {

class FieldGenerator {
 public:
  // config must be valid (Config::Validate). Precomputes what the generator needs
  // (the GP sampler's factors), so construction may cost more than Generate.
  explicit FieldGenerator(const Config& config);

  // Writes a new field into *field (resized to rows x cols). For the dataset
  // generator, `raster` in [0, n) picks the raster (taken mod n) and -1 draws one at
  // random; returns the raster used (-1 for the other generators).
  int64_t Generate(Rng* rng, Grid* field, int64_t raster = -1) const;

 private:
  void Boxes(Rng* rng, Grid* field) const;
  void Gaussian(Rng* rng, Grid* field) const;
  void GpSample(Rng* rng, Grid* field) const;
  int64_t Dataset(Rng* rng, Grid* field, int64_t raster) const;

  Config config_;
  GeneratorKind kind_;
  double scale_mean_ = 1.0;
  // SE kernel on a grid is separable: K = K_rows (x) K_cols, so a sample is
  // F = S_r Z S_c^T with S S^T = K per axis (symmetric square roots, PSD-clamped).
  Grid sqrt_k_rows_;
  Grid sqrt_k_cols_;
};

// The boxes generator's side ranges in cells, [h_lo, h_hi] rows by [w_lo, w_hi] columns:
// box_side_min..box_side_max, scaled with the grid side when Config::scale_with_grid is
// set, rounded, and clamped to [1, grid side]. Shared with the posterior planner
// (plan/box_posterior.h), whose prior must be the generator's.
struct BoxSides {
  int h_lo, h_hi, w_lo, w_hi;
};
BoxSides BoxSideRange(const Config& config);

// Min-max scales *field to [0, amplitude]; a constant field becomes all zeros.
void ScaleToAmplitude(double amplitude, Grid* field);

}  // namespace deepig

#endif  // DEEPIG_ENV_FIELD_GENERATOR_H_
