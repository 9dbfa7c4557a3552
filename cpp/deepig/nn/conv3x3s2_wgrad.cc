// The ELU gradient and the weight gradients of the tiled kernels (conv3x3s2_kernels.h).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <utility>

#include "deepig/nn/conv3x3s2_kernels.h"

namespace deepig::nn::conv3x3s2_detail {

// Pixels per pass of the 32-channel weight-gradient kernel: their dz (9 KiB) and one kernel
// row of their windows (about 18 KiB, neighbours sharing a column) stay in L1 across the
// passes. 72 rather than 48 spreads each pass's tile load and store over more pixels: the
// second layer's weight gradient 3% faster in isolation (min of 3000 calls), 64 - 80 alike.
constexpr int kWgradChunk = 72;

// dL/d(pre-activation) from the ELU's output y and dL/dy: g where y > 0, else g (y + 1)
// (elu' = exp(x) = y + 1 there).
inline VecF EluGrad(VecF y, VecF g) { return y > simd::Zero() ? g : g * (y + 1.0f); }

// For one input channel (the observation), the ELU's gradient and the weight gradient
// in one pass over the pixels (no dz buffer): dz(q) = dout * elu'(out) at q,
// dbias += sum_q dz(q), dwt [tap][1][32] += sum_q window(q) x dz(q). The 9 taps x kG
// vectors of outputs stay in registers, kNV / kG passes (one on AVX-512).
void WeightGradEluTiledIn1(const PaddedConvShape& s, const float* in, const float* out,
                           const float* dout, float* dwt, float* dbias) {
  constexpr int kG = kW == 16 ? 2 : 1;
  const Strides st(s);
  for (int g0 = 0; g0 < kNV; g0 += kG) {
    VecF acc[9][kG], sum[kG];
#pragma GCC unroll 9
    for (int t = 0; t < 9; ++t) {
#pragma GCC unroll 2
      for (int g = 0; g < kG; ++g) acc[t][g] = simd::Load(dwt + t * 32 + (g0 + g) * kW);
    }
#pragma GCC unroll 2
    for (int g = 0; g < kG; ++g) sum[g] = simd::Zero();
    ForEachPixel(s, [&](const Pixel& px) {
      VecF dv[kG];
#pragma GCC unroll 2
      for (int g = 0; g < kG; ++g) {
        const VecF y = simd::Load(out + px.out_off + (g0 + g) * kW);
        const VecF gr = simd::Load(dout + px.out_off + (g0 + g) * kW);
        dv[g] = EluGrad(y, gr);
        sum[g] += dv[g];
      }
#pragma GCC unroll 3
      for (int ky = 0; ky < 3; ++ky) {
        const float* p = in + px.in_off + ky * st.in_row;
#pragma GCC unroll 3
        for (int kx = 0; kx < 3; ++kx) {
          const VecF v = simd::Splat(p[kx]);
#pragma GCC unroll 2
          for (int g = 0; g < kG; ++g) acc[ky * 3 + kx][g] = v * dv[g] + acc[ky * 3 + kx][g];
        }
      }
    });
#pragma GCC unroll 9
    for (int t = 0; t < 9; ++t) {
#pragma GCC unroll 2
      for (int g = 0; g < kG; ++g) simd::Store(dwt + t * 32 + (g0 + g) * kW, acc[t][g]);
    }
#pragma GCC unroll 2
    for (int g = 0; g < kG; ++g) {
      float* b = dbias + (g0 + g) * kW;
      simd::Store(b, simd::Load(b) + sum[g]);
    }
  }
}

// rows [kWgKB][288] (the dwb rows of output channels k0 .. k0 + kWgKB - 1, at one kernel
// row and vector offset) += sum over m pixels of dz(q) x window(q), dz(q) at d[q]: per
// pixel kWgVJ vector loads and kWgKB broadcasts feed kWgKB x kWgVJ FMAs.
void WeightGradPass(int m, const ptrdiff_t* off, const float* in, const float* const* d, int k0,
                    float* rows) {
  if (m <= 0) return;
  VecF acc[kWgKB][kWgVJ];
#pragma GCC unroll 4
  for (int k = 0; k < kWgKB; ++k) {
#pragma GCC unroll 6
    for (int j = 0; j < kWgVJ; ++j) acc[k][j] = simd::Load(rows + k * 288 + j * kW);
  }
  for (int i = 0; i < m; ++i) {
    const float* p = in + off[i];
    const float* g = d[i] + k0;
    VecF v[kWgVJ];
#pragma GCC unroll 6
    for (int j = 0; j < kWgVJ; ++j) v[j] = simd::Load(p + j * kW);
#pragma GCC unroll 4
    for (int k = 0; k < kWgKB; ++k) {
      const VecF gk = simd::Splat(g[k]);
#pragma GCC unroll 6
      for (int j = 0; j < kWgVJ; ++j) acc[k][j] = gk * v[j] + acc[k][j];
    }
  }
#pragma GCC unroll 4
  for (int k = 0; k < kWgKB; ++k) {
#pragma GCC unroll 6
    for (int j = 0; j < kWgVJ; ++j) simd::Store(rows + k * 288 + j * kW, acc[k][j]);
  }
}

// dwb [32 out][tap][32 in] += sum_q dz(q) x window(q) for 32 input channels, in chunks of
// pixels; each chunk runs every (kernel row, vector block, output block) tile over its
// pixels, less those whose kernel row lies on the zero border.
void WeightGradTiledIn32(const PaddedConvShape& s, const float* in, const float* dz, float* dwb) {
  const Strides st(s);
  Pixel chunk[kWgradChunk];
  ptrdiff_t off[kWgradChunk];
  const float* d[kWgradChunk];
  int m = 0;
  auto flush = [&] {
    for (int ky = 0; ky < 3; ++ky) {
      int mk = 0;  // the chunk's pixels whose kernel row ky is not border
      for (int i = 0; i < m; ++i) {
        if (BorderRow(s, chunk[i].y, ky)) continue;
        off[mk] = chunk[i].in_off;
        d[mk++] = dz + chunk[i].q * 32;
      }
      for (int j0 = 0; j0 < kRowV; j0 += kWgVJ) {
        for (int k0 = 0; k0 < 32; k0 += kWgKB) {
          WeightGradPass(mk, off, in + ky * st.in_row + j0 * kW, d, k0,
                         dwb + k0 * 288 + ky * 96 + j0 * kW);
        }
      }
    }
    m = 0;
  };
  // A window whose nine taps hold one vector u (as ForwardIn32 finds them) adds dz(q) x u
  // at every tap: its dz is summed with those of the other windows of that vector, and
  // each sum is multiplied out once at the end. (Windows that read the zero border are
  // taken with the others, as in the forward.)
  KeptVectors kept;
  alignas(64) float kept_dz[KeptVectors::kCapacity][32];
  ForEachPixel(s, [&](const Pixel& px) {
    const float* u = in + px.in_off;
    if (!ReadsBorder(s, px.y, px.x) && UniformWindow32(u, st.in_row)) {
      int e = kept.Find(u);
      if (e < 0) {
        e = kept.Add(u);
        if (e >= 0) std::fill(kept_dz[e], kept_dz[e] + 32, 0.0f);
      }
      if (e >= 0) {
        const float* g = dz + px.q * 32;
#pragma GCC unroll 8
        for (int v = 0; v < kNV; ++v) {
          simd::Store(kept_dz[e] + v * kW,
                      simd::Load(kept_dz[e] + v * kW) + simd::Load(g + v * kW));
        }
        return;
      }
    }
    chunk[m++] = px;
    if (m == kWgradChunk) flush();
  });
  if (m > 0) flush();
  for (int e = 0; e < kept.size; ++e) {
    VecF u[kNV];
#pragma GCC unroll 8
    for (int v = 0; v < kNV; ++v) u[v] = simd::Load(kept.in[e] + v * kW);
    for (int k = 0; k < 32; ++k) {
      const VecF g = simd::Splat(kept_dz[e][k]);
      float* row = dwb + k * 288;
#pragma GCC unroll 9
      for (int t = 0; t < 9; ++t) {
#pragma GCC unroll 8
        for (int v = 0; v < kNV; ++v) {
          float* w = row + t * 32 + v * kW;
          simd::Store(w, g * u[v] + simd::Load(w));
        }
      }
    }
  }
}

// dz [pixels][32] = dout * elu'(out) (elu' = out > 0 ? 1 : out + 1, from the padded
// interiors) and, unless dbias is nullptr, dbias += the sum of dz over pixels, kept in
// registers.
void EluGradTiled(const PaddedConvShape& s, const float* out, const float* dout, float* dz,
                  float* dbias) {
  VecF sum[kNV];
  for (int v = 0; v < kNV; ++v) sum[v] = simd::Zero();
  ForEachPixel(s, [&](const Pixel& px) {
#pragma GCC unroll 8
    for (int v = 0; v < kNV; ++v) {
      const VecF y = simd::Load(out + px.out_off + v * kW);
      const VecF g = simd::Load(dout + px.out_off + v * kW);
      const VecF d = EluGrad(y, g);
      simd::Store(dz + px.q * 32 + v * kW, d);
      sum[v] += d;
    }
  });
  if (dbias == nullptr) return;
  for (int v = 0; v < kNV; ++v) simd::Store(dbias + v * kW, simd::Load(dbias + v * kW) + sum[v]);
}

}  // namespace deepig::nn::conv3x3s2_detail
