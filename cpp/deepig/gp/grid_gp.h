// A zero-mean Gaussian process over the cells of one grid with fixed hyperparameters,
// conditioned incrementally on noisy measurements (MB-DeepIG's estimate, the GP
// baselines, the posterior entropy of paper Fig. 7c).
//
// Measurements y_1..y_m at cells a_1..a_m (repeats allowed: every measurement is its own
// noisy observation, so measuring a cell twice halves its noise variance, as it should).
// With K_AA the latent covariance of the measured cells and Sigma = K_AA + sigma_n^2 I:
//   L L^T = Sigma                (Cholesky, one new row per measurement),
//   V     = L^-1 K_A.            (m x num_cells),
//   beta  = L^-1 y,
//   mean  = V^T beta,            var = diag(K) - colsum(V .* V)   (latent f, no noise).
// Add() appends one measurement in O(m * num_cells): the new row of L is the stored
// column V[:, a] (no solve), its diagonal d = sqrt(var_a + sigma_n^2) >= sigma_n, and the
// mean and variance of every cell are updated by one rank-one term each. Nothing is
// ever refitted; Reset() drops the measurements but keeps the allocations.
#ifndef DEEPIG_GP_GRID_GP_H_
#define DEEPIG_GP_GRID_GP_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "deepig/gp/kernel.h"

namespace deepig::gp {

// Doubles of V (measurements x cells) or L (measurements^2) a GridGp may hold: 2 GiB.
inline constexpr int64_t kMaxGpStorage = int64_t{1} << 28;

class GridGp {
 public:
  // capacity: measurements to allocate for up front (grows on demand).
  // Throws std::invalid_argument for a bad grid or hyperparameters, std::length_error
  // when capacity x cells exceeds kMaxGpStorage.
  GridGp(int rows, int cols, const Hyper& hyper, int capacity = 0);

  // Back to the prior (no measurements).
  void Reset();
  // Conditions on measurement z of `cell` (row-major index). Throws std::invalid_argument
  // for a cell off the grid or a non-finite z; the state is then unchanged.
  void Add(int cell, double z);
  void Reserve(int capacity);

  int rows() const { return kernel_.rows(); }
  int cols() const { return kernel_.cols(); }
  int num_cells() const { return kernel_.num_cells(); }
  int num_measurements() const { return m_; }
  const Hyper& hyper() const { return kernel_.hyper(); }
  const GridKernel& kernel() const { return kernel_; }
  // Measured cells and values, in the order added.
  const std::vector<int>& cells() const { return cells_; }
  const std::vector<double>& values() const { return values_; }

  // Posterior mean and variance of the latent field at every cell (num_cells values,
  // row-major); the variance excludes the measurement noise.
  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& variance() const { return var_; }
  // Posterior latent covariance of two cells, O(m).
  double Covariance(int a, int b) const;
  // out[v] = posterior latent covariance of cell a and every cell v, O(m * num_cells).
  void CovarianceRow(int a, double* out) const;
  // out[v] = posterior mean at every cell v if one more measurement z of `cell` were
  // added (state unchanged), O(m * num_cells). For "what if only this robot measured".
  void MeanIfAdded(int cell, double z, double* out) const;

  // Posterior differential entropy of the field, in nats: the sum over cells of the
  // marginal entropies 0.5 log(2 pi e var_v) (latent variances, floored at
  // 1e-12 sigma_f^2, below which the subtraction diag(K) - sum V^2 is round-off).
  // This is the quantity we take paper Fig. 7c to show; see docs in gp.py.
  double Entropy() const;
  // I(f; y_A) = 0.5 log det(I + K_AA / sigma_n^2) = sum_j log(d_j / sigma_n): the exact
  // reduction of the *joint* differential entropy of the latent field over all cells
  // by the measurements so far (joint posterior entropy = joint prior entropy - this).
  double MutualInformation() const;
  // log p(y_A) of the measurements so far under the GP (0 with none), O(m).
  double LogMarginalLikelihood() const;
  // The Cholesky factor L of K_AA + sigma_n^2 I (m x m, lower), for tests.
  Eigen::MatrixXd Cholesky() const;

 private:
  double* VRow(int j) { return v_.data() + static_cast<size_t>(j) * num_cells(); }
  const double* VRow(int j) const { return v_.data() + static_cast<size_t>(j) * num_cells(); }

  GridKernel kernel_;
  double sn2_;
  int m_ = 0;
  int capacity_ = 0;
  std::vector<int> cells_;
  std::vector<double> values_;
  std::vector<double> v_;      // V, m rows of num_cells (row j = L^-1 row j of K_A.)
  std::vector<double> l_;      // L, row-major with row stride capacity_
  std::vector<double> diag_;   // d_j = L_jj
  std::vector<double> beta_;   // L^-1 y
  std::vector<double> mean_;   // posterior mean per cell
  std::vector<double> var_;    // posterior latent variance per cell
  std::vector<double> krow_;   // scratch: a kernel row
  std::vector<double> lcol_;   // scratch: the new row of L
  double sum_log_diag_ = 0.0;  // sum_j log d_j
  double beta_sq_ = 0.0;       // |beta|^2
};

}  // namespace deepig::gp

#endif  // DEEPIG_GP_GRID_GP_H_
