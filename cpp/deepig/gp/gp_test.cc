#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/gp/complement.h"
#include "deepig/gp/grid_gp.h"
#include "deepig/gp/kernel.h"
#include "deepig/gp/likelihood.h"

namespace deepig::gp {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;

Eigen::MatrixXd Points(const std::vector<int>& cells, int cols) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(cells.size()), 2);
  for (size_t i = 0; i < cells.size(); ++i) {
    x(static_cast<Eigen::Index>(i), 0) = cells[i] / cols;
    x(static_cast<Eigen::Index>(i), 1) = cells[i] % cols;
  }
  return x;
}

// Batch posterior by the textbook formulas, for comparison.
struct Batch {
  Eigen::VectorXd mean, var;
  double lml, mi;
};

Batch BatchPosterior(const GridKernel& k, const std::vector<int>& cells,
                     const std::vector<double>& z) {
  const Eigen::Index m = static_cast<Eigen::Index>(cells.size());
  const int n = k.num_cells();
  const double sn2 = k.hyper().sigma_n * k.hyper().sigma_n;
  Eigen::MatrixXd kaa(m, m), kav(m, n);
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < m; ++j) kaa(i, j) = k(cells[i], cells[j]);
    for (int v = 0; v < n; ++v) kav(i, v) = k(cells[i], v);
  }
  Eigen::MatrixXd s = kaa;
  s.diagonal().array() += sn2;
  Eigen::LLT<Eigen::MatrixXd> llt(s);
  const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(z.data(), m);
  Batch b;
  b.mean = kav.transpose() * llt.solve(y);
  b.var = Eigen::VectorXd::Constant(n, k.prior_variance()) -
          (kav.array() * llt.solve(kav).array()).colwise().sum().transpose().matrix();
  const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  b.lml = -0.5 * y.dot(llt.solve(y)) - 0.5 * logdet - 0.5 * static_cast<double>(m) * kLog2Pi;
  b.mi = 0.5 * (logdet - static_cast<double>(m) * std::log(sn2));
  return b;
}

TEST(GridKernelTest, SeparableRowMatchesDefinition) {
  const Hyper h{1.7, 1.3, 0.2};
  GridKernel k(4, 6, h);
  std::vector<double> row(24);
  k.Row(9, row.data());
  for (int v = 0; v < 24; ++v) {
    const double dr = 9 / 6 - v / 6, dc = 9 % 6 - v % 6;
    const double want = 1.69 * std::exp(-(dr * dr + dc * dc) / (2 * 1.7 * 1.7));
    EXPECT_NEAR(row[v], want, 1e-15);
    EXPECT_NEAR(k(9, v), want, 1e-15);
  }
  EXPECT_THROW(GridKernel(0, 3, h), std::invalid_argument);
  EXPECT_THROW(GridKernel(3, 3, Hyper{-1.0, 1.0, 0.1}), std::invalid_argument);
  EXPECT_THROW(GridKernel(3, 3, Hyper{1.0, 1.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(GridKernel(3, 3, Hyper{NAN, 1.0, 0.1}), std::invalid_argument);
}

TEST(GridGpTest, IncrementalEqualsBatchWithRepeats) {
  const Hyper h{2.0, 1.5, 0.3};
  GridGp gp(7, 9, h, 2);  // small capacity: exercises growth
  Rng rng(3);
  std::vector<int> cells;
  std::vector<double> z;
  for (int i = 0; i < 40; ++i) {
    // Every third measurement repeats an earlier cell.
    const int c = (i % 3 == 2) ? cells[static_cast<size_t>(rng.UniformInt(0, i - 1))]
                               : static_cast<int>(rng.UniformInt(0, 62));
    cells.push_back(c);
    z.push_back(rng.Normal() * 2.0 + 1.0);
    gp.Add(c, z.back());
    if (i % 7 == 0 || i == 39) {
      const Batch b = BatchPosterior(gp.kernel(), cells, z);
      for (int v = 0; v < 63; ++v) {
        EXPECT_NEAR(gp.mean()[v], b.mean[v], 1e-10) << "i=" << i << " v=" << v;
        EXPECT_NEAR(gp.variance()[v], b.var[v], 1e-10) << "i=" << i << " v=" << v;
      }
      EXPECT_NEAR(gp.LogMarginalLikelihood(), b.lml, 1e-9);
      EXPECT_NEAR(gp.MutualInformation(), b.mi, 1e-9);
      const double dense = LogMarginalLikelihood(
          Points(cells, 9), Eigen::Map<const Eigen::VectorXd>(z.data(), i + 1), h);
      EXPECT_NEAR(gp.LogMarginalLikelihood(), dense, 1e-9);
    }
  }
  // L L^T = K_AA + sn^2 I.
  const Eigen::MatrixXd l = gp.Cholesky();
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      const double want = gp.kernel()(cells[i], cells[j]) + (i == j ? 0.09 : 0.0);
      EXPECT_NEAR(l.row(i).dot(l.row(j)), want, 1e-12);
    }
  }
  double h_sum = 0.0;
  for (double v : gp.variance()) h_sum += 0.5 * std::log(2 * M_PI * M_E * v);
  EXPECT_NEAR(gp.Entropy(), h_sum, 1e-9);
}

TEST(GridGpTest, RepeatedMeasurementsAreSeparateObservations) {
  // Two measurements of one cell == one measurement of their mean with noise sn^2 / 2.
  const Hyper h{1.5, 1.0, 0.4};
  GridGp twice(5, 5, h);
  twice.Add(12, 1.0);
  twice.Add(12, 2.0);
  GridGp once(5, 5, Hyper{1.5, 1.0, 0.4 / std::sqrt(2.0)});
  once.Add(12, 1.5);
  for (int v = 0; v < 25; ++v) {
    EXPECT_NEAR(twice.mean()[v], once.mean()[v], 1e-12);
    EXPECT_NEAR(twice.variance()[v], once.variance()[v], 1e-12);
  }
  EXPECT_LT(twice.variance()[12], once.variance()[12] + 1e-12);
  GridGp single(5, 5, h);
  single.Add(12, 1.5);
  EXPECT_LT(twice.variance()[12], single.variance()[12]);
}

TEST(GridGpTest, ManyRepeatsStayStable) {
  GridGp gp(4, 4, Hyper{3.0, 1.0, 1e-3});
  for (int i = 0; i < 300; ++i) gp.Add(i % 3, 0.5);
  for (int v = 0; v < 16; ++v) {
    EXPECT_TRUE(std::isfinite(gp.mean()[v]));
    EXPECT_GE(gp.variance()[v], 0.0);
  }
  EXPECT_NEAR(gp.mean()[0], 0.5, 1e-4);
  EXPECT_TRUE(std::isfinite(gp.Entropy()));
}

TEST(GridGpTest, MeanIfAddedCovarianceAndReset) {
  const Hyper h{2.0, 1.0, 0.1};
  GridGp gp(6, 6, h);
  gp.Add(0, 1.0);
  gp.Add(14, -0.5);
  std::vector<double> what_if(36), row(36);
  gp.MeanIfAdded(20, 2.0, what_if.data());
  gp.CovarianceRow(20, row.data());
  for (int v = 0; v < 36; ++v) EXPECT_NEAR(row[v], gp.Covariance(20, v), 1e-14);
  EXPECT_NEAR(row[20], gp.variance()[20], 1e-14);
  GridGp copy = gp;
  copy.Add(20, 2.0);
  for (int v = 0; v < 36; ++v) EXPECT_NEAR(what_if[v], copy.mean()[v], 1e-12);
  EXPECT_EQ(gp.num_measurements(), 2);
  gp.Reset();
  EXPECT_EQ(gp.num_measurements(), 0);
  for (int v = 0; v < 36; ++v) {
    EXPECT_EQ(gp.mean()[v], 0.0);
    EXPECT_EQ(gp.variance()[v], 1.0);
  }
  EXPECT_EQ(gp.MutualInformation(), 0.0);
  EXPECT_EQ(gp.LogMarginalLikelihood(), 0.0);
  EXPECT_NEAR(gp.Entropy(), 36 * 0.5 * std::log(2 * M_PI * M_E), 1e-12);
  EXPECT_THROW(gp.Add(36, 0.0), std::invalid_argument);
  EXPECT_THROW(gp.Add(-1, 0.0), std::invalid_argument);
  EXPECT_THROW(gp.Add(3, NAN), std::invalid_argument);
  EXPECT_EQ(gp.num_measurements(), 0);
}

TEST(LikelihoodTest, DenseGradientMatchesFiniteDifferences) {
  Rng rng(11);
  Eigen::MatrixXd x(25, 2);
  Eigen::VectorXd y(25);
  for (int i = 0; i < 25; ++i) {
    x(i, 0) = static_cast<double>(rng.UniformInt(0, 7));
    x(i, 1) = static_cast<double>(rng.UniformInt(0, 7));
    y[i] = rng.Normal();
  }
  const Hyper h{1.8, 0.9, 0.25};
  Gradient g;
  LogMarginalLikelihood(x, y, h, &g);
  const double eps = 1e-6;
  for (int k = 0; k < 3; ++k) {
    Hyper hp = h, hm = h;
    double* pp = k == 0 ? &hp.lengthscale : k == 1 ? &hp.sigma_f : &hp.sigma_n;
    double* pm = k == 0 ? &hm.lengthscale : k == 1 ? &hm.sigma_f : &hm.sigma_n;
    *pp *= std::exp(eps);
    *pm *= std::exp(-eps);
    const double fd =
        (LogMarginalLikelihood(x, y, hp) - LogMarginalLikelihood(x, y, hm)) / (2 * eps);
    EXPECT_NEAR(g[k], fd, 1e-6 * std::max(1.0, std::abs(fd))) << k;
  }
}

std::vector<Grid> SampleFields(int rows, int cols, const Hyper& h, int count, uint64_t seed) {
  GridKernel k(rows, cols, h);
  Eigen::LLT<Eigen::MatrixXd> llt(k.Dense(h.sigma_n * h.sigma_n));
  Rng rng(seed);
  std::vector<Grid> out;
  const int n = rows * cols;
  for (int f = 0; f < count; ++f) {
    Eigen::VectorXd e(n);
    for (int i = 0; i < n; ++i) e[i] = rng.Normal();
    const Eigen::VectorXd y = llt.matrixL() * e;
    out.push_back(Eigen::Map<const Grid>(y.data(), rows, cols));
  }
  return out;
}

TEST(LikelihoodTest, GridLikelihoodEqualsDenseAndGradientMatches) {
  const std::vector<Grid> fields = SampleFields(5, 7, Hyper{1.5, 1.2, 0.2}, 3, 5);
  GridLikelihood lik(fields);
  const Hyper h{2.1, 0.8, 0.3};
  std::vector<int> all(35);
  for (int i = 0; i < 35; ++i) all[i] = i;
  double dense = 0.0;
  Gradient gd = Gradient::Zero();
  for (const Grid& f : fields) {
    Gradient gi;
    const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(f.data(), 35);
    dense += LogMarginalLikelihood(Points(all, 7), y, h, &gi);
    gd += gi;
  }
  Gradient g;
  EXPECT_NEAR(lik.Evaluate(h, &g), dense, 1e-8);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(g[k], gd[k], 1e-8) << k;
  const double eps = 1e-6;
  for (int k = 0; k < 3; ++k) {
    Hyper hp = h, hm = h;
    double* pp = k == 0 ? &hp.lengthscale : k == 1 ? &hp.sigma_f : &hp.sigma_n;
    double* pm = k == 0 ? &hm.lengthscale : k == 1 ? &hm.sigma_f : &hm.sigma_n;
    *pp *= std::exp(eps);
    *pm *= std::exp(-eps);
    const double fd = (lik.Evaluate(hp) - lik.Evaluate(hm)) / (2 * eps);
    EXPECT_NEAR(g[k], fd, 1e-6 * std::max(1.0, std::abs(fd))) << k;
  }
}

TEST(FitTest, RecoversKnownHyperparameters) {
  const Hyper truth{2.0, 1.5, 0.1};
  const std::vector<Grid> fields = SampleFields(12, 12, truth, 30, 21);
  const FitResult r = Fit(fields);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.hyper.lengthscale, truth.lengthscale, 0.1 * truth.lengthscale);
  EXPECT_NEAR(r.hyper.sigma_f, truth.sigma_f, 0.15 * truth.sigma_f);
  EXPECT_NEAR(r.hyper.sigma_n, truth.sigma_n, 0.1 * truth.sigma_n);
  // A maximum: the gradient vanishes and the truth is no better.
  GridLikelihood lik(fields);
  Gradient g;
  EXPECT_NEAR(lik.Evaluate(r.hyper, &g), r.log_likelihood, 1e-9);
  EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-2 * static_cast<double>(fields.size()));
  EXPECT_GE(r.log_likelihood, lik.Evaluate(truth) - 1e-6);
}

TEST(FitTest, DegenerateInputIsRejected) {
  EXPECT_THROW(Fit({}), std::invalid_argument);
  Grid ok = Grid::Zero(4, 4);
  ok(1, 2) = 1.0;
  EXPECT_THROW(Fit({ok, Grid::Constant(4, 4, 2.0)}), std::invalid_argument);
  Grid nan = ok;
  nan(0, 0) = NAN;
  EXPECT_THROW(Fit({nan}), std::invalid_argument);
  Grid inf = ok;
  inf(0, 0) = INFINITY;
  EXPECT_THROW(Fit({inf}), std::invalid_argument);
  EXPECT_THROW(Fit({ok, Grid::Zero(4, 5)}), std::invalid_argument);
  EXPECT_THROW(Fit({Grid::Constant(1, 1, 1.0)}), std::invalid_argument);
  FitOptions bad;
  bad.lengthscale_min = 5.0;
  bad.lengthscale_max = 1.0;
  EXPECT_THROW(Fit({ok}, bad), std::invalid_argument);
  try {
    Fit({ok, Grid::Constant(4, 4, 2.0)});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("field 1 is constant"), std::string::npos) << e.what();
  }
}

TEST(FitTest, StaysInsideBounds) {
  // Noise-free smooth fields push sigma_n to its lower bound; the fit must stay finite.
  std::vector<Grid> fields;
  for (int f = 0; f < 3; ++f) {
    Grid g(8, 8);
    for (int r = 0; r < 8; ++r) {
      for (int c = 0; c < 8; ++c) g(r, c) = std::sin(0.3 * r + f) + std::cos(0.25 * c);
    }
    fields.push_back(g);
  }
  const FitResult r = Fit(fields);
  GridLikelihood lik(fields);
  const double s = lik.scale();
  EXPECT_GE(r.hyper.sigma_n, 0.001 * s * (1 - 1e-9));
  EXPECT_LE(r.hyper.lengthscale, 32.0 * (1 + 1e-9));
  EXPECT_TRUE(std::isfinite(r.log_likelihood));
}

}  // namespace
}  // namespace deepig::gp

namespace deepig::gp {
namespace {

TEST(ComplementTest, MatchesDenseConditioning) {
  const int rows = 5, cols = 6, n = 30;
  const Hyper h{1.7, 1.2, 0.15};
  GridKernel k(rows, cols, h);
  const Eigen::MatrixXd kn = k.Dense(h.sigma_n * h.sigma_n);
  auto q = NoisyPrecision(rows, cols, h);
  EXPECT_LT((*q * kn - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-9);
  ComplementVariance cv(q, rows, cols, h);
  Rng rng(8);
  std::vector<bool> measured(n, false);
  for (int step = 0; step < 25; ++step) {
    for (int y = 0; y < n; ++y) {
      std::vector<int> abar;
      for (int v = 0; v < n; ++v) {
        if (!measured[v] && v != y) abar.push_back(v);
      }
      double want = kn(y, y);
      if (!abar.empty()) {
        const Eigen::Index a = static_cast<Eigen::Index>(abar.size());
        Eigen::MatrixXd kaa(a, a);
        Eigen::VectorXd kya(a);
        for (Eigen::Index i = 0; i < a; ++i) {
          kya[i] = kn(y, abar[i]);
          for (Eigen::Index j = 0; j < a; ++j) kaa(i, j) = kn(abar[i], abar[j]);
        }
        want -= kya.dot(kaa.llt().solve(kya));
      }
      EXPECT_NEAR(cv.ConditionalVariance(y), want, 1e-9 * (1 + want))
          << "step " << step << " cell " << y << (measured[y] ? " (measured)" : "");
    }
    const int c = static_cast<int>(rng.UniformInt(0, n - 1));
    cv.Add(c);
    cv.Add(c);  // a repeat is a no-op
    measured[c] = true;
  }
  cv.Reset();
  EXPECT_EQ(cv.num_measured(), 0);
  EXPECT_NEAR(cv.ConditionalVariance(0), 1.0 / (*q)(0, 0), 1e-12);
}

// The documented limits: sizes whose products would overflow or exhaust memory, and
// finite hyperparameters or measurements whose posterior would not stay finite.
TEST(GridGpTest, RefusesSizesAndValuesBeyondItsLimits) {
  const Hyper h{1.0, 1.0, 0.1};
  EXPECT_THROW(GridGp(65536, 65537, h), std::invalid_argument);  // rows*cols overflows int
  EXPECT_THROW(GridGp(257, 256, h), std::invalid_argument);      // > kMaxGpCells
  EXPECT_NO_THROW(GridGp(256, 256, h));
  EXPECT_THROW(GridGp(64, 64, h, 70000), std::length_error);  // capacity x cells
  EXPECT_THROW(GridGp(5, 5, Hyper{1e-200, 1.0, 0.1}), std::invalid_argument);
  EXPECT_THROW(GridGp(5, 5, Hyper{1.0, 1e-300, 0.1}), std::invalid_argument);
  EXPECT_THROW(GridGp(5, 5, Hyper{1.0, 1.0, 1e10}), std::invalid_argument);
  GridGp g(5, 5, h);
  EXPECT_THROW(g.Add(0, 1e300), std::invalid_argument);
  EXPECT_EQ(g.num_measurements(), 0);
  g.Add(0, kMaxMeasurement);
  EXPECT_TRUE(std::isfinite(g.LogMarginalLikelihood()));
  GridGp edge(5, 5, Hyper{kMinLengthscale, kMinSigma, kMinSigma});
  edge.Add(3, 1.0);
  EXPECT_TRUE(std::isfinite(edge.Entropy()));
  for (double m : edge.mean()) EXPECT_TRUE(std::isfinite(m));
}

}  // namespace
}  // namespace deepig::gp
