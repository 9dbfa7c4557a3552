#include "deepig/nn/packed_gemm.h"

#include <algorithm>
#include <array>
#include <type_traits>
#include <utility>

#include "deepig/nn/row_gemm.h"
#include "deepig/nn/simd.h"

namespace deepig::nn {

namespace {

template <typename T>
void GemmGeneric(const PackedShape& s, int m, const T* a, size_t lda, const T* packed, T* out,
                 size_t ldo, bool accumulate) {
  T acc[kPanel];
  for (int p = 0; p < s.panels(); ++p) {
    const int j0 = p * kPanel;
    const int w = std::min(kPanel, s.n - j0);
    const T* panel = packed + static_cast<size_t>(p) * s.k * kPanel;
    for (int i = 0; i < m; ++i) {
      std::fill(acc, acc + kPanel, T(0));
      const T* ai = a + static_cast<size_t>(i) * lda;
      for (int l = 0; l < s.k; ++l) {
        const T x = ai[l];
        const T* row = panel + static_cast<size_t>(l) * kPanel;
        for (int j = 0; j < kPanel; ++j) acc[j] += x * row[j];
      }
      T* o = out + static_cast<size_t>(i) * ldo + j0;
      if (accumulate) {
        for (int j = 0; j < w; ++j) o[j] += acc[j];
      } else {
        std::copy(acc, acc + w, o);
      }
    }
  }
}

// Register tiles (simd.h): R rows x one panel (kCV vectors), kCV weight loads and R
// broadcasts feeding R kCV FMAs per inner index.
using simd::VecF;
constexpr int kW = simd::kWidth;
constexpr int kCV = kPanel / kW;  // vectors per panel row
static_assert(kCV == 2, "a panel is two vectors wide");
constexpr int kMaxRows = kW == 16 ? 12 : 6;  // R kCV accumulators + kCV weights + 1 broadcast
// Panel rows the tile prefetches ahead: about 3 KiB.
constexpr int kPrefetchRows = 3072 / static_cast<int>(kPanel * sizeof(float));
constexpr int kLineFloats = 64 / static_cast<int>(sizeof(float));

template <int R>
void GemmTile(int k, const float* a, size_t lda, const float* panel, float* out, size_t ldo, int w,
              bool accumulate) {
  VecF acc[R][kCV];
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 2
    for (int v = 0; v < kCV; ++v) acc[r][v] = simd::Zero();
  }
  for (int l = 0; l < k; ++l) {
    const float* row = panel + static_cast<size_t>(l) * kPanel;
    // Near the panel's end this touches the next panel or nothing: prefetches do not fault.
#pragma GCC unroll 2
    for (int q = 0; q < kPanel; q += kLineFloats) {
      __builtin_prefetch(row + kPrefetchRows * kPanel + q);
    }
    VecF b[kCV];
#pragma GCC unroll 2
    for (int v = 0; v < kCV; ++v) b[v] = simd::Load(row + v * kW);
    simd::BroadcastFma(a + l, lda, b, acc);
  }
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
    float* o = out + static_cast<size_t>(r) * ldo;
    if (w >= kPanel) {
#pragma GCC unroll 2
      for (int v = 0; v < kCV; ++v) {
        const VecF val = accumulate ? simd::Load(o + v * kW) + acc[r][v] : acc[r][v];
        simd::Store(o + v * kW, val);
      }
    } else {  // a partial last panel: only w columns exist
      float tmp[kPanel];
      for (int v = 0; v < kCV; ++v) simd::Store(tmp + v * kW, acc[r][v]);
      for (int j = 0; j < w; ++j) o[j] = accumulate ? o[j] + tmp[j] : tmp[j];
    }
  }
}

template <int... R>
constexpr std::array<void (*)(int, const float*, size_t, const float*, float*, size_t, int, bool),
                     sizeof...(R)>
GemmTiles(std::integer_sequence<int, R...>) {
  return {&GemmTile<R + 1>...};
}

void GemmTiled(const PackedShape& s, int m, const float* a, size_t lda, const float* packed,
               float* out, size_t ldo, bool accumulate) {
  static constexpr auto kTiles = GemmTiles(std::make_integer_sequence<int, kMaxRows>{});
  const int tiles = (m + kMaxRows - 1) / kMaxRows;
  const int rows = (m + tiles - 1) / tiles;  // balanced: 16 rows run as 8 + 8
  for (int p = 0; p < s.panels(); ++p) {
    const float* panel = packed + static_cast<size_t>(p) * s.k * kPanel;
    const int j0 = p * kPanel;
    const int w = std::min(kPanel, s.n - j0);
    for (int i0 = 0; i0 < m; i0 += rows) {
      const int r = std::min(rows, m - i0);
      kTiles[static_cast<size_t>(r - 1)](s.k, a + static_cast<size_t>(i0) * lda, lda, panel,
                                         out + static_cast<size_t>(i0) * ldo + j0, ldo, w,
                                         accumulate);
    }
  }
}

}  // namespace

template <typename T>
void PackB(const PackedShape& s, const T* b, size_t ldb, bool transpose, T* packed) {
  for (int p = 0; p < s.panels(); ++p) {
    T* panel = packed + static_cast<size_t>(p) * s.k * kPanel;
    const int j0 = p * kPanel;
    const int w = std::min(kPanel, s.n - j0);
    if (!transpose) {
      for (int l = 0; l < s.k; ++l) {
        T* row = panel + static_cast<size_t>(l) * kPanel;
        const T* src = b + static_cast<size_t>(l) * ldb + j0;
        std::copy(src, src + w, row);
        std::fill(row + w, row + kPanel, T(0));
      }
      continue;
    }
    // B = b^T. A full panel is b's kPanel rows from j0 transposed (TransposeMatrix: whole
    // blocks by the in-register transpose for float).
    if (w == kPanel) {
      TransposeMatrix(kPanel, s.k, b + static_cast<size_t>(j0) * ldb, ldb, panel,
                      static_cast<size_t>(kPanel));
      continue;
    }
    // A partial last panel: blocks of 16 inner indices, so that each of the panel's
    // columns reads one contiguous run of b's row, and zeros past its w columns.
    constexpr int kBlock = 16;
    for (int l0 = 0; l0 < s.k; l0 += kBlock) {
      const int l1 = std::min(s.k, l0 + kBlock);
      for (int jj = 0; jj < kPanel; ++jj) {
        if (jj >= w) {
          for (int l = l0; l < l1; ++l) panel[static_cast<size_t>(l) * kPanel + jj] = T(0);
          continue;
        }
        const T* src = b + static_cast<size_t>(j0 + jj) * ldb;
        for (int l = l0; l < l1; ++l) panel[static_cast<size_t>(l) * kPanel + jj] = src[l];
      }
    }
  }
}

template <typename T>
void PackedGemm(const PackedShape& s, int m, const T* a, size_t lda, const T* packed, T* out,
                size_t ldo, bool accumulate) {
  if (m <= 0 || s.n <= 0) return;
  if constexpr (std::is_same_v<T, float>) {
    GemmTiled(s, m, a, lda, packed, out, ldo, accumulate);
    return;
  }
  GemmGeneric(s, m, a, lda, packed, out, ldo, accumulate);
}

template void PackB<float>(const PackedShape&, const float*, size_t, bool, float*);
template void PackB<double>(const PackedShape&, const double*, size_t, bool, double*);
template void PackedGemm<float>(const PackedShape&, int, const float*, size_t, const float*, float*,
                                size_t, bool);
template void PackedGemm<double>(const PackedShape&, int, const double*, size_t, const double*,
                                 double*, size_t, bool);

}  // namespace deepig::nn
