// The float vector the hand-blocked kernels (conv3x3s2.cc, packed_gemm.cc) are written
// in: GCC/Clang vector extensions of the widest width the build targets, 16 floats on
// AVX-512, 8 on AVX/AVX2, 4 otherwise (SSE2), with the number of vector registers the
// kernels' register tiles are sized for. One source serves every x86 build; a*b + c is
// contracted into FMA where the target has it.
#ifndef DEEPIG_NN_SIMD_H_
#define DEEPIG_NN_SIMD_H_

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

// ELU (alpha 1) with expm1 of min(x, 0) as layers.cc's scalar Expm1NonPositive computes it
// (the same range reduction x = n ln2 + r, polynomial and 2^n), lane by lane.
inline VecF Elu(VecF x) {
  const VecF zero = Zero();
  const VecF neg = x < zero ? x : zero;  // a NaN lane gives 0 here and stays NaN in pos
  const VecF pos = x - neg;
  const VecF lo = Splat(-87.0f);
  const VecF z = neg < lo ? lo : neg;
  const VecF shifter = Splat(12582912.0f);  // 1.5 * 2^23: adding it rounds to an integer
  const VecF nf = (z * 1.44269504f + shifter) - shifter;
  const VecF r = (z - nf * 0.693359375f) - nf * -2.12194440e-4f;
  VecF q = 1.0f / 720 + r * (1.0f / 5040);
  q = 1.0f / 120 + r * q;
  q = 1.0f / 24 + r * q;
  q = 1.0f / 6 + r * q;
  q = 0.5f + r * q;
  const VecF p = r + r * r * q;
  const VecI n = __builtin_convertvector(nf, VecI);
  const VecI bits = (n + 127) << 23;  // 2^n, n in [-126, 0]
  VecF s;
  std::memcpy(&s, &bits, sizeof(s));
  return pos + (s * p + (s - 1.0f));
}

}  // namespace deepig::nn::simd

#endif  // DEEPIG_NN_SIMD_H_
