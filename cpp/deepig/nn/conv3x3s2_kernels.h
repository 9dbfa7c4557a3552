// The pieces the conv3x3s2 kernels share (internal to nn/conv3x3s2*.cc; docs/architecture.md,
// "How to add a kernel variant"): the padded layout's strides and pixel walk, the plain
// loops (the reference every variant is tested against, and the path for double and
// other channel counts), the register tiles and their tables, the gather tiles, and the
// variants' entry points, each defined in its own file:
//   conv3x3s2_uniform1.cc   forward, one input channel, uniform windows computed once
//   conv3x3s2_uniform32.cc  forward, 32 input channels, the same reuse
//   conv3x3s2_wgrad.cc      the ELU's gradient and the weight gradients (one / 32 inputs)
//   conv3x3s2_dgrad.cc      the data gradient (32 inputs)
//   conv3x3s2_gemm.cc       every other channel count: windows copied into blocks, RowGemm
// conv3x3s2.cc picks among them (Conv3x3S2EluForward, ..., and the named variants of
// ConvForwardVariant for tests and benchmarks).
#ifndef DEEPIG_NN_CONV3X3S2_KERNELS_H_
#define DEEPIG_NN_CONV3X3S2_KERNELS_H_

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <type_traits>
#include <utility>

#include "deepig/nn/conv3x3s2.h"
#include "deepig/nn/layers.h"
#include "deepig/nn/simd.h"

namespace deepig::nn::conv3x3s2_detail {

// Strides (in elements) of one padded image and one padded row.
struct Strides {
  ptrdiff_t in_row, in_img, out_row, out_img;
  explicit Strides(const PaddedConvShape& s)
      : in_row(static_cast<ptrdiff_t>(s.in_w + 2) * s.in_ch),
        in_img(in_row * (s.in_h + 2)),
        out_row(static_cast<ptrdiff_t>(s.out_w() + 2) * s.out_ch),
        out_img(out_row * (s.out_h() + 2)) {}
};

// Whether kernel row ky of output row y reads a row of the zero border (padded row 0, or
// in_h + 1 for odd in_h): its products are zero, and the tiled kernels skip them.
inline bool BorderRow(const PaddedConvShape& s, int y, int ky) {
  const int r = 2 * y + ky;
  return r == 0 || r == s.in_h + 1;
}

// Whether kernel column kx of output column x reads the zero border column.
inline bool BorderCol(const PaddedConvShape& s, int x, int kx) {
  const int c = 2 * x + kx;
  return c == 0 || c == s.in_w + 1;
}

// An output pixel: its index q over (b, y, x), its row and column, and the offsets of its
// window's top-left input element and of its output element.
struct Pixel {
  size_t q;
  int y, x;
  ptrdiff_t in_off, out_off;
};

// Visits every output pixel in order (the one place that lays pixels out in the padded
// buffers).
template <typename F>
void ForEachPixel(const PaddedConvShape& s, F&& f) {
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  size_t q = 0;
  for (int b = 0; b < s.batch; ++b) {
    for (int y = 0; y < oh; ++y) {
      for (int x = 0; x < ow; ++x, ++q) {
        f(Pixel{q, y, x, b * st.in_img + 2 * y * st.in_row + 2 * x * s.in_ch,
                b * st.out_img + (y + 1) * st.out_row + (x + 1) * s.out_ch});
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Plain loops (any type, any channel counts).
template <typename T>
void ForwardGeneric(const PaddedConvShape& s, const T* in, const T* wf, const T* bias, T* out) {
  const Strides st(s);
  const int ci = s.in_ch, co = s.out_ch;
  ForEachPixel(s, [&](const Pixel& px) {
    T* o = out + px.out_off;
    std::copy(bias, bias + co, o);
    for (int ky = 0; ky < 3; ++ky) {
      for (int kx = 0; kx < 3; ++kx) {
        const T* src = in + px.in_off + ky * st.in_row + kx * ci;
        const T* w = wf + static_cast<ptrdiff_t>(ky * 3 + kx) * ci * co;
        for (int c = 0; c < ci; ++c) {
          const T a = src[c];
          const T* wr = w + static_cast<ptrdiff_t>(c) * co;
          for (int k = 0; k < co; ++k) o[k] += a * wr[k];
        }
      }
    }
    EluForward(static_cast<size_t>(co), o, o);
  });
}

// dwt [tap][in][out] += sum over pixels of window(q) x dz(q).
template <typename T>
void WeightGradGeneric(const PaddedConvShape& s, const T* in, const T* dz, T* dwt) {
  const Strides st(s);
  const int ci = s.in_ch, co = s.out_ch;
  ForEachPixel(s, [&](const Pixel& px) {
    const T* d = dz + px.q * co;
    for (int ky = 0; ky < 3; ++ky) {
      for (int kx = 0; kx < 3; ++kx) {
        const T* src = in + px.in_off + ky * st.in_row + kx * ci;
        T* row = dwt + static_cast<ptrdiff_t>(ky * 3 + kx) * ci * co;
        for (int c = 0; c < ci; ++c) {
          const T a = src[c];
          T* r = row + static_cast<ptrdiff_t>(c) * co;
          for (int k = 0; k < co; ++k) r[k] += a * d[k];
        }
      }
    }
  });
}

// din = sum over pixels q of backward_w^T dz(q) on q's window (din zeroed first, as
// DataGradTiled overwrites).
template <typename T>
void DataGradGeneric(const PaddedConvShape& s, const T* dz, const T* wb, T* din) {
  const Strides st(s);
  const int ci = s.in_ch, co = s.out_ch;
  std::fill(din, din + s.in_size(), T(0));
  ForEachPixel(s, [&](const Pixel& px) {
    const T* d = dz + px.q * co;
    for (int k = 0; k < co; ++k) {
      const T g = d[k];
      const T* w = wb + static_cast<ptrdiff_t>(k) * 9 * ci;
      for (int ky = 0; ky < 3; ++ky) {
        for (int kx = 0; kx < 3; ++kx) {
          T* dst = din + px.in_off + ky * st.in_row + kx * ci;
          const T* wt = w + (ky * 3 + kx) * ci;
          for (int c = 0; c < ci; ++c) dst[c] += g * wt[c];
        }
      }
    }
  });
}

// ---------------------------------------------------------------------------------------
// Register tiles for float with 32 output channels (simd.h: kNV vectors of kW floats per
// pixel's channels), sized to the target's vector registers.
using simd::VecF;
constexpr int kW = simd::kWidth;
constexpr int kNV = 32 / kW;
// Pixels per forward tile: kNV accumulators each, plus kNV weights and one broadcast.
constexpr int kMaxTile = std::max(1, std::min(12, (simd::kRegisters - kNV - 1) / kNV));

using FwdTileFn = void (*)(const float* in, ptrdiff_t in_row, const float* wf, const float* bias,
                           float* out, ptrdiff_t out_row, int ky0, int ky1, bool left, bool right);

// One kernel tap of a tile: acc[ry * RX + rx] += w^T window tap for the tile's columns
// X0 <= rx < X1 (the others read the zero border at this tap).
template <int CIN, int RY, int RX, int X0, int X1>
inline void FwdTap(const float* p, ptrdiff_t in_row, const float* w, VecF (&acc)[RY * RX][kNV]) {
  for (int c = 0; c < CIN; ++c) {
    VecF wv[kNV];
#pragma GCC unroll 8
    for (int v = 0; v < kNV; ++v) wv[v] = simd::Load(w + c * 32 + v * kW);
#pragma GCC unroll 3
    for (int ry = 0; ry < RY; ++ry) {
      const float* pr = p + 2 * ry * in_row + c;
#pragma GCC unroll 12
      for (int rx = X0; rx < X1; ++rx) {
        const VecF x = simd::Splat(pr[2 * rx * CIN]);
#pragma GCC unroll 8
        for (int v = 0; v < kNV; ++v) acc[ry * RX + rx][v] = x * wv[v] + acc[ry * RX + rx][v];
      }
    }
  }
}

// A tile of RY x RX output pixels (ELU applied before the store); `in` points at the
// window of its top-left pixel, `out` at that pixel's output. Pixel (ry, rx) reads
// in + 2 ry in_row + 2 rx CIN. Only kernel rows ky0 .. ky1 - 1 are summed (the others
// read the zero border); with `left`, the first column's kernel column 0 is left out, and
// with `right` the last column's kernel column 2 (they read the border column).
template <int CIN, int RY, int RX>
void FwdTile(const float* in, ptrdiff_t in_row, const float* wf, const float* bias, float* out,
             ptrdiff_t out_row, int ky0, int ky1, bool left, bool right) {
  constexpr int kR = RY * RX;
  VecF acc[kR][kNV];
#pragma GCC unroll 12
  for (int r = 0; r < kR; ++r) {
#pragma GCC unroll 8
    for (int v = 0; v < kNV; ++v) acc[r][v] = simd::Load(bias + v * kW);
  }
  for (int ky = ky0; ky < ky1; ++ky) {
    const float* w = wf + ky * 3 * CIN * 32;
    const float* p = in + ky * in_row;
    if (left) {
      FwdTap<CIN, RY, RX, 1, RX>(p, in_row, w, acc);
    } else {
      FwdTap<CIN, RY, RX, 0, RX>(p, in_row, w, acc);
    }
    FwdTap<CIN, RY, RX, 0, RX>(p + CIN, in_row, w + CIN * 32, acc);
    if (right) {
      FwdTap<CIN, RY, RX, 0, RX - 1>(p + 2 * CIN, in_row, w + 2 * CIN * 32, acc);
    } else {
      FwdTap<CIN, RY, RX, 0, RX>(p + 2 * CIN, in_row, w + 2 * CIN * 32, acc);
    }
  }
#pragma GCC unroll 3
  for (int ry = 0; ry < RY; ++ry) {
    float* o = out + ry * out_row;
#pragma GCC unroll 12
    for (int rx = 0; rx < RX; ++rx) {
#pragma GCC unroll 8
      for (int v = 0; v < kNV; ++v) {
        simd::Store(o + rx * 32 + v * kW, simd::Elu(acc[ry * RX + rx][v]));
      }
    }
  }
}

template <int CIN, int RY, int RX>
constexpr FwdTileFn FwdEntry() {
  if constexpr (RY * RX <= kMaxTile) {
    return &FwdTile<CIN, RY, RX>;
  } else {
    return nullptr;
  }
}

template <int CIN, int RY, int... RX>
constexpr std::array<FwdTileFn, kMaxTile> FwdRow(std::integer_sequence<int, RX...>) {
  return {FwdEntry<CIN, RY, RX + 1>()...};
}

// kFwdTiles<CIN>[ry - 1][rx - 1] for ry <= 3, rx <= kMaxTile, ry * rx <= kMaxTile.
template <int CIN>
constexpr std::array<std::array<FwdTileFn, kMaxTile>, 3> kFwdTiles = {
    FwdRow<CIN, 1>(std::make_integer_sequence<int, kMaxTile>{}),
    FwdRow<CIN, 2>(std::make_integer_sequence<int, kMaxTile>{}),
    FwdRow<CIN, 3>(std::make_integer_sequence<int, kMaxTile>{})};

template <int CIN>
void ForwardTiled(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                  float* out) {
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  int ry = 1, rx = ow;
  if (ow <= kMaxTile) {
    ry = std::max(1, std::min({3, kMaxTile / ow, oh}));
  } else {
    const int tiles = (ow + kMaxTile - 1) / kMaxTile;
    rx = (ow + tiles - 1) / tiles;
  }
  // Output rows whose window reaches the border row above or below get tiles of their own,
  // one row high, that skip that kernel row.
  const bool top = BorderRow(s, 0, 0), bottom = BorderRow(s, oh - 1, 2);
  // Likewise the first and last output columns (kernel column 0 of the first always reads
  // the border, column 2 of the last where the input width is odd): their tiles leave out
  // the kernel column (for one input channel the saving is too small to be worth a
  // branch, and the first layer's tiles sum all nine taps).
  const bool left = CIN > 1 && BorderCol(s, 0, 0), right = CIN > 1 && BorderCol(s, ow - 1, 2);
  for (int b = 0; b < s.batch; ++b) {
    for (int y0 = 0; y0 < oh;) {
      int ty = std::min(ry, oh - y0);
      const bool first = top && y0 == 0;
      if (first) ty = 1;
      if (bottom && y0 + ty == oh && ty > 1) --ty;  // the last row alone
      const bool last = bottom && y0 + ty == oh;
      const int ky0 = first ? 1 : 0, ky1 = last ? 2 : 3;
      for (int x0 = 0; x0 < ow; x0 += rx) {
        const int tx = std::min(rx, ow - x0);
        const float* src = in + b * st.in_img + 2 * y0 * st.in_row + 2 * x0 * CIN;
        float* dst = out + b * st.out_img + (y0 + 1) * st.out_row + (x0 + 1) * 32;
        kFwdTiles<CIN>[static_cast<size_t>(ty - 1)][static_cast<size_t>(tx - 1)](
            src, st.in_row, wf, bias, dst, st.out_row, ky0, ky1, x0 == 0 && left,
            x0 + tx == ow && right);
      }
      y0 += ty;
    }
  }
}

// ---------------------------------------------------------------------------------------
// One input channel (the observation): most windows are uniform. The observation is a
// picture of the grid's cells, each cell a few pixels of one grey, so that most 3 x 3
// windows see a single value (72-88% of them over episodes of a random walk on boxes,
// 2-4 distinct values per picture). Such a window's output depends on that value only, so
// it is computed once per value (and set of kernel rows) and copied; the other windows are
// computed in gather tiles. Every pixel's sum is the one FwdTile<1, ...> forms (the bias,
// then the taps of kernel rows ky0 .. ky1 - 1 in order, each one multiply-add per vector,
// then the ELU), so the result is the same bit for bit as computing every window.

// Runs of at least this many windows to compute that lie side by side in a row take the
// contiguous tiles of ForwardTiled (the same per-pixel sums): they are as fast as the
// gather tiles' or faster, and need no list.
constexpr int kMinRun = 8;

// The len windows of a row from the one at `in` (output at `out`) on tiles of at most
// kMaxTile; left and right as FwdTile's, for the run's first and last window.
template <int CIN>
void RunTiles(int len, const float* in, ptrdiff_t in_row, const float* wf, const float* bias,
              float* out, ptrdiff_t out_row, int ky0, int ky1, bool left, bool right) {
  const int tiles = (len + kMaxTile - 1) / kMaxTile, rx = (len + tiles - 1) / tiles;
  for (int x0 = 0; x0 < len; x0 += rx) {
    const int tx = std::min(rx, len - x0);
    kFwdTiles<CIN>[0][static_cast<size_t>(tx - 1)](in + 2 * x0 * CIN, in_row, wf, bias,
                                                   out + x0 * 32, out_row, ky0, ky1,
                                                   left && x0 == 0, right && x0 + tx == len);
  }
}

// P windows of CIN input channels at arbitrary places (win[r] points at window r's
// top-left input, dst[r] at its output) that all leave out kernel column 0 (LEFT) or 2
// (RIGHT) or neither, and the kernel rows outside ky0 .. ky1 - 1: per pixel, the sum
// FwdTile<CIN, ...> forms (the bias, then the taps in order, each input channel's one
// multiply-add per vector, then the ELU), so the same bits.
template <int CIN, int P, bool LEFT, bool RIGHT>
void FwdGather(const float* const* win, float* const* dst, ptrdiff_t in_row, const float* wf,
               const float* bias, int ky0, int ky1) {
  VecF acc[P][kNV];
#pragma GCC unroll 12
  for (int r = 0; r < P; ++r) {
#pragma GCC unroll 8
    for (int v = 0; v < kNV; ++v) acc[r][v] = simd::Load(bias + v * kW);
  }
  const float* base[P];
#pragma GCC unroll 12
  for (int r = 0; r < P; ++r) base[r] = win[r];
  for (int ky = ky0; ky < ky1; ++ky) {
#pragma GCC unroll 3
    for (int kx = LEFT ? 1 : 0; kx < (RIGHT ? 2 : 3); ++kx) {
      const float* w = wf + (ky * 3 + kx) * CIN * 32;
      const ptrdiff_t off = ky * in_row + kx * CIN;
      for (int c = 0; c < CIN; ++c) {
        VecF wv[kNV];
#pragma GCC unroll 8
        for (int v = 0; v < kNV; ++v) wv[v] = simd::Load(w + c * 32 + v * kW);
#pragma GCC unroll 12
        for (int r = 0; r < P; ++r) {
          const VecF x = simd::Splat(base[r][off + c]);
#pragma GCC unroll 8
          for (int v = 0; v < kNV; ++v) acc[r][v] = x * wv[v] + acc[r][v];
        }
      }
    }
  }
#pragma GCC unroll 12
  for (int r = 0; r < P; ++r) {
#pragma GCC unroll 8
    for (int v = 0; v < kNV; ++v) simd::Store(dst[r] + v * kW, simd::Elu(acc[r][v]));
  }
}

using FwdGatherFn = void (*)(const float* const*, float* const*, ptrdiff_t, const float*,
                             const float*, int, int);

template <int CIN, bool LEFT, bool RIGHT, int... P>
constexpr std::array<FwdGatherFn, sizeof...(P)> GatherTable(std::integer_sequence<int, P...>) {
  return {&FwdGather<CIN, P + 1, LEFT, RIGHT>...};
}
// kFwdGather[n - 1] computes n windows of one input channel, n <= kMaxTile.
constexpr std::array<FwdGatherFn, kMaxTile> kFwdGather =
    GatherTable<1, false, false>(std::make_integer_sequence<int, kMaxTile>{});

inline uint32_t Bits(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof(b));
  return b;
}

// ---------------------------------------------------------------------------------------
// 32 input channels: the windows of the first layer's output that lie inside one uniform
// region of the observation see one vector of 32 values at all nine taps (about half of
// the second layer's windows over a random walk's episodes, a fifth of the third's).
// As for one channel, such a window is computed once per vector and copied, the others in
// gather tiles (FwdGather<32, ...>: FwdTile's per-pixel sums, the same bits). Windows that
// read the zero border are never taken as uniform; they are gathered by their border
// (which kernel rows and columns they leave out), so that their sums are FwdTile's too.

// kFwdGather32[left + 2 right][n - 1] computes n windows of 32 input channels.
const std::array<std::array<FwdGatherFn, kMaxTile>, 4> kFwdGather32 = {
    GatherTable<32, false, false>(std::make_integer_sequence<int, kMaxTile>{}),
    GatherTable<32, true, false>(std::make_integer_sequence<int, kMaxTile>{}),
    GatherTable<32, false, true>(std::make_integer_sequence<int, kMaxTile>{}),
    GatherTable<32, true, true>(std::make_integer_sequence<int, kMaxTile>{})};

// Whether the 32 floats at a and at b are the same bits.
inline bool SameBits32(const float* a, const float* b) {
  simd::VecI diff{};
#pragma GCC unroll 8
  for (int v = 0; v < kNV; ++v) {
    simd::VecI x, y;
    std::memcpy(&x, a + v * kW, sizeof(x));
    std::memcpy(&y, b + v * kW, sizeof(y));
    diff |= x ^ y;
  }
  return simd::AllZero(diff);
}

// Whether all nine taps of the window at w (row stride in_row) hold the same 32 values
// (tap by tap, so that most other windows are told apart at the first).
inline bool UniformWindow32(const float* w, ptrdiff_t in_row) {
  for (int ky = 0; ky < 3; ++ky) {
    for (int kx = ky == 0 ? 1 : 0; kx < 3; ++kx) {
      if (!SameBits32(w + ky * in_row + kx * 32, w)) return false;
    }
  }
  return true;
}

// Whether the window of output pixel (y, x) reads the zero border (a row or a column of
// it): such windows are never taken as uniform.
inline bool ReadsBorder(const PaddedConvShape& s, int y, int x) {
  return BorderRow(s, y, 0) || BorderRow(s, y, 2) || BorderCol(s, x, 0) || BorderCol(s, x, 2);
}

// The 32-vectors of the uniform windows met so far in one call (each a pointer to a
// window's first tap), the newest searched first.
struct KeptVectors {
  // Distinct 32-vectors kept: one per uniform region of the observation that the first
  // layer saw (2-4 grays, so 16 leaves room); when all are taken a uniform window is
  // computed as any other (the same bits), so the size bounds only the reuse. 16 vectors
  // of 32 floats stay in L1 with the gather tiles' data.
  static constexpr int kCapacity = 16;
  int size = 0;
  const float* in[kCapacity];

  // The entry holding the bits of the 32 values at w, or -1.
  int Find(const float* w) const {
    for (int i = size - 1; i >= 0; --i) {
      if (SameBits32(in[i], w)) return i;
    }
    return -1;
  }
  // A new entry for w, or -1 when all are taken.
  int Add(const float* w) {
    if (size == kCapacity) return -1;
    in[size] = w;
    return size++;
  }
};

// ---------------------------------------------------------------------------------------
// Tile shapes of the 32-input-channel gradients: one kernel row of a window is 3 taps x
// 32 inputs = kRowV vectors.
constexpr int kRowV = 96 / kW;
constexpr int kWgKB = kW == 16 ? 4 : 2;  // output channels (broadcasts) per weight tile
constexpr int kWgVJ = kW == 16 ? 6 : (kW == 8 ? 4 : 3);  // window vectors per weight tile
constexpr int kDgP = kW == 16 ? 4 : 2;                   // pixels per data tile
constexpr int kDgVJ = kW == 16 ? 6 : 4;                  // window vectors per data tile
static_assert(kRowV % kWgVJ == 0 && kRowV % kDgVJ == 0 && 32 % kWgKB == 0, "tile shapes");

// ---------------------------------------------------------------------------------------
// The variants' entry points (float, 32 output channels).

// Forward with uniform-window reuse, one input channel (conv3x3s2_uniform1.cc).
void ForwardIn1(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                float* out);
// Forward with uniform-window reuse, 32 input channels (conv3x3s2_uniform32.cc).
void ForwardIn32(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                 float* out);
// ELU gradient fused with the weight gradient, one input channel (conv3x3s2_wgrad.cc).
void WeightGradEluTiledIn1(const PaddedConvShape& s, const float* in, const float* out,
                           const float* dout, float* dwt, float* dbias);
// Weight gradient, 32 input channels, uniform windows summed first (conv3x3s2_wgrad.cc).
void WeightGradTiledIn32(const PaddedConvShape& s, const float* in, const float* dz, float* dwb);
// dz = dout * elu'(out), and dbias += its sum unless nullptr (conv3x3s2_wgrad.cc).
void EluGradTiled(const PaddedConvShape& s, const float* out, const float* dout, float* dz,
                  float* dbias);
// Data gradient, 32 input channels (conv3x3s2_dgrad.cc).
void DataGradTiled(const PaddedConvShape& s, const float* dz, const float* wb, float* din);

// The GEMM kernels (conv3x3s2_gemm.cc), for float with up to 2048 input channels (and
// 18432 outputs; GemmTakes): forward with ELU; dwt [tap][in][out] += the weight
// gradient from dz [pixels][out]; din = the data gradient (overwritten, border included).
bool GemmTakes(const PaddedConvShape& s);
void ForwardGemm(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                 float* out);
void WeightGradGemm(const PaddedConvShape& s, const float* in, const float* dz, float* dwt);
void DataGradGemm(const PaddedConvShape& s, const float* dz, const float* wb, float* din);

}  // namespace deepig::nn::conv3x3s2_detail

#endif  // DEEPIG_NN_CONV3X3S2_KERNELS_H_
