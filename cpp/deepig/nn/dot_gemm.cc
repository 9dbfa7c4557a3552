#include "deepig/nn/dot_gemm.h"

#include <algorithm>
#include <initializer_list>
#include <type_traits>
#include <utility>

#include "deepig/nn/simd.h"

namespace deepig::nn {

namespace {

template <typename T>
void DotGeneric(int m, int n, const DotOperand<T>& first, const DotOperand<T>& second, T* out,
                size_t ldo, bool accumulate) {
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      T s = T(0);
      for (const DotOperand<T>* x : {&first, &second}) {
        const T* a = x->a + static_cast<size_t>(i) * x->lda;
        const T* w = x->w + static_cast<size_t>(j) * x->ldw;
        for (int l = 0; l < x->k; ++l) s += a[l] * w[l];
      }
      T& o = out[static_cast<size_t>(i) * ldo + j];
      o = accumulate ? o + s : s;
    }
  }
}

using simd::VecF;
using simd::VecI;
constexpr int kW = simd::kWidth;
// A tile: two rows of w x kTileRows rows of a, one accumulator vector per pair (kW in all,
// so that the reduction ends in exactly one vector).
constexpr int kTileRows = kW / 2;
constexpr int kAcc = 2 * kTileRows;
constexpr int kLineFloats = 64 / static_cast<int>(sizeof(float));

// The reduction's levels. Before the level of segment size S, each of S vectors holds
// kW / S segments of S partial sums, segment g of vector i belonging to accumulator
// i * kW / S + g. The level pairs vectors 2i and 2i + 1 into vector i, with twice as many
// segments of half the size (2i's segments, then 2i + 1's), each the sum of the
// segment's two halves: after the last level (S = 2) lane L holds accumulator L's sum.
template <int S>
constexpr int LowHalfLane(int lane) {
  const int half = S / 2, segments = kW / S;
  const int seg = lane / half, off = lane % half;
  return (seg < segments ? 0 : kW) + (seg % segments) * S + off;
}

template <int S, size_t... L>
inline VecF ReducePair(VecF p, VecF q, std::index_sequence<L...>) {
#if defined(__clang__)
  const VecF lo = __builtin_shufflevector(p, q, LowHalfLane<S>(static_cast<int>(L))...);
  const VecF hi = __builtin_shufflevector(p, q, (LowHalfLane<S>(static_cast<int>(L)) + S / 2)...);
#else
  const VecF lo = __builtin_shuffle(p, q, VecI{LowHalfLane<S>(static_cast<int>(L))...});
  const VecF hi = __builtin_shuffle(p, q, VecI{(LowHalfLane<S>(static_cast<int>(L)) + S / 2)...});
#endif
  return lo + hi;
}

// v[0 .. S - 1] as described above; returns the vector of the kW sums.
template <int S>
inline VecF Reduce(VecF* v) {
  if constexpr (S == 1) {
    return v[0];
  } else {
#pragma GCC unroll 8
    for (int i = 0; i < S / 2; ++i) {
      v[i] = ReducePair<S>(v[2 * i], v[2 * i + 1], std::make_index_sequence<kW>{});
    }
    return Reduce<S / 2>(v);
  }
}

// acc[jj * kTileRows + r] += the whole vectors of x's dot products of a row r with w row
// jj; the inner indices past the last whole vector go into tail[jj][r].
inline void DotTerm(const DotOperand<float>& x, const float* const (&a)[kTileRows], const float* w0,
                    const float* w1, VecF (&acc)[kAcc], float (&tail)[2][kTileRows]) {
  const int whole = x.k - x.k % kW;
  // The next tile's two weight rows (two rows on), a line at a time.
  const ptrdiff_t ahead = 2 * static_cast<ptrdiff_t>(x.ldw);
  for (int l = 0; l < whole; l += kW) {
    if (l % kLineFloats == 0) {
      __builtin_prefetch(w0 + ahead + l);
      __builtin_prefetch(w1 + ahead + l);
    }
    const VecF b0 = simd::Load(w0 + l);
    const VecF b1 = simd::Load(w1 + l);
#pragma GCC unroll 8
    for (int r = 0; r < kTileRows; ++r) {
      const VecF av = simd::Load(a[r] + l);
      acc[r] = av * b0 + acc[r];
      acc[kTileRows + r] = av * b1 + acc[kTileRows + r];
    }
  }
  for (int l = whole; l < x.k; ++l) {
    for (int r = 0; r < kTileRows; ++r) {
      tail[0][r] += a[r][l] * w0[l];
      tail[1][r] += a[r][l] * w1[l];
    }
  }
}

// Rows i0 .. i0 + rows - 1 of out (rows <= kTileRows) at columns j0 .. j0 + cols - 1
// (cols 1 or 2). Missing rows and columns repeat the last one and are not stored.
void DotTile(const DotOperand<float>& first, const DotOperand<float>& second, int i0, int rows,
             int j0, int cols, float* out, size_t ldo, bool accumulate) {
  VecF acc[kAcc];
#pragma GCC unroll 16
  for (int q = 0; q < kAcc; ++q) acc[q] = simd::Zero();
  float tail[2][kTileRows] = {};
  for (const DotOperand<float>* x : {&first, &second}) {
    if (x->k == 0) continue;
    const float* a[kTileRows];
    for (int r = 0; r < kTileRows; ++r) {
      a[r] = x->a + static_cast<size_t>(i0 + std::min(r, rows - 1)) * x->lda;
    }
    const float* w0 = x->w + static_cast<size_t>(j0) * x->ldw;
    const float* w1 = cols > 1 ? w0 + x->ldw : w0;
    DotTerm(*x, a, w0, w1, acc, tail);
  }
  float sums[kW];
  simd::Store(sums, Reduce<kW>(acc));
  for (int jj = 0; jj < cols; ++jj) {
    for (int r = 0; r < rows; ++r) {
      const float s = sums[jj * kTileRows + r] + tail[jj][r];
      float& o = out[static_cast<size_t>(i0 + r) * ldo + j0 + jj];
      o = accumulate ? o + s : s;
    }
  }
}

void DotTiled(int m, int n, const DotOperand<float>& first, const DotOperand<float>& second,
              float* out, size_t ldo, bool accumulate) {
  // Row tiles inside the weight rows: the two weight rows stay in L1 for all of them.
  for (int j0 = 0; j0 < n; j0 += 2) {
    const int cols = std::min(2, n - j0);
    for (int i0 = 0; i0 < m; i0 += kTileRows) {
      DotTile(first, second, i0, std::min(kTileRows, m - i0), j0, cols, out, ldo, accumulate);
    }
  }
}

}  // namespace

template <typename T>
void DotGemm(int m, int n, const DotOperand<T>& first, const DotOperand<T>& second, T* out,
             size_t ldo, bool accumulate) {
  if (m <= 0 || n <= 0) return;
  if constexpr (std::is_same_v<T, float>) {
    DotTiled(m, n, first, second, out, ldo, accumulate);
  } else {
    DotGeneric(m, n, first, second, out, ldo, accumulate);
  }
}

template void DotGemm<float>(int, int, const DotOperand<float>&, const DotOperand<float>&, float*,
                             size_t, bool);
template void DotGemm<double>(int, int, const DotOperand<double>&, const DotOperand<double>&,
                              double*, size_t, bool);

}  // namespace deepig::nn
