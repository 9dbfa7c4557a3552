#include "deepig/nn/row_gemm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/gradient_check.h"

namespace deepig::nn {
namespace {

// c0 + a b by definition, in double.
std::vector<double> Naive(int m, int n, int k, const std::vector<double>& a, size_t lda,
                          const std::vector<double>& b, size_t ldb, const std::vector<double>& c0,
                          size_t ldc) {
  std::vector<double> out(static_cast<size_t>(m) * n);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      double s = c0.empty() ? 0.0 : c0[static_cast<size_t>(i) * ldc + j];
      for (int l = 0; l < k; ++l) {
        s += a[static_cast<size_t>(i) * lda + l] * b[static_cast<size_t>(l) * ldb + j];
      }
      out[static_cast<size_t>(i) * n + j] = s;
    }
  }
  return out;
}

template <typename T>
void Check(int m, int n, int k, bool accumulate, double tol) {
  Rng rng(static_cast<uint64_t>(m * 100000 + n * 100 + k));
  const size_t lda = static_cast<size_t>(k) + 3, ldb = static_cast<size_t>(n) + 2;
  const size_t ldc = static_cast<size_t>(n) + 5;  // strided rows, padding that must stay put
  const auto a = RandomVector(&rng, static_cast<size_t>(m) * lda);
  const auto b = RandomVector(&rng, static_cast<size_t>(k) * ldb);
  std::vector<double> c0;
  if (accumulate) c0 = RandomVector(&rng, static_cast<size_t>(m) * ldc);
  const auto ref = Naive(m, n, k, a, lda, b, ldb, c0, ldc);
  std::vector<T> at(a.begin(), a.end()), bt(b.begin(), b.end());
  // Overwrite starts from NaN: every entry of the m x n block must be stored, not added to.
  std::vector<T> c(static_cast<size_t>(m) * ldc, std::numeric_limits<T>::quiet_NaN());
  if (accumulate) c.assign(c0.begin(), c0.end());
  for (int i = 0; i < m; ++i) {
    for (size_t j = static_cast<size_t>(n); j < ldc; ++j) c[i * ldc + j] = T(7);
  }
  double sq = 0.25;  // added to
  RowGemm(m, n, k, at.data(), lda, bt.data(), ldb, c.data(), ldc, accumulate, &sq);
  double want_sq = 0.25;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) want_sq += static_cast<double>(c[i * ldc + j]) * c[i * ldc + j];
  }
  ASSERT_NEAR(sq, want_sq, 1e-5 * want_sq) << "m " << m << " n " << n << " k " << k;
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = ref[static_cast<size_t>(i) * n + j];
      // Rounding grows like sqrt(k) and with the result's magnitude.
      ASSERT_NEAR(static_cast<double>(c[i * ldc + j]), r,
                  tol * std::sqrt(static_cast<double>(k) + 1) * (1.0 + std::abs(r)))
          << "m " << m << " n " << n << " k " << k << " acc " << accumulate << " at " << i << ","
          << j;
    }
    for (size_t j = static_cast<size_t>(n); j < ldc; ++j) ASSERT_EQ(c[i * ldc + j], T(7));
  }
}

TEST(RowGemmTest, FloatMatchesTheDefinitionOnEveryTileAndBlockShape) {
  // Rows: every row-tile size and remainders; columns: whole 3-vector blocks, 1- and
  // 2-vector remainders and scalar tails on every build width; inner: empty, one, a
  // block, just past a block (unequal blocks) and several blocks.
  for (int m : {1, 2, 3, 4, 5, 7, 8, 9, 13, 17, 40}) {
    for (int n : {1, 3, 4, 8, 15, 16, 17, 31, 32, 47, 48, 49, 64, 97, 288}) {
      for (int k : {0, 1, 5, 128, 129, 300}) {
        for (bool acc : {false, true}) Check<float>(m, n, k, acc, 1e-6);
      }
    }
  }
}

TEST(RowGemmTest, TheLstmShapes) {
  // dW_ih, dW_hh (= dz^T x) and dfeatures (dz W_ih) of a 20-step rollout of 8 robots.
  Check<float>(1024, 288, 160, true, 1e-6);
  Check<float>(1024, 256, 160, false, 1e-6);
  Check<float>(160, 288, 1024, false, 1e-6);
}

TEST(RowGemmTest, DoubleMatchesTheDefinition) {
  for (int m : {1, 5, 9}) {
    for (int n : {1, 17, 48}) {
      for (int k : {0, 1, 130}) {
        for (bool acc : {false, true}) Check<double>(m, n, k, acc, 1e-14);
      }
    }
  }
}

TEST(RowGemmTest, NothingToDoLeavesEverythingAlone) {
  std::vector<float> c(4, 3.0f);
  const float a[4] = {1, 2, 3, 4}, b[4] = {1, 2, 3, 4};
  RowGemm(0, 2, 2, a, 2, b, 2, c.data(), 2, false);
  RowGemm(2, 0, 2, a, 2, b, 2, c.data(), 2, false);
  for (float v : c) EXPECT_EQ(v, 3.0f);
}

template <typename T>
void CheckTranspose(int rows, int cols) {
  const size_t lds = static_cast<size_t>(cols) + 2, ldd = static_cast<size_t>(rows) + 3;
  std::vector<T> src(static_cast<size_t>(rows) * lds);
  for (size_t i = 0; i < src.size(); ++i) src[i] = static_cast<T>(i);
  std::vector<T> dst(static_cast<size_t>(cols) * ldd, T(-1));
  TransposeMatrix(rows, cols, src.data(), lds, dst.data(), ldd);
  for (int j = 0; j < cols; ++j) {
    for (size_t i = 0; i < ldd; ++i) {
      const T want = i < static_cast<size_t>(rows) ? src[i * lds + j] : T(-1);
      ASSERT_EQ(dst[j * ldd + i], want) << rows << "x" << cols << " at " << i << "," << j;
    }
  }
}

TEST(RowGemmTest, TransposeMovesEveryEntryAndNothingElse) {
  for (int rows : {1, 3, 8, 16, 17, 33, 160}) {
    for (int cols : {1, 5, 16, 31, 48, 1024}) {
      CheckTranspose<float>(rows, cols);
      CheckTranspose<double>(rows, cols);
    }
  }
}

}  // namespace
}  // namespace deepig::nn
