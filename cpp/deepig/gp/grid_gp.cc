#include "deepig/gp/grid_gp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace deepig::gp {

namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)
constexpr double kVarFloor = 1e-12;             // relative to sigma_f^2, see Entropy()

}  // namespace

GridGp::GridGp(int rows, int cols, const Hyper& hyper, int capacity)
    : kernel_(rows, cols, hyper), sn2_(hyper.sigma_n * hyper.sigma_n) {
  const size_t n = static_cast<size_t>(num_cells());
  mean_.assign(n, 0.0);
  var_.assign(n, kernel_.prior_variance());
  krow_.resize(n);
  Reserve(std::max(capacity, 16));
}

void GridGp::Reserve(int capacity) {
  if (capacity <= capacity_) return;
  // V is capacity x cells and L capacity x capacity doubles: both within kMaxGpStorage.
  const int64_t n64 = num_cells();
  if (int64_t{capacity} * n64 > kMaxGpStorage ||
      int64_t{capacity} * int64_t{capacity} > kMaxGpStorage) {
    throw std::length_error("GP storage for " + std::to_string(capacity) + " measurements on " +
                            std::to_string(n64) + " cells exceeds " +
                            std::to_string(kMaxGpStorage) + " doubles (measurements x cells)");
  }
  const size_t n = static_cast<size_t>(num_cells());
  v_.resize(static_cast<size_t>(capacity) * n);
  std::vector<double> l(static_cast<size_t>(capacity) * capacity, 0.0);
  for (int i = 0; i < m_; ++i) {
    std::copy_n(l_.data() + static_cast<size_t>(i) * capacity_, i + 1,
                l.data() + static_cast<size_t>(i) * capacity);
  }
  l_.swap(l);
  capacity_ = capacity;
  cells_.reserve(static_cast<size_t>(capacity));
  values_.reserve(static_cast<size_t>(capacity));
  diag_.reserve(static_cast<size_t>(capacity));
  beta_.reserve(static_cast<size_t>(capacity));
  lcol_.resize(static_cast<size_t>(capacity));
}

void GridGp::Reset() {
  m_ = 0;
  cells_.clear();
  values_.clear();
  diag_.clear();
  beta_.clear();
  std::fill(mean_.begin(), mean_.end(), 0.0);
  std::fill(var_.begin(), var_.end(), kernel_.prior_variance());
  sum_log_diag_ = 0.0;
  beta_sq_ = 0.0;
}

void GridGp::Add(int cell, double z) {
  const int n = num_cells();
  if (cell < 0 || cell >= n) {
    throw std::invalid_argument("GP measurement cell " + std::to_string(cell) +
                                " is off the grid (" + std::to_string(n) + " cells)");
  }
  if (!std::isfinite(z) || std::abs(z) > kMaxMeasurement) {
    throw std::invalid_argument("GP measurement must be finite with |z| <= 1e12, got " +
                                std::to_string(z));
  }
  if (m_ == capacity_) {
    if (capacity_ > (1 << 29)) throw std::length_error("GP measurement capacity exhausted");
    Reserve(2 * capacity_);
  }

  // New row of L: l = L^-1 K_{A,a} = V[:, a]; d^2 = k(a,a) + sn^2 - |l|^2 = var_a + sn^2.
  double dot_beta = 0.0;
  for (int j = 0; j < m_; ++j) {
    lcol_[j] = VRow(j)[cell];
    dot_beta += lcol_[j] * beta_[j];
  }
  const double d = std::sqrt(std::max(var_[cell], 0.0) + sn2_);
  const double b = (z - dot_beta) / d;

  // New row of V: (k(a, .) - V^T l) / d.
  kernel_.Row(cell, krow_.data());
  Eigen::Map<Eigen::VectorXd> vnew(VRow(m_), n);
  vnew = Eigen::Map<const Eigen::VectorXd>(krow_.data(), n);
  if (m_ > 0) {
    Eigen::Map<const RowMat> v(v_.data(), m_, n);
    vnew.noalias() -= v.transpose() * Eigen::Map<const Eigen::VectorXd>(lcol_.data(), m_);
  }
  vnew /= d;

  double* lrow = l_.data() + static_cast<size_t>(m_) * capacity_;
  std::copy_n(lcol_.data(), m_, lrow);
  lrow[m_] = d;
  for (int v = 0; v < n; ++v) {
    mean_[v] += vnew[v] * b;
    var_[v] = std::max(var_[v] - vnew[v] * vnew[v], 0.0);
  }
  cells_.push_back(cell);
  values_.push_back(z);
  diag_.push_back(d);
  beta_.push_back(b);
  sum_log_diag_ += std::log(d);
  beta_sq_ += b * b;
  ++m_;
}

double GridGp::Covariance(int a, int b) const {
  double c = kernel_(a, b);
  for (int j = 0; j < m_; ++j) c -= VRow(j)[a] * VRow(j)[b];
  return c;
}

void GridGp::CovarianceRow(int a, double* out) const {
  const int n = num_cells();
  kernel_.Row(a, out);
  if (m_ == 0) return;
  Eigen::VectorXd va(m_);
  for (int j = 0; j < m_; ++j) va[j] = VRow(j)[a];
  Eigen::Map<const RowMat> v(v_.data(), m_, n);
  Eigen::Map<Eigen::VectorXd>(out, n).noalias() -= v.transpose() * va;
}

void GridGp::MeanIfAdded(int cell, double z, double* out) const {
  const int n = num_cells();
  CovarianceRow(cell, out);
  const double gain = (z - mean_[cell]) / (std::max(var_[cell], 0.0) + sn2_);
  for (int v = 0; v < n; ++v) out[v] = mean_[v] + out[v] * gain;
}

double GridGp::Entropy() const {
  const double floor = kVarFloor * kernel_.prior_variance();
  double h = 0.0;
  for (double v : var_) h += std::log(std::max(v, floor));
  return 0.5 * (h + num_cells() * (kLog2Pi + 1.0));
}

double GridGp::MutualInformation() const {
  return sum_log_diag_ - m_ * std::log(kernel_.hyper().sigma_n);
}

double GridGp::LogMarginalLikelihood() const {
  return -0.5 * beta_sq_ - sum_log_diag_ - 0.5 * m_ * kLog2Pi;
}

Eigen::MatrixXd GridGp::Cholesky() const {
  Eigen::MatrixXd l = Eigen::MatrixXd::Zero(m_, m_);
  for (int i = 0; i < m_; ++i) {
    for (int j = 0; j <= i; ++j) l(i, j) = l_[static_cast<size_t>(i) * capacity_ + j];
  }
  return l;
}

}  // namespace deepig::gp
