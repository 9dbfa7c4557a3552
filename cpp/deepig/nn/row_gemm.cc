#include "deepig/nn/row_gemm.h"

#include <algorithm>
#include <array>
#include <type_traits>
#include <utility>

#include "deepig/nn/simd.h"

namespace deepig::nn {

namespace {

// Columns [j0, j1) of c by plain loops, each entry summed over l in increasing order.
template <typename T>
void GemmColumns(int m, int j0, int j1, int k, const T* a, size_t lda, const T* b, size_t ldb, T* c,
                 size_t ldc, bool accumulate, double* sum_squares) {
  if (j0 >= j1) return;
  for (int i = 0; i < m; ++i) {
    T* ci = c + static_cast<size_t>(i) * ldc;
    if (!accumulate) std::fill(ci + j0, ci + j1, T(0));
    const T* ai = a + static_cast<size_t>(i) * lda;
    for (int l = 0; l < k; ++l) {
      const T x = ai[l];
      const T* bl = b + static_cast<size_t>(l) * ldb;
      for (int j = j0; j < j1; ++j) ci[j] += x * bl[j];
    }
    if (sum_squares != nullptr) {
      for (int j = j0; j < j1; ++j) *sum_squares += static_cast<double>(ci[j]) * ci[j];
    }
  }
}

using simd::VecF;
constexpr int kW = simd::kWidth;
// The register tile: kRows rows x up to kVecs vectors of accumulators, plus kVecs rows of b
// and one broadcast: 8 x 3 + 4 = 28 of AVX-512's 32 registers, 4 x 3 + 4 = 16 otherwise.
constexpr int kVecs = 3;
constexpr int kRows = simd::kRegisters == 32 ? 8 : 4;
// Inner indices per block: a block of b's rows (kBlockK x kVecs vectors, 36 KiB on
// AVX-512) stays in L1 while every row tile of c passes over it.
constexpr int kBlockK = 192;

// acc = c (load_c) or 0; acc += a [R][k] * b [k][V vectors]; c = acc; with sq, also
// sq += the sum of the squares of what was stored, lane by lane.
template <int R, int V>
void Tile(int k, const float* a, size_t lda, const float* b, size_t ldb, float* c, size_t ldc,
          bool load_c, VecF* sq) {
  VecF acc[R][V];
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 3
    for (int v = 0; v < V; ++v) {
      acc[r][v] = load_c ? simd::Load(c + static_cast<size_t>(r) * ldc + v * kW) : simd::Zero();
    }
  }
  for (int l = 0; l < k; ++l) {
    const float* bl = b + static_cast<size_t>(l) * ldb;
    VecF bv[V];
#pragma GCC unroll 3
    for (int v = 0; v < V; ++v) bv[v] = simd::Load(bl + v * kW);
    simd::BroadcastFma(a + l, lda, bv, acc);
  }
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 3
    for (int v = 0; v < V; ++v) simd::Store(c + static_cast<size_t>(r) * ldc + v * kW, acc[r][v]);
  }
  if (sq != nullptr) {
    VecF s = simd::Zero();
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
#pragma GCC unroll 3
      for (int v = 0; v < V; ++v) s = acc[r][v] * acc[r][v] + s;
    }
    *sq += s;
  }
}

using TileFn = void (*)(int, const float*, size_t, const float*, size_t, float*, size_t, bool,
                        VecF*);

template <int V, int... R>
constexpr std::array<TileFn, sizeof...(R)> RowTiles(std::integer_sequence<int, R...>) {
  return {&Tile<R + 1, V>...};
}

template <int... V>
constexpr std::array<std::array<TileFn, kRows>, sizeof...(V)> Tiles(
    std::integer_sequence<int, V...>) {
  return {RowTiles<V + 1>(std::make_integer_sequence<int, kRows>{})...};
}

void GemmTiled(int m, int n, int k, const float* a, size_t lda, const float* b, size_t ldb,
               float* c, size_t ldc, bool accumulate, double* sum_squares) {
  static constexpr auto kTiles = Tiles(std::make_integer_sequence<int, kVecs>{});
  const int vec_cols = n / kW * kW;
  const int blocks = (k + kBlockK - 1) / kBlockK;
  const int kc = (k + blocks - 1) / blocks;  // balanced: 400 runs as 134 + 133 + 133
  for (int j0 = 0; j0 < vec_cols; j0 += kVecs * kW) {
    const int v = std::min(kVecs, (vec_cols - j0) / kW);
    for (int l0 = 0; l0 < k; l0 += kc) {
      const int kk = std::min(kc, k - l0);
      const bool load_c = accumulate || l0 > 0;
      // The squares of what the last block stores (c's final values), per column block.
      VecF sq = simd::Zero();
      VecF* psq = sum_squares != nullptr && l0 + kk == k ? &sq : nullptr;
      for (int i0 = 0; i0 < m; i0 += kRows) {
        const int r = std::min(kRows, m - i0);
        kTiles[static_cast<size_t>(v - 1)][static_cast<size_t>(r - 1)](
            kk, a + static_cast<size_t>(i0) * lda + l0, lda, b + static_cast<size_t>(l0) * ldb + j0,
            ldb, c + static_cast<size_t>(i0) * ldc + j0, ldc, load_c, psq);
      }
      if (psq != nullptr) {
        for (int q = 0; q < kW; ++q) *sum_squares += static_cast<double>(sq[q]);
      }
    }
  }
  GemmColumns(m, vec_cols, n, k, a, lda, b, ldb, c, ldc, accumulate, sum_squares);
}

}  // namespace

template <typename T>
void RowGemm(int m, int n, int k, const T* a, size_t lda, const T* b, size_t ldb, T* c, size_t ldc,
             bool accumulate, double* sum_squares) {
  if (m <= 0 || n <= 0) return;
  if constexpr (std::is_same_v<T, float>) {
    if (k > 0) {
      GemmTiled(m, n, k, a, lda, b, ldb, c, ldc, accumulate, sum_squares);
      return;
    }
  }
  GemmColumns(m, 0, n, std::max(k, 0), a, lda, b, ldb, c, ldc, accumulate, sum_squares);
}

template <typename T>
void TransposeMatrix(int rows, int cols, const T* src, size_t lds, T* dst, size_t ldd) {
  int i_done = 0, j_done = 0;
  if constexpr (std::is_same_v<T, float>) {
    // Whole kW x kW blocks by the in-register transpose.
    i_done = rows / kW * kW;
    j_done = cols / kW * kW;
    for (int i0 = 0; i0 < i_done; i0 += kW) {
      for (int j0 = 0; j0 < j_done; j0 += kW) {
        VecF v[kW];
        for (int r = 0; r < kW; ++r)
          v[r] = simd::Load(src + static_cast<size_t>(i0 + r) * lds + j0);
        simd::Transpose(v);
        for (int r = 0; r < kW; ++r)
          simd::Store(dst + static_cast<size_t>(j0 + r) * ldd + i0, v[r]);
      }
    }
  }
  // The rest: rows past i_done (every column), then columns past j_done of the block rows.
  for (int i = 0; i < rows; ++i) {
    const int j_start = i < i_done ? j_done : 0;
    for (int j = j_start; j < cols; ++j) {
      dst[static_cast<size_t>(j) * ldd + i] = src[static_cast<size_t>(i) * lds + j];
    }
  }
}

template void RowGemm<float>(int, int, int, const float*, size_t, const float*, size_t, float*,
                             size_t, bool, double*);
template void RowGemm<double>(int, int, int, const double*, size_t, const double*, size_t, double*,
                              size_t, bool, double*);
template void TransposeMatrix<float>(int, int, const float*, size_t, float*, size_t);
template void TransposeMatrix<double>(int, int, const double*, size_t, double*, size_t);

}  // namespace deepig::nn
