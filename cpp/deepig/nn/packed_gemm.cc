#include "deepig/nn/packed_gemm.h"

#include <algorithm>
#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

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

#if defined(__AVX512F__)
// R rows x one 64-column panel (4 vectors) in 4 R accumulators; per inner index 4 panel
// loads and R broadcasts feed 4 R FMAs.
template <int R>
void GemmTile(int k, const float* a, size_t lda, const float* panel, float* out, size_t ldo, int w,
              bool accumulate) {
  __m512 acc[R][4];
#pragma GCC unroll 6
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < 4; ++v) acc[r][v] = _mm512_setzero_ps();
  }
  for (int l = 0; l < k; ++l) {
    const float* row = panel + static_cast<size_t>(l) * kPanel;
    const __m512 b0 = _mm512_loadu_ps(row), b1 = _mm512_loadu_ps(row + 16);
    const __m512 b2 = _mm512_loadu_ps(row + 32), b3 = _mm512_loadu_ps(row + 48);
#pragma GCC unroll 6
    for (int r = 0; r < R; ++r) {
      const __m512 x = _mm512_set1_ps(a[static_cast<size_t>(r) * lda + l]);
      acc[r][0] = _mm512_fmadd_ps(x, b0, acc[r][0]);
      acc[r][1] = _mm512_fmadd_ps(x, b1, acc[r][1]);
      acc[r][2] = _mm512_fmadd_ps(x, b2, acc[r][2]);
      acc[r][3] = _mm512_fmadd_ps(x, b3, acc[r][3]);
    }
  }
#pragma GCC unroll 6
  for (int r = 0; r < R; ++r) {
    float* o = out + static_cast<size_t>(r) * ldo;
    for (int v = 0; v < 4; ++v) {
      const int j = 16 * v;
      if (j >= w) break;
      const __mmask16 mask = w - j >= 16 ? static_cast<__mmask16>(0xFFFF)
                                         : static_cast<__mmask16>((1u << (w - j)) - 1);
      __m512 val = acc[r][v];
      if (accumulate) val = _mm512_add_ps(val, _mm512_maskz_loadu_ps(mask, o + j));
      _mm512_mask_storeu_ps(o + j, mask, val);
    }
  }
}

void GemmAvx512(const PackedShape& s, int m, const float* a, size_t lda, const float* packed,
                float* out, size_t ldo, bool accumulate) {
  constexpr int kMaxRows = 6;
  const int tiles = (m + kMaxRows - 1) / kMaxRows;
  const int rows = (m + tiles - 1) / tiles;  // balanced: 8 rows run as 4 + 4
  for (int p = 0; p < s.panels(); ++p) {
    const int j0 = p * kPanel;
    const int w = std::min(kPanel, s.n - j0);
    const float* panel = packed + static_cast<size_t>(p) * s.k * kPanel;
    for (int i0 = 0; i0 < m; i0 += rows) {
      const int r = std::min(rows, m - i0);
      const float* ai = a + static_cast<size_t>(i0) * lda;
      float* o = out + static_cast<size_t>(i0) * ldo + j0;
      switch (r) {
        case 6:
          GemmTile<6>(s.k, ai, lda, panel, o, ldo, w, accumulate);
          break;
        case 5:
          GemmTile<5>(s.k, ai, lda, panel, o, ldo, w, accumulate);
          break;
        case 4:
          GemmTile<4>(s.k, ai, lda, panel, o, ldo, w, accumulate);
          break;
        case 3:
          GemmTile<3>(s.k, ai, lda, panel, o, ldo, w, accumulate);
          break;
        case 2:
          GemmTile<2>(s.k, ai, lda, panel, o, ldo, w, accumulate);
          break;
        default:
          GemmTile<1>(s.k, ai, lda, panel, o, ldo, w, accumulate);
          break;
      }
    }
  }
}
#endif  // __AVX512F__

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
    // B = b^T: blocks of 16 inner indices, so that each of the panel's columns reads one
    // contiguous run of b's row.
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
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<T, float>) {
    GemmAvx512(s, m, a, lda, packed, out, ldo, accumulate);
    return;
  }
#endif
  GemmGeneric(s, m, a, lda, packed, out, ldo, accumulate);
}

template void PackB<float>(const PackedShape&, const float*, size_t, bool, float*);
template void PackB<double>(const PackedShape&, const double*, size_t, bool, double*);
template void PackedGemm<float>(const PackedShape&, int, const float*, size_t, const float*, float*,
                                size_t, bool);
template void PackedGemm<double>(const PackedShape&, int, const double*, size_t, const double*,
                                 double*, size_t, bool);

}  // namespace deepig::nn
