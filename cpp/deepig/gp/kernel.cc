#include "deepig/gp/kernel.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace deepig::gp {

namespace {

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void CheckRange(double v, double lo, double hi, const char* name) {
  if (!std::isfinite(v) || !(v >= lo && v <= hi)) {
    throw std::invalid_argument(std::string("GP hyperparameter ") + name + " must be in [" +
                                Num(lo) + ", " + Num(hi) + "], got " + Num(v));
  }
}

std::vector<double> Table(int size, double lengthscale) {
  std::vector<double> t(static_cast<size_t>(size));
  for (int d = 0; d < size; ++d) {
    t[d] = std::exp(-0.5 * (static_cast<double>(d) * d) / (lengthscale * lengthscale));
  }
  return t;
}

}  // namespace

void Hyper::Validate() const {
  CheckRange(lengthscale, kMinLengthscale, kMaxLengthscale, "lengthscale");
  CheckRange(sigma_f, kMinSigma, kMaxSigma, "sigma_f");
  CheckRange(sigma_n, kMinSigma, kMaxSigma, "sigma_n");
}

GridKernel::GridKernel(int rows, int cols, const Hyper& hyper)
    : rows_(rows), cols_(cols), hyper_(hyper), sf2_(hyper.sigma_f * hyper.sigma_f) {
  if (rows < 1 || cols < 1) {
    throw std::invalid_argument("GP grid must be at least 1x1, got " + std::to_string(rows) + "x" +
                                std::to_string(cols));
  }
  if (int64_t{rows} * int64_t{cols} > kMaxGpCells) {
    throw std::invalid_argument("GP grid of " + std::to_string(rows) + "x" + std::to_string(cols) +
                                " cells is larger than the limit of " +
                                std::to_string(kMaxGpCells) + " cells (rows * cols)");
  }
  hyper.Validate();
  er_ = Table(rows, hyper.lengthscale);
  ec_ = Table(cols, hyper.lengthscale);
}

void GridKernel::Row(int a, double* out) const {
  const int ra = a / cols_, ca = a % cols_;
  for (int r = 0; r < rows_; ++r) {
    const double kr = sf2_ * er_[r > ra ? r - ra : ra - r];
    double* o = out + static_cast<size_t>(r) * cols_;
    for (int c = 0; c < cols_; ++c) o[c] = kr * ec_[c > ca ? c - ca : ca - c];
  }
}

Eigen::MatrixXd GridKernel::Dense(double diagonal) const {
  const int n = num_cells();
  Eigen::MatrixXd k(n, n);
  for (int a = 0; a < n; ++a) Row(a, k.col(a).data());  // symmetric: column a = row a
  k.diagonal().array() += diagonal;
  return k;
}

}  // namespace deepig::gp
