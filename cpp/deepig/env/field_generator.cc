#include "deepig/env/field_generator.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace deepig {

namespace {

// Symmetric PSD square root of the 1-D SE kernel matrix over n unit-spaced points.
Grid SeKernelSqrt(int n, double lengthscale) {
  Eigen::MatrixXd k(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double d = static_cast<double>(i - j);
      k(i, j) = std::exp(-d * d / (2.0 * lengthscale * lengthscale));
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(k);
  const Eigen::VectorXd sqrt_vals = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eig.eigenvectors() * sqrt_vals.asDiagonal() * eig.eigenvectors().transpose();
}

int ScaledSide(double cells, double scale, int limit) {
  const int v = static_cast<int>(std::lround(cells * scale));
  return std::clamp(v, 1, limit);
}

}  // namespace

BoxSides BoxSideRange(const Config& config) {
  const double sr = config.scale_with_grid ? config.rows / 10.0 : 1.0;
  const double sc = config.scale_with_grid ? config.cols / 10.0 : 1.0;
  BoxSides s;
  s.h_lo = ScaledSide(config.box_side_min, sr, config.rows);
  s.h_hi = std::max(s.h_lo, ScaledSide(config.box_side_max, sr, config.rows));
  s.w_lo = ScaledSide(config.box_side_min, sc, config.cols);
  s.w_hi = std::max(s.w_lo, ScaledSide(config.box_side_max, sc, config.cols));
  return s;
}

void ScaleToAmplitude(double amplitude, Grid* field) {
  const double lo = field->minCoeff();
  const double hi = field->maxCoeff();
  if (hi > lo) {
    const double scale = amplitude / (hi - lo);
    if (std::isfinite(scale)) {
      *field = (field->array() - lo) * scale;
    } else {  // a range of subnormals: divide first so that nothing overflows
      *field = ((field->array() - lo) / (hi - lo)) * amplitude;
    }
  } else {
    field->setZero();
  }
}

FieldGenerator::FieldGenerator(const Config& config)
    : config_(config), kind_(config.generator_kind()) {
  if (config.scale_with_grid) {
    scale_mean_ = (config.rows + config.cols) / 20.0;
  }
  if (kind_ == GeneratorKind::kGp) {
    const double ell = config.gp_lengthscale * scale_mean_;
    sqrt_k_rows_ = SeKernelSqrt(config.rows, ell);
    sqrt_k_cols_ = config.cols == config.rows ? sqrt_k_rows_ : SeKernelSqrt(config.cols, ell);
  }
}

int64_t FieldGenerator::Generate(Rng* rng, Grid* field, int64_t raster) const {
  field->resize(config_.rows, config_.cols);
  switch (kind_) {
    case GeneratorKind::kBoxes:
      Boxes(rng, field);
      break;
    case GeneratorKind::kGaussian:
      Gaussian(rng, field);
      break;
    case GeneratorKind::kGp:
      GpSample(rng, field);
      break;
    case GeneratorKind::kDataset:
      return Dataset(rng, field, raster);
  }
  return -1;
}

void FieldGenerator::Boxes(Rng* rng, Grid* field) const {
  const Config& c = config_;
  field->setZero();
  const BoxSides sides = BoxSideRange(c);
  const int n = static_cast<int>(rng->UniformInt(c.boxes_min, c.boxes_max));
  for (int b = 0; b < n; ++b) {
    const int h = static_cast<int>(rng->UniformInt(sides.h_lo, sides.h_hi));
    const int w = static_cast<int>(rng->UniformInt(sides.w_lo, sides.w_hi));
    const int r0 = static_cast<int>(rng->UniformInt(0, c.rows - h));
    const int c0 = static_cast<int>(rng->UniformInt(0, c.cols - w));
    const double height = rng->Uniform(c.box_height_min, c.box_height_max) * c.amplitude;
    field->block(r0, c0, h, w) = field->block(r0, c0, h, w).cwiseMax(height);
  }
}

void FieldGenerator::Gaussian(Rng* rng, Grid* field) const {
  const Config& c = config_;
  field->setZero();
  const int n = static_cast<int>(rng->UniformInt(c.bumps_min, c.bumps_max));
  for (int b = 0; b < n; ++b) {
    // Centres are continuous positions over the cell centres' span [0, rows-1] x [0, cols-1].
    const double cr = rng->Uniform(0.0, c.rows - 1.0);
    const double cc = rng->Uniform(0.0, c.cols - 1.0);
    const double sigma = rng->Uniform(c.bump_sigma_min, c.bump_sigma_max) * scale_mean_;
    const double weight = rng->Uniform(c.bump_weight_min, c.bump_weight_max);
    const double inv = 1.0 / (2.0 * sigma * sigma);
    for (int r = 0; r < c.rows; ++r) {
      for (int col = 0; col < c.cols; ++col) {
        const double dr = r - cr, dc = col - cc;
        (*field)(r, col) += weight * std::exp(-(dr * dr + dc * dc) * inv);
      }
    }
  }
  const double hi = field->maxCoeff();
  if (hi > 0) *field *= c.amplitude / hi;
}

void FieldGenerator::GpSample(Rng* rng, Grid* field) const {
  Grid z(config_.rows, config_.cols);
  for (int i = 0; i < z.size(); ++i) z.data()[i] = rng->Normal();
  *field = sqrt_k_rows_ * z * sqrt_k_cols_.transpose();
  ScaleToAmplitude(config_.amplitude, field);
}

int64_t FieldGenerator::Dataset(Rng* rng, Grid* field, int64_t raster) const {
  const Config& c = config_;
  const auto& rasters = *c.dataset;
  const int64_t n = static_cast<int64_t>(rasters.size());
  const int64_t index = raster >= 0 ? raster % n : rng->UniformInt(0, n - 1);
  const Grid& src = rasters[static_cast<size_t>(index)];
  const int b = c.dataset_block;
  const int wr = c.rows * b, wc = c.cols * b;
  const int r0 = static_cast<int>(rng->UniformInt(0, src.rows() - wr));
  const int c0 = static_cast<int>(rng->UniformInt(0, src.cols() - wc));
  for (int r = 0; r < c.rows; ++r) {
    for (int col = 0; col < c.cols; ++col) {
      (*field)(r, col) = src.block(r0 + r * b, c0 + col * b, b, b).mean();
    }
  }
  ScaleToAmplitude(c.amplitude, field);
  return index;
}

}  // namespace deepig
