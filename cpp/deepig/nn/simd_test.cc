#include "deepig/nn/simd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/layers.h"

namespace deepig::nn {
namespace {

uint32_t Bits(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof(b));
  return b;
}

// Lane by lane: f(vector of xs) against g(x), bit for bit (NaN: any NaN).
template <typename V, typename S>
void ExpectLanes(const std::vector<float>& xs, V f, S g) {
  for (size_t i0 = 0; i0 < xs.size(); i0 += simd::kWidth) {
    float in[simd::kWidth], out[simd::kWidth];
    for (int l = 0; l < simd::kWidth; ++l) in[l] = xs[(i0 + l) % xs.size()];
    simd::Store(out, f(simd::Load(in)));
    for (int l = 0; l < simd::kWidth; ++l) {
      const float want = g(in[l]);
      if (std::isnan(want)) {
        EXPECT_TRUE(std::isnan(out[l])) << "x = " << in[l];
      } else {
        EXPECT_EQ(Bits(out[l]), Bits(want)) << "x = " << in[l] << ": " << out[l] << " vs " << want;
      }
    }
  }
}

std::vector<float> Inputs() {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> xs = {0.0f,    -0.0f, 1.0f,     -1.0f,  -87.0f, -87.5f,  -88.0f, -100.0f,
                           -1e30f,  1e30f, inf,      -inf,   1e-40f, -1e-40f, -17.0f, -0.3465f,
                           0.3465f, -0.5f, -0.6931f, -1e-7f, 3.0f,   -3.0f,   -20.0f, -126.0f};
  Rng rng(7);
  for (int i = 0; i < 4000; ++i) xs.push_back(static_cast<float>(rng.Uniform(-30.0, 5.0)));
  for (int i = 0; i < 1000; ++i) xs.push_back(static_cast<float>(rng.Uniform(-1e-3, 1e-3)));
  return xs;
}

// The kernels' fused ELU is the scalar ELU of layers.cc (the plain-loop path and the
// reference of the conv tests), bit for bit.
TEST(SimdTest, EluIsTheScalarEluBitForBit) {
  ExpectLanes(
      Inputs(), [](simd::VecF v) { return simd::Elu(v); },
      [](float x) {
        float y;
        EluForward<float>(1, &x, &y);
        return y;
      });
  const float nan = std::numeric_limits<float>::quiet_NaN();
  ExpectLanes(
      {nan, -nan}, [](simd::VecF v) { return simd::Elu(v); },
      [](float) { return std::numeric_limits<float>::quiet_NaN(); });
}

// Min and Max are the conditionals a < b ? a : b and a > b ? a : b, NaN and signed zeros
// included.
TEST(SimdTest, MinMaxAreTheConditionals) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> xs = Inputs();
  xs.push_back(nan);
  for (float b : {0.0f, -0.0f, -87.0f, 2.5f, nan}) {
    ExpectLanes(
        xs, [b](simd::VecF v) { return simd::Min(v, simd::Splat(b)); },
        [b](float a) { return a < b ? a : b; });
    ExpectLanes(
        xs, [b](simd::VecF v) { return simd::Max(v, simd::Splat(b)); },
        [b](float a) { return a > b ? a : b; });
  }
}

TEST(SimdTest, Pow2IsExactOnItsRange) {
  std::vector<float> ns;
  for (int n = -126; n <= 0; ++n) ns.push_back(static_cast<float>(n));
  ExpectLanes(
      ns, [](simd::VecF v) { return simd::Pow2(v); },
      [](float n) { return std::ldexp(1.0f, static_cast<int>(n)); });
}

TEST(SimdTest, TransposeTransposesASquareBlock) {
  constexpr int kW = simd::kWidth;
  float in[kW][kW], out[kW][kW];
  for (int r = 0; r < kW; ++r) {
    for (int c = 0; c < kW; ++c) in[r][c] = static_cast<float>(100 * r + c);
  }
  simd::VecF v[kW];
  for (int r = 0; r < kW; ++r) v[r] = simd::Load(in[r]);
  simd::Transpose(v);
  for (int r = 0; r < kW; ++r) simd::Store(out[r], v[r]);
  for (int r = 0; r < kW; ++r) {
    for (int c = 0; c < kW; ++c) EXPECT_EQ(out[r][c], in[c][r]) << r << "," << c;
  }
}

TEST(SimdTest, BitMasksAgreeWithPlainLoops) {
  float a[17], b[17];
  for (int i = 0; i < 17; ++i) a[i] = b[i] = 0.25f * static_cast<float>(i);
  b[3] = -0.0f;  // differs from a[3] = 0.75
  a[0] = 0.0f;
  b[0] = -0.0f;  // +0 against -0: only bit patterns count
  b[5] = 9.0f;
  a[7] = b[7] = std::numeric_limits<float>::quiet_NaN();  // the same NaN bits: equal
  const uint32_t all = simd::SameBitsMask16(a, b, 16);
  uint32_t expected = 0xFFFFu & ~((1u << 0) | (1u << 3) | (1u << 5));
  EXPECT_EQ(all, expected);
  EXPECT_EQ(simd::SameBitsMask16(a, b, 3), expected & 0x7u);
  EXPECT_EQ(simd::SameBitsMask16(a, b, 0), 0u);
  const uint64_t x = 0b1101100111ull | (1ull << 62);
  uint32_t even = 0;
  for (int i = 0; i < 32; ++i) even |= static_cast<uint32_t>((x >> (2 * i)) & 1u) << i;
  EXPECT_EQ(simd::EvenBits(x), even);
  simd::VecI z{};
  EXPECT_TRUE(simd::AllZero(z));
  z[simd::kWidth - 1] = 1 << 30;
  EXPECT_FALSE(simd::AllZero(z));
}

}  // namespace
}  // namespace deepig::nn
