// The squared-exponential (SE) kernel over the cells of a rows x cols grid (behaviour
// spec, section Field P and estimate):
//   k(a, b) = sigma_f^2 exp(-|a - b|^2 / (2 l^2)),  distances in cells between (row, col),
// and Gaussian measurement noise sigma_n: a measurement is z = f(cell) + eps,
// eps ~ N(0, sigma_n^2). On a grid the kernel is separable,
//   k(a, b) = sigma_f^2 e_r(|row_a - row_b|) e_c(|col_a - col_b|),
// so a whole kernel row costs one multiply per cell from two small tables.
#ifndef DEEPIG_GP_KERNEL_H_
#define DEEPIG_GP_KERNEL_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace deepig::gp {

// Documented limits (docs/semantics.md, "Valid ranges"): within them every posterior
// quantity stays finite; outside them the constructors and Add throw.
inline constexpr double kMinLengthscale = 1e-3;  // cells
inline constexpr double kMaxLengthscale = 1e6;
inline constexpr double kMinSigma = 1e-9;  // sigma_f and sigma_n
inline constexpr double kMaxSigma = 1e9;
inline constexpr int64_t kMaxGpCells = int64_t{1} << 16;  // rows * cols
inline constexpr double kMaxMeasurement = 1e12;           // |z|

struct Hyper {
  double lengthscale = 2.0;  // l, in cells
  double sigma_f = 1.0;      // signal standard deviation
  double sigma_n = 0.1;      // measurement-noise standard deviation (> 0: repeated
                             // measurements of one cell must stay distinguishable)

  // Throws std::invalid_argument unless lengthscale is in [kMinLengthscale,
  // kMaxLengthscale] and sigma_f, sigma_n in [kMinSigma, kMaxSigma].
  void Validate() const;
};

// SE kernel on one grid. Cells are row-major indices row * cols + col.
class GridKernel {
 public:
  // Throws std::invalid_argument for a non-positive grid size or invalid hyperparameters.
  GridKernel(int rows, int cols, const Hyper& hyper);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  int num_cells() const { return rows_ * cols_; }
  const Hyper& hyper() const { return hyper_; }

  // Latent covariance k(a, b) (no noise).
  double operator()(int a, int b) const {
    const int dr = a / cols_ - b / cols_, dc = a % cols_ - b % cols_;
    return sf2_ * er_[dr < 0 ? -dr : dr] * ec_[dc < 0 ? -dc : dc];
  }
  // out[v] = k(a, v) for every cell v (num_cells values).
  void Row(int a, double* out) const;
  // The dense num_cells x num_cells latent covariance, plus `diagonal` on the diagonal.
  Eigen::MatrixXd Dense(double diagonal = 0.0) const;
  double prior_variance() const { return sf2_; }

 private:
  int rows_, cols_;
  Hyper hyper_;
  double sf2_;
  std::vector<double> er_;  // exp(-d^2 / (2 l^2)), d = 0..rows-1
  std::vector<double> ec_;  // same for d = 0..cols-1
};

}  // namespace deepig::gp

#endif  // DEEPIG_GP_KERNEL_H_
