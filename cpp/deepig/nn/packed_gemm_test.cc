#include "deepig/nn/packed_gemm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/gradient_check.h"

namespace deepig::nn {
namespace {

// The product by definition, in double.
std::vector<double> Naive(int m, int k, int n, const std::vector<double>& a, size_t lda,
                          const std::vector<double>& b, size_t ldb, bool transpose) {
  std::vector<double> out(static_cast<size_t>(m) * n, 0.0);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      double s = 0.0;
      for (int l = 0; l < k; ++l) {
        const double bij =
            transpose ? b[static_cast<size_t>(j) * ldb + l] : b[static_cast<size_t>(l) * ldb + j];
        s += a[static_cast<size_t>(i) * lda + l] * bij;
      }
      out[static_cast<size_t>(i) * n + j] = s;
    }
  }
  return out;
}

template <typename T>
void Check(int m, int k, int n, bool transpose, double tol) {
  Rng rng(static_cast<uint64_t>(m * 1000 + k * 10 + n));
  const size_t lda = static_cast<size_t>(k) + 3;  // strided rows
  const size_t ldb = transpose ? static_cast<size_t>(k) + 1 : static_cast<size_t>(n) + 2;
  const auto a = RandomVector(&rng, static_cast<size_t>(m) * lda);
  const auto b =
      RandomVector(&rng, (transpose ? static_cast<size_t>(n) : static_cast<size_t>(k)) * ldb);
  const auto ref = Naive(m, k, n, a, lda, b, ldb, transpose);
  std::vector<T> at(a.begin(), a.end()), bt(b.begin(), b.end());
  PackedShape s;
  s.k = k;
  s.n = n;
  std::vector<T> packed(s.size());
  PackB(s, bt.data(), ldb, transpose, packed.data());
  const size_t ldo = static_cast<size_t>(n) + 5;
  // Overwrite: every entry of the m x n block is written, the padding columns are not.
  std::vector<T> out(static_cast<size_t>(m) * ldo, T(7));
  PackedGemm(s, m, at.data(), lda, packed.data(), out.data(), ldo, /*accumulate=*/false);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = ref[static_cast<size_t>(i) * n + j];
      // Rounding grows like sqrt(k) and with the result's magnitude.
      ASSERT_NEAR(static_cast<double>(out[i * ldo + j]), r,
                  tol * std::sqrt(static_cast<double>(k)) * (1.0 + std::abs(r)))
          << "m " << m << " k " << k << " n " << n << " at " << i << "," << j;
    }
    for (size_t j = static_cast<size_t>(n); j < ldo; ++j) ASSERT_EQ(out[i * ldo + j], T(7));
  }
  // Accumulate adds the product once more.
  PackedGemm(s, m, at.data(), lda, packed.data(), out.data(), ldo, /*accumulate=*/true);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = 2 * ref[static_cast<size_t>(i) * n + j];
      ASSERT_NEAR(static_cast<double>(out[i * ldo + j]), r,
                  tol * std::sqrt(static_cast<double>(k)) * (1.0 + std::abs(r)));
    }
  }
}

TEST(PackedGemmTest, DoubleMatchesTheDefinition) {
  for (int m : {1, 2, 5, 8, 13}) {
    Check<double>(m, 7, 3, false, 1e-13);
    Check<double>(m, 20, 64, true, 1e-13);
    Check<double>(m, 9, 130, false, 1e-13);
  }
}

// Float takes the register tiles (simd.h): every row-tile size (1..12 on AVX-512, 1..6
// otherwise, and balanced splits of more rows), full and partial panels, both packings; the
// network's shapes last.
TEST(PackedGemmTest, FloatMatchesTheDefinition) {
  for (int m = 1; m <= 26; ++m) {
    Check<float>(m, 11, 17, false, 1e-6);
    Check<float>(m, 5, 64, true, 1e-6);
    Check<float>(m, 33, 150, true, 1e-6);
  }
  Check<float>(8, 544, 1024, true, 1e-6);    // LSTM forward: [x h] * [W_ih W_hh]^T
  Check<float>(16, 1024, 256, false, 1e-6);  // LSTM backward: dz * W_hh
}

TEST(PackedGemmTest, NothingToDo) {
  PackedShape s;
  s.k = 4;
  s.n = 3;
  std::vector<float> packed(s.size(), 1.0f), a(4, 1.0f), out(3, 5.0f);
  PackedGemm(s, 0, a.data(), 4, packed.data(), out.data(), 3, false);
  EXPECT_EQ(out[0], 5.0f);
}

}  // namespace
}  // namespace deepig::nn
