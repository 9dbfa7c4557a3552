// out [m][n] (+)= a [m][k] * B [k][n] for a few rows m (the robots of one step) against a
// fixed matrix B (a weight matrix, the same for every step of a rollout), with B packed
// once into column panels of kPanel columns, each panel [k][kPanel] contiguous. A step's
// product then streams each panel once for all rows, with no per-call packing (Eigen's
// GEMM repacks its operands on every call, which for the LSTM's 1 MiB weight matrices
// and 8-16 rows costs as much as the arithmetic).
//
// A panel is two of the build's float vectors wide (simd.h: 32 columns on AVX-512, 16 on
// AVX2, 8 on SSE2), so that a tile streams its panel as one contiguous run. For float the
// kernel keeps a tile of up to 12 rows (6 without AVX-512) x one panel in registers and
// prefetches the panel about 3 KiB ahead (the weights live in L2 or L3, and the hardware
// prefetcher alone left the tile waiting on them half of the time); double runs plain
// loops. Nothing is allocated.
#ifndef DEEPIG_NN_PACKED_GEMM_H_
#define DEEPIG_NN_PACKED_GEMM_H_

#include <cstddef>

#include "deepig/nn/simd.h"

namespace deepig::nn {

inline constexpr int kPanel = 2 * simd::kWidth;

struct PackedShape {
  int k = 0;  // rows of B (the inner dimension)
  int n = 0;  // columns of B
  int panels() const { return (n + kPanel - 1) / kPanel; }
  // Elements of the packed buffer (the last panel is zero-padded to kPanel columns).
  size_t size() const { return static_cast<size_t>(panels()) * k * kPanel; }
};

// packed = B, where B[i][j] = b[i * ldb + j] (row-major, ldb >= n) or, with transpose,
// B[i][j] = b[j * ldb + i] (B = b^T for b [n][ldb], ldb >= k: a PyTorch Linear weight
// [out][in] gives B = weight^T, so that out = a * weight^T).
template <typename T>
void PackB(const PackedShape& s, const T* b, size_t ldb, bool transpose, T* packed);

// out[i * ldo + j] (+)= sum_l a[i * lda + l] * B[l][j] for i < m, j < n; accumulate
// chooses += over =.
template <typename T>
void PackedGemm(const PackedShape& s, int m, const T* a, size_t lda, const T* packed, T* out,
                size_t ldo, bool accumulate);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_PACKED_GEMM_H_
