#include "deepig/nn/dot_gemm.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/gradient_check.h"

namespace deepig::nn {
namespace {

// One term's operands in double, with strided rows (lda > k, ldw > k).
struct Term {
  int k = 0;
  size_t lda = 0, ldw = 0;
  std::vector<double> a, w;
};

Term MakeTerm(Rng* rng, int m, int n, int k) {
  Term t;
  t.k = k;
  t.lda = static_cast<size_t>(k) + 3;
  t.ldw = static_cast<size_t>(k) + 1;
  t.a = RandomVector(rng, static_cast<size_t>(m) * t.lda);
  t.w = RandomVector(rng, static_cast<size_t>(n) * t.ldw);
  return t;
}

// The product by definition, in double: sum over both terms of a_i . w_j.
double Definition(const Term& x, const Term& y, int i, int j) {
  double s = 0.0;
  for (const Term* t : {&x, &y}) {
    for (int l = 0; l < t->k; ++l) {
      s += t->a[static_cast<size_t>(i) * t->lda + l] * t->w[static_cast<size_t>(j) * t->ldw + l];
    }
  }
  return s;
}

template <typename T>
void Check(int m, int n, int k1, int k2, double tol) {
  Rng rng(static_cast<uint64_t>(m * 100000 + n * 1000 + k1 * 10 + k2));
  const Term x = MakeTerm(&rng, m, n, k1), y = MakeTerm(&rng, m, n, k2);
  const std::vector<T> xa(x.a.begin(), x.a.end()), xw(x.w.begin(), x.w.end());
  const std::vector<T> ya(y.a.begin(), y.a.end()), yw(y.w.begin(), y.w.end());
  const DotOperand<T> first{xa.data(), x.lda, xw.data(), x.ldw, k1};
  const DotOperand<T> second{ya.data(), y.lda, yw.data(), y.ldw, k2};
  const size_t ldo = static_cast<size_t>(n) + 5;
  // Overwrite: every entry of the m x n block is written, the padding columns are not.
  std::vector<T> out(static_cast<size_t>(m) * ldo, T(7));
  DotGemm(m, n, first, second, out.data(), ldo, /*accumulate=*/false);
  const double bound = tol * std::sqrt(static_cast<double>(k1 + k2));
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = Definition(x, y, i, j);
      // Rounding grows like sqrt(k) and with the result's magnitude.
      ASSERT_NEAR(static_cast<double>(out[i * ldo + j]), r, bound * (1.0 + std::abs(r)))
          << "m " << m << " n " << n << " k " << k1 << "+" << k2 << " at " << i << "," << j;
    }
    for (size_t j = static_cast<size_t>(n); j < ldo; ++j) ASSERT_EQ(out[i * ldo + j], T(7));
  }
  // Accumulate adds the product once more.
  DotGemm(m, n, first, second, out.data(), ldo, /*accumulate=*/true);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      const double r = 2 * Definition(x, y, i, j);
      ASSERT_NEAR(static_cast<double>(out[i * ldo + j]), r, bound * (1.0 + std::abs(r)))
          << "accumulate: m " << m << " n " << n << " at " << i << "," << j;
    }
  }
}

TEST(DotGemmTest, DoubleMatchesTheDefinition) {
  for (int m : {1, 3, 8, 13}) {
    Check<double>(m, 5, 7, 0, 1e-13);
    Check<double>(m, 6, 20, 9, 1e-13);
  }
}

// Float takes the register tiles (simd.h): partial row tiles (every m up to three tiles),
// an odd number of weight rows (the last tile has one column), inner dimensions with and
// without a partial last vector, one term or two; the network's shape last.
TEST(DotGemmTest, FloatMatchesTheDefinition) {
  for (int m = 1; m <= 26; ++m) {
    Check<float>(m, 7, 11, 0, 1e-6);
    Check<float>(m, 6, 32, 16, 1e-6);
    Check<float>(m, 9, 0, 37, 1e-6);
    Check<float>(m, 4, 64, 3, 1e-6);
  }
  Check<float>(8, 1024, 288, 256, 1e-6);   // LSTM gates: x W_ih^T + h W_hh^T
  Check<float>(32, 1024, 288, 256, 1e-6);  // a batch of 32 (Policy.act)
}

// Each output entry is one row of a times one row of w: the pairing of rows and columns
// (the reduction's lane order) shows on an operand whose dot products are all distinct.
TEST(DotGemmTest, EachEntryPairsItsRowAndColumn) {
  constexpr int kM = 11, kN = 5, kK = 48;
  std::vector<float> a(kM * kK, 0.0f), w(kN * kK, 0.0f);
  for (int i = 0; i < kM; ++i) a[static_cast<size_t>(i) * kK + i] = 1.0f;  // a_i = e_i
  for (int j = 0; j < kN; ++j) {
    for (int l = 0; l < kK; ++l)
      w[static_cast<size_t>(j) * kK + l] = static_cast<float>(100 * j + l);
  }
  std::vector<float> out(kM * kN, -1.0f);
  DotGemm<float>(kM, kN, {a.data(), kK, w.data(), kK, kK}, {}, out.data(), kN, false);
  for (int i = 0; i < kM; ++i) {
    for (int j = 0; j < kN; ++j)
      EXPECT_EQ(out[i * kN + j], static_cast<float>(100 * j + i)) << i << "," << j;
  }
}

TEST(DotGemmTest, NothingToDo) {
  std::vector<float> a(4, 1.0f), w(12, 1.0f), out(3, 5.0f);
  DotGemm<float>(0, 3, {a.data(), 4, w.data(), 4, 4}, {}, out.data(), 3, false);
  DotGemm<float>(1, 0, {a.data(), 4, w.data(), 4, 4}, {}, out.data(), 3, false);
  EXPECT_EQ(out[0], 5.0f);
}

}  // namespace
}  // namespace deepig::nn
