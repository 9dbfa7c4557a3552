// The float vector the hand-blocked kernels (conv3x3s2.cc, packed_gemm.cc) are written
// in: GCC/Clang vector extensions of the widest width the build targets, 16 floats on
// AVX-512, 8 on AVX/AVX2, 4 otherwise (SSE2 on x86, NEON on aarch64, or whatever the
// compiler makes of a 16-byte vector elsewhere), with the number of vector registers the
// kernels' register tiles are sized for. One source serves every build; a*b + c is
// contracted into FMA where the target has it. The x86 intrinsics below are only the
// fast paths of operations that also have a plain vector-extension form
// (docs/architecture.md, "Portability"; make cpp-portable builds and runs the C++ tests
// for aarch64 under qemu).
#ifndef DEEPIG_NN_SIMD_H_
#define DEEPIG_NN_SIMD_H_

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <utility>

namespace deepig::nn::simd {

#if defined(__AVX512F__)
inline constexpr int kWidth = 16;
inline constexpr int kRegisters = 32;
#elif defined(__AVX__)
inline constexpr int kWidth = 8;
inline constexpr int kRegisters = 16;
#elif defined(__aarch64__)
inline constexpr int kWidth = 4;  // NEON: 32 128-bit registers
inline constexpr int kRegisters = 32;
#else
inline constexpr int kWidth = 4;
inline constexpr int kRegisters = 16;
#endif

typedef float VecF __attribute__((vector_size(kWidth * sizeof(float))));
typedef int32_t VecI __attribute__((vector_size(kWidth * sizeof(int32_t))));

inline VecF Load(const float* p) {
  VecF v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
inline void Store(float* p, VecF v) { std::memcpy(p, &v, sizeof(v)); }
// x in every lane (by initialisation: 0 + x would turn -0 into +0, an extra addition).
template <size_t... I>
inline VecF SplatLanes(float x, std::index_sequence<I...>) {
  return VecF{((void)I, x)...};
}
inline VecF Splat(float x) { return SplatLanes(x, std::make_index_sequence<kWidth>{}); }
inline VecF Zero() { return VecF{}; }

// a < b ? a : b and a > b ? a : b lane by lane, as one minps / maxps (GCC will not turn the
// conditional into one by itself). Both return b where either lane is NaN, exactly as the
// conditional does.
inline VecF Min(VecF a, VecF b) {
#if defined(__AVX512F__)
  return _mm512_min_ps(a, b);
#elif defined(__AVX__)
  return _mm256_min_ps(a, b);
#elif defined(__SSE__)
  return _mm_min_ps(a, b);
#else
  return a < b ? a : b;
#endif
}
inline VecF Max(VecF a, VecF b) {
#if defined(__AVX512F__)
  return _mm512_max_ps(a, b);
#elif defined(__AVX__)
  return _mm256_max_ps(a, b);
#elif defined(__SSE__)
  return _mm_max_ps(a, b);
#else
  return a > b ? a : b;
#endif
}

// 2^n for lanes n that hold integers in [-126, 0] (a normal float, exactly): one scalef on
// AVX-512, the exponent bits otherwise.
inline VecF Pow2(VecF n) {
#if defined(__AVX512F__)
  return _mm512_scalef_ps(Splat(1.0f), n);
#else
  const VecI bits = (__builtin_convertvector(n, VecI) + 127) << 23;
  VecF s;
  std::memcpy(&s, &bits, sizeof(s));
  return s;
#endif
}

// Bit i for i < n <= 16: whether the floats a[i] and b[i] hold the same bits (so -0 and
// +0 differ and a NaN matches only itself). Reads a[0..n) and b[0..n) only: one masked
// compare of 16 lanes on AVX-512, a loop otherwise.
inline uint32_t SameBitsMask16(const float* a, const float* b, int n) {
#if defined(__AVX512F__)
  const __mmask16 m = static_cast<__mmask16>(n >= 16 ? 0xFFFF : (1u << n) - 1u);
  return _mm512_mask_cmpeq_epi32_mask(m, _mm512_maskz_loadu_epi32(m, a),
                                      _mm512_maskz_loadu_epi32(m, b));
#else
  uint32_t mask = 0;
  for (int i = 0; i < n; ++i) {
    uint32_t x, y;
    std::memcpy(&x, a + i, sizeof(x));
    std::memcpy(&y, b + i, sizeof(y));
    mask |= static_cast<uint32_t>(x == y) << i;
  }
  return mask;
#endif
}

// The even bits of x packed together: bit i of the result is bit 2i of x (one pext with
// BMI2, a loop otherwise).
inline uint32_t EvenBits(uint64_t x) {
#if defined(__BMI2__)
  return static_cast<uint32_t>(_pext_u64(x, 0x5555555555555555ull));
#else
  uint32_t out = 0;
  for (int i = 0; i < 32; ++i) out |= static_cast<uint32_t>((x >> (2 * i)) & 1u) << i;
  return out;
#endif
}

// Whether every lane of v is zero.
inline bool AllZero(VecI v) {
#if defined(__AVX512F__)
  return _mm512_test_epi32_mask(reinterpret_cast<__m512i>(v), reinterpret_cast<__m512i>(v)) == 0;
#else
  int32_t any = 0;
  for (int i = 0; i < kWidth; ++i) any |= v[i];
  return any == 0;
#endif
}

// One inner index of a register tile's product: acc[r][v] += a[r * lda] * b[v] for r < R,
// v < V (R broadcasts of a column of a against V vectors of a row of b), the step that
// packed_gemm's and row_gemm's tiles repeat along their inner index.
template <int R, int V>
inline void BroadcastFma(const float* a, size_t lda, const VecF (&b)[V], VecF (&acc)[R][V]) {
#pragma GCC unroll 12
  for (int r = 0; r < R; ++r) {
    const VecF x = Splat(a[static_cast<size_t>(r) * lda]);
#pragma GCC unroll 3
    for (int v = 0; v < V; ++v) acc[r][v] = x * b[v] + acc[r][v];
  }
}

// One stage of the in-register transpose: rows a (bit H of its index 0) and b (bit H
// set) swap the lanes whose index has bit H set in a's row for those that have it clear in
// b's (element (r, c) goes to (r ^ H, c ^ H) when the bits differ).
template <int H, size_t... C>
inline void TransposeStage(VecF* a, VecF* b, std::index_sequence<C...>) {
  constexpr int kW = kWidth;
#if defined(__clang__)
  const VecF na = __builtin_shufflevector(*a, *b, ((C & H) ? kW + C - H : C)...);
  const VecF nb = __builtin_shufflevector(*a, *b, ((C & H) ? kW + C : C + H)...);
#else
  const VecF na = __builtin_shuffle(*a, *b, VecI{static_cast<int>((C & H) ? kW + C - H : C)...});
  const VecF nb = __builtin_shuffle(*a, *b, VecI{static_cast<int>((C & H) ? kW + C : C + H)...});
#endif
  *a = na;
  *b = nb;
}

template <int H>
inline void TransposeStages(VecF* v) {
  if constexpr (H < kWidth) {
    for (int r = 0; r < kWidth; ++r) {
      if ((r & H) == 0) TransposeStage<H>(v + r, v + r + H, std::make_index_sequence<kWidth>{});
    }
    TransposeStages<2 * H>(v);
  }
}

// v[r][c] becomes v[c][r] for a square block of kWidth vectors (log2 kWidth stages of
// two-vector shuffles).
inline void Transpose(VecF* v) { TransposeStages<1>(v); }

// ELU (alpha 1), lane by lane as layers.cc's scalar ELU: x where x > 0 (and for +inf and
// NaN), otherwise expm1 of max(x, -87) as its Expm1NonPositive computes it (the same range
// reduction x = n ln2 + r, polynomial and 2^n), so -inf gives -1.
inline VecF Elu(VecF x) {
#if defined(__AVX512F__)
  // Lanes x > 0 are replaced by x below, so z need not be clamped at 0 (scalef takes any
  // exponent); a NaN lane gives -87 here.
  const VecF z = Max(x, Splat(-87.0f));
#else
  const VecF z = Max(Min(x, Zero()), Splat(-87.0f));  // a NaN lane gives 0 here
#endif
  const VecF shifter = Splat(12582912.0f);  // 1.5 * 2^23: adding it rounds to an integer
  const VecF nf = (z * 1.44269504f + shifter) - shifter;
  const VecF r = (z - nf * 0.693359375f) - nf * -2.12194440e-4f;
  VecF q = 1.0f / 720 + r * (1.0f / 5040);
  q = 1.0f / 120 + r * q;
  q = 1.0f / 24 + r * q;
  q = 1.0f / 6 + r * q;
  q = 0.5f + r * q;
  const VecF p = r + r * r * q;
  const VecF s = Pow2(nf);  // nf in [-126, 0] in the lanes that are kept
  const VecF e = s * p + (s - 1.0f);
  return x <= Zero() ? e : x;  // x for x > 0, +inf and NaN
}

}  // namespace deepig::nn::simd

#endif  // DEEPIG_NN_SIMD_H_
