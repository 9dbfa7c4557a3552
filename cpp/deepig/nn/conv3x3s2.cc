#include "deepig/nn/conv3x3s2.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <type_traits>
#include <utility>

#include "deepig/nn/layers.h"
#include "deepig/nn/simd.h"

namespace deepig::nn {

namespace {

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

// The outputs of uniform windows met so far in one call: the value's bits, the window's
// kernel rows, and its 32 outputs.
struct UniformOutputs {
  // Distinct (value, kernel rows) pairs kept: a picture has 2-4 grays (x 3 row cases at
  // the borders), so 32 is never reached on the observations; a uniform window met when
  // all are taken is simply computed (the same bits), so the size bounds only the reuse.
  static constexpr int kCapacity = 32;
  int size = 0, last = -1;
  uint32_t bits[kCapacity];
  int rows[kCapacity];  // ky0 * 4 + ky1
  alignas(64) float out[kCapacity][32];

  // The entry of (value bits, kernel rows), or -1.
  int Find(uint32_t b, int r) {
    if (last >= 0 && bits[last] == b && rows[last] == r) return last;
    for (int i = 0; i < size; ++i) {
      if (bits[i] == b && rows[i] == r) return last = i;
    }
    return -1;
  }
};

// Bit x of the result: whether window x0 + x of an output row (x < n <= 31) is uniform,
// every tap of kernel rows ky0 .. ky1 - 1 holding the same bits (so -0 and +0 differ, and
// a NaN matches only itself). row_in points at the row's first window.
inline uint32_t UniformWindows1(const float* row_in, ptrdiff_t in_row, int ky0, int ky1, int x0,
                                int n) {
  const float* r0 = row_in + ky0 * in_row + 2 * x0;
  const int cols = 2 * n + 1;  // the windows' input columns
  // vert bit i: column i holds one value down the kernel rows; horiz bit i: columns i and
  // i + 1 of the first kernel row hold the same value.
  uint64_t vert = 0, horiz = 0;
  for (int c = 0; c < cols; c += 16) {
    const int here = std::min(16, cols - c), next = std::min(16, cols - c - 1);
    uint32_t v = here >= 16 ? 0xFFFFu : (1u << here) - 1u;
    for (int ky = ky0 + 1; ky < ky1; ++ky) {
      v &= simd::SameBitsMask16(r0 + c, r0 + (ky - ky0) * in_row + c, here);
    }
    vert |= static_cast<uint64_t>(v) << c;
    horiz |= static_cast<uint64_t>(simd::SameBitsMask16(r0 + c, r0 + c + 1, next)) << c;
  }
  // Window x covers columns 2x .. 2x + 2.
  const uint64_t at = vert & (vert >> 1) & (vert >> 2) & horiz & (horiz >> 1);
  return simd::EvenBits(at) & ((1u << n) - 1u);
}

void ForwardIn1(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                float* out) {
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  UniformOutputs uniform;
  const float* win[kMaxTile];
  float* dst[kMaxTile];
  int pending = 0, pending_ky0 = 0, pending_ky1 = 3;
  const auto flush = [&] {
    if (pending > 0) {
      kFwdGather[static_cast<size_t>(pending - 1)](win, dst, st.in_row, wf, bias, pending_ky0,
                                                   pending_ky1);
      pending = 0;
    }
  };
  for (int b = 0; b < s.batch; ++b) {
    for (int y = 0; y < oh; ++y) {
      // Kernel rows that read the zero border row are left out, as in ForwardTiled.
      const int ky0 = BorderRow(s, y, 0) ? 1 : 0, ky1 = BorderRow(s, y, 2) ? 2 : 3;
      if (ky0 != pending_ky0 || ky1 != pending_ky1) {
        flush();
        pending_ky0 = ky0;
        pending_ky1 = ky1;
      }
      const int row_key = ky0 * 4 + ky1;
      const float* row_in = in + b * st.in_img + 2 * y * st.in_row;
      float* row_out = out + b * st.out_img + (y + 1) * st.out_row + 32;
      for (int x0 = 0; x0 < ow; x0 += 31) {
        const int n = std::min(31, ow - x0);
        const uint32_t all = (1u << n) - 1u;
        uint32_t same = UniformWindows1(row_in, st.in_row, ky0, ky1, x0, n);
        uint32_t other = all & ~same;
        for (; same != 0; same &= same - 1) {
          const int x = x0 + __builtin_ctz(same);
          const float* w = row_in + 2 * x;
          float* o = row_out + x * 32;
          const uint32_t v = Bits(w[ky0 * st.in_row]);
          const int e = uniform.Find(v, row_key);
          if (e >= 0) {
            std::memcpy(o, uniform.out[e], sizeof(uniform.out[e]));
          } else if (uniform.size < UniformOutputs::kCapacity) {
            // The first window of this value: computed alone, kept, then copied out.
            const int k = uniform.size++;
            uniform.bits[k] = v;
            uniform.rows[k] = row_key;
            uniform.last = k;
            float* keep = uniform.out[k];
            kFwdGather[0](&w, &keep, st.in_row, wf, bias, ky0, ky1);
            std::memcpy(o, keep, sizeof(uniform.out[k]));
          } else {
            other |= 1u << (x - x0);  // no room to keep it: computed as any other
          }
        }
        while (other != 0) {
          const int first = __builtin_ctz(other);
          const int len = __builtin_ctz(~(other >> first));  // other < 2^31: ends in a zero
          other &= ~(((1u << len) - 1u) << first);
          const int x = x0 + first;
          if (len >= kMinRun) {
            RunTiles<1>(len, row_in + 2 * x, st.in_row, wf, bias, row_out + x * 32, st.out_row, ky0,
                        ky1, false, false);
            continue;
          }
          for (int i = 0; i < len; ++i) {
            win[pending] = row_in + 2 * (x + i);
            dst[pending] = row_out + (x + i) * 32;
            if (++pending == kMaxTile) flush();
          }
        }
      }
    }
  }
  flush();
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

void ForwardIn32(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                 float* out) {
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  // Pending windows by border: [kernel-row case (top 1, bottom 2)][column case (left 1,
  // right 2)], so that a gather tile's windows all sum the same taps.
  struct Pending {
    int n = 0;
    const float* win[kMaxTile];
    float* dst[kMaxTile];
  };
  Pending pending[4][4];
  // The uniform windows' vectors met so far, and the output of each, once computed (the
  // first such window's own, in the output).
  KeptVectors kept;
  float* kept_out[KeptVectors::kCapacity];
  // Copies waiting for their source's gather tile: at most one output row's windows
  // are added between two checks, and the queue is drained when another row might not
  // fit (copy_all below), so 256 (about 23 rows of the second layer's 11 windows) only
  // sets how often it is drained.
  constexpr int kCopies = 256;
  int copies = 0;
  float* copy_dst[kCopies];
  const float* copy_src[kCopies];
  const auto flush = [&](int rows, int cols) {
    Pending& p = pending[rows][cols];
    if (p.n == 0) return;
    const int ky0 = (rows & 1) ? 1 : 0, ky1 = (rows & 2) ? 2 : 3;
    kFwdGather32[static_cast<size_t>(cols)][static_cast<size_t>(p.n - 1)](p.win, p.dst, st.in_row,
                                                                          wf, bias, ky0, ky1);
    p.n = 0;
  };
  const auto copy_all = [&] {
    flush(0, 0);  // the sources are interior windows
    for (int i = 0; i < copies; ++i) std::memcpy(copy_dst[i], copy_src[i], 32 * sizeof(float));
    copies = 0;
  };
  const auto add = [&](int rows, int cols, const float* w, float* o) {
    Pending& p = pending[rows][cols];
    p.win[p.n] = w;
    p.dst[p.n] = o;
    if (++p.n == kMaxTile) flush(rows, cols);
  };
  const bool left_border = BorderCol(s, 0, 0), right_border = BorderCol(s, ow - 1, 2);
  for (int b = 0; b < s.batch; ++b) {
    for (int y = 0; y < oh; ++y) {
      const int rows = (BorderRow(s, y, 0) ? 1 : 0) | (BorderRow(s, y, 2) ? 2 : 0);
      const int ky0 = (rows & 1) ? 1 : 0, ky1 = (rows & 2) ? 2 : 3;
      const float* row_in = in + b * st.in_img + 2 * y * st.in_row;
      float* row_out = out + b * st.out_img + (y + 1) * st.out_row + 32;
      // A row's copies all fit before the next flush, so that every copy waits for a
      // window computed in an earlier row or in the pending tiles.
      if (copies + ow > kCopies) copy_all();
      // Which windows of the row are computed (the others are copies).
      int x = 0;
      while (x < ow) {
        // The next run of windows to compute: up to the next copy.
        const int start = x;
        for (; x < ow; ++x) {
          const float* w = row_in + 2 * x * 32;
          if (ReadsBorder(s, y, x) || !UniformWindow32(w, st.in_row)) continue;
          int e = kept.Find(w);
          if (e >= 0) {
            copy_dst[copies] = row_out + x * 32;
            copy_src[copies] = kept_out[e];
            ++copies;
            break;
          }
          e = kept.Add(w);  // the first window of this vector: computed, then copied
          if (e >= 0) kept_out[e] = row_out + x * 32;
        }
        const int len = x - start;
        if (len >= kMinRun) {
          RunTiles<32>(len, row_in + 2 * start * 32, st.in_row, wf, bias, row_out + start * 32,
                       st.out_row, ky0, ky1, start == 0 && left_border, x == ow && right_border);
        } else {
          for (int i = start; i < x; ++i) {
            const int cols =
                (i == 0 && left_border ? 1 : 0) | (i == ow - 1 && right_border ? 2 : 0);
            add(rows, cols, row_in + 2 * i * 32, row_out + i * 32);
          }
        }
        ++x;  // past the copy (or the row's end)
      }
    }
  }
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) flush(r, c);
  }
  copy_all();
}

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

// Tile shapes of the 32-input-channel gradients: one kernel row of a window is 3 taps x
// 32 inputs = kRowV vectors.
constexpr int kRowV = 96 / kW;
constexpr int kWgKB = kW == 16 ? 4 : 2;  // output channels (broadcasts) per weight tile
constexpr int kWgVJ = kW == 16 ? 6 : (kW == 8 ? 4 : 3);  // window vectors per weight tile
constexpr int kDgP = kW == 16 ? 4 : 2;                   // pixels per data tile
constexpr int kDgVJ = kW == 16 ? 6 : 4;                  // window vectors per data tile
static_assert(kRowV % kWgVJ == 0 && kRowV % kDgVJ == 0 && 32 % kWgKB == 0, "tile shapes");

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

// din (window rows) = or += backward_w^T dz for 32 input channels. A tile is P <= kDgP
// pixels x kDgVJ vectors of one padded input row: per output channel kDgVJ weight loads
// and P broadcasts feed kDgVJ P FMAs. An even input row 2y' is the kernel row 0 of output
// row y' and the kernel row 2 of output row y' - 1; a tile of such a row sums both
// (kTwo: dz1 = the pixels one output row up, weights wb_row1) before its one store, so
// every input row is written by one pass. Bit j of fresh[p] says that pixel p's vector j
// is the first write to its place (a store; otherwise an addition to what is there).
// acc[p] += sum_k dz[p][offset + k] x the kDgVJ vectors of wb_row + 288 k: one kernel row's
// products for the tile's P pixels.
template <int P>
inline void AddKernelRow(const float* const* dz, ptrdiff_t offset, const float* wb_row,
                         VecF (&acc)[P][kDgVJ]) {
  for (int k = 0; k < 32; ++k) {
    const float* w = wb_row + k * 288;
    VecF v[kDgVJ];
#pragma GCC unroll 6
    for (int j = 0; j < kDgVJ; ++j) v[j] = simd::Load(w + j * kW);
#pragma GCC unroll 4
    for (int p = 0; p < P; ++p) {
      const VecF g = simd::Splat(dz[p][offset + k]);
#pragma GCC unroll 6
      for (int j = 0; j < kDgVJ; ++j) acc[p][j] = g * v[j] + acc[p][j];
    }
  }
}

template <int P, bool kTwo>
void DataGradTile(const float* const* dz, const float* wb_row, ptrdiff_t dz1_offset,
                  const float* wb_row1, float* const* dst, const unsigned* fresh) {
  VecF acc[P][kDgVJ];
#pragma GCC unroll 4
  for (int p = 0; p < P; ++p) {
#pragma GCC unroll 6
    for (int j = 0; j < kDgVJ; ++j) acc[p][j] = simd::Zero();
  }
  AddKernelRow(dz, 0, wb_row, acc);
  if constexpr (kTwo) {
    AddKernelRow(dz, dz1_offset, wb_row1, acc);
  }
  // In pixel order: neighbouring windows overlap by one column.
#pragma GCC unroll 4
  for (int p = 0; p < P; ++p) {
#pragma GCC unroll 6
    for (int j = 0; j < kDgVJ; ++j) {
      float* o = dst[p] + j * kW;
      simd::Store(o, (fresh[p] >> j) & 1u ? acc[p][j] : simd::Load(o) + acc[p][j]);
    }
  }
}

using DataGradTileFn = void (*)(const float* const*, const float*, ptrdiff_t, const float*,
                                float* const*, const unsigned*);

template <bool kTwo, int... P>
constexpr std::array<DataGradTileFn, sizeof...(P)> DataGradTiles(std::integer_sequence<int, P...>) {
  return {&DataGradTile<P + 1, kTwo>...};
}

// din = dL/din over every input row that is not the zero border (so the whole interior,
// and some of the border): each place's first write stores, later ones add, so din needs
// no zeroing. Rows one after another; in a row, vector block j0, then pixel. Each row is
// written by one pass (both kernel rows that reach an even row in one tile), so only
// neighbouring windows of a row overlap: place (column 2x + kx) was written before by
// (kx + 2, x - 1) when kx == 0, x > 0 and one block holds both taps, or by (kx - 2, x + 1)
// when kx == 2, x + 1 < ow and the taps lie in blocks that run in kx order.
void DataGradTiled(const PaddedConvShape& s, const float* dz, const float* wb, float* din) {
  static constexpr auto kOne = DataGradTiles<false>(std::make_integer_sequence<int, kDgP>{});
  static constexpr auto kBoth = DataGradTiles<true>(std::make_integer_sequence<int, kDgP>{});
  constexpr bool kOneBlock = kDgVJ * kW == 96;  // all three taps of a row in one block
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  const ptrdiff_t up = -static_cast<ptrdiff_t>(ow) * 32;  // dz of the pixel one row up
  for (int b = 0; b < s.batch; ++b) {
    for (int r = 1; r <= s.in_h; ++r) {  // padded rows 0 and in_h + 1 are the border
      // Output row y and kernel row ky of the first contribution; whether the row also
      // gets kernel row 2 of output row y - 1.
      int y, ky;
      bool two = false;
      if (r % 2 == 1) {
        y = (r - 1) / 2;
        ky = 1;
      } else if (r / 2 < oh) {
        y = r / 2;
        ky = 0;
        two = true;  // r / 2 - 1 >= 0 as r >= 2
      } else {
        y = r / 2 - 1;
        ky = 2;
      }
      const size_t q0 = (static_cast<size_t>(b) * oh + y) * ow;
      float* row = din + b * st.in_img + r * st.in_row;
      for (int j0 = 0; j0 < kRowV; j0 += kDgVJ) {
        unsigned bits_first = 0, bits_mid = 0, bits_last = 0, bits_only = 0;
        for (int j = 0; j < kDgVJ; ++j) {
          const int kx = (j0 + j) * kW / 32;
          auto fresh = [&](bool first, bool last) {
            return kx == 1 || (kOneBlock ? (kx == 2 || first) : (kx == 0 || last));
          };
          bits_first |= static_cast<unsigned>(fresh(true, false)) << j;
          bits_mid |= static_cast<unsigned>(fresh(false, false)) << j;
          bits_last |= static_cast<unsigned>(fresh(false, true)) << j;
          bits_only |= static_cast<unsigned>(fresh(true, true)) << j;
        }
        const float* dzp[kDgP];
        float* dst[kDgP];
        unsigned fr[kDgP];
        for (int x0 = 0; x0 < ow; x0 += kDgP) {
          const int m = std::min(kDgP, ow - x0);
          for (int i = 0; i < m; ++i) {
            const int x = x0 + i;
            dzp[i] = dz + (q0 + static_cast<size_t>(x)) * 32;
            dst[i] = row + 2 * x * 32 + j0 * kW;
            const bool first = x == 0, last = x + 1 == ow;
            fr[i] = first ? (last ? bits_only : bits_first) : (last ? bits_last : bits_mid);
          }
          const float* w0 = wb + ky * 96 + j0 * kW;
          if (two) {
            kBoth[static_cast<size_t>(m - 1)](dzp, w0, up, wb + 2 * 96 + j0 * kW, dst, fr);
          } else {
            kOne[static_cast<size_t>(m - 1)](dzp, w0, 0, nullptr, dst, fr);
          }
        }
      }
    }
  }
}

// acc [out][tap][in] += dwt [tap][in][out].
template <typename T>
void AddTapMajor(const PaddedConvShape& s, const T* dwt, T* acc) {
  const int ci = s.in_ch, co = s.out_ch;
  for (int k = 0; k < co; ++k) {
    for (int t = 0; t < 9; ++t) {
      T* a = acc + (static_cast<ptrdiff_t>(k) * 9 + t) * ci;
      for (int c = 0; c < ci; ++c) a[c] += dwt[(static_cast<ptrdiff_t>(t) * ci + c) * co + k];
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

// Which kernels a shape runs: the register tiles need float, 32 output channels and 1 or
// 32 input channels (the network's shapes); everything else runs the plain loops.
template <typename T>
bool UseTiles(const PaddedConvShape& s) {
  return std::is_same_v<T, float> && s.out_ch == 32 && (s.in_ch == 1 || s.in_ch == 32);
}

}  // namespace

template <typename T>
void PackConv3x3S2Weights(const PaddedConvShape& s, const T* weight, T* forward_w, T* backward_w) {
  const int ci = s.in_ch, co = s.out_ch;
  for (int k = 0; k < co; ++k) {
    for (int c = 0; c < ci; ++c) {
      for (int t = 0; t < 9; ++t) {
        const T w = weight[(static_cast<ptrdiff_t>(k) * ci + c) * 9 + t];
        forward_w[(static_cast<ptrdiff_t>(t) * ci + c) * co + k] = w;
        backward_w[(static_cast<ptrdiff_t>(k) * 9 + t) * ci + c] = w;
      }
    }
  }
}

template <typename T>
void Conv3x3S2EluForward(const PaddedConvShape& s, const T* in, const T* forward_w, const T* bias,
                         T* out) {
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      if (s.in_ch == 1) {
        ForwardIn1(s, in, forward_w, bias, out);
      } else {
        ForwardIn32(s, in, forward_w, bias, out);
      }
      return;
    }
  }
  ForwardGeneric(s, in, forward_w, bias, out);
}

void Conv3x3S2EluForwardEveryWindow(const PaddedConvShape& s, const float* in,
                                    const float* forward_w, const float* bias, float* out) {
  if (UseTiles<float>(s) && s.in_ch == 1) {
    ForwardTiled<1>(s, in, forward_w, bias, out);
  } else if (UseTiles<float>(s)) {
    ForwardTiled<32>(s, in, forward_w, bias, out);
  } else {
    Conv3x3S2EluForward(s, in, forward_w, bias, out);
  }
}

template <typename T>
void Conv3x3S2EluBackward(const PaddedConvShape& s, const T* in, const T* out, const T* dout,
                          const T* backward_w, T* dweight_acc, T* dbias, T* din, T* scratch) {
  const int co = s.out_ch;
  T* dz = scratch;                // [pixels][out]
  T* dwt = dz + s.pixels() * co;  // [tap][in][out], for the plain loops and one input channel
  // dz = dout * elu'(out), elu' = out > 0 ? 1 : out + 1; dbias += sum of dz.
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      if (s.in_ch == 1) {
        std::fill(dwt, dwt + s.weight_size(), T(0));
        WeightGradEluTiledIn1(s, in, out, dout, dwt, dbias);
        AddTapMajor(s, dwt, dweight_acc);
        // (din of the observation is never needed by the network: dz, then plain loops.)
        if (din != nullptr) {
          EluGradTiled(s, out, dout, dz, nullptr);
          DataGradGeneric(s, dz, backward_w, din);
        }
      } else {
        EluGradTiled(s, out, dout, dz, dbias);
        WeightGradTiledIn32(s, in, dz, dweight_acc);
        if (din != nullptr) DataGradTiled(s, dz, backward_w, din);
      }
      return;
    }
  }
  ForEachPixel(s, [&](const Pixel& px) {
    const T* y = out + px.out_off;
    const T* g = dout + px.out_off;
    T* d = dz + px.q * co;
    for (int k = 0; k < co; ++k) d[k] = y[k] > T(0) ? g[k] : g[k] * (y[k] + T(1));
    for (int k = 0; k < co; ++k) dbias[k] += d[k];
  });
  std::fill(dwt, dwt + s.weight_size(), T(0));
  WeightGradGeneric(s, in, dz, dwt);
  AddTapMajor(s, dwt, dweight_acc);
  if (din != nullptr) DataGradGeneric(s, dz, backward_w, din);
}

template <typename T>
void AddConv3x3S2WeightGrad(const PaddedConvShape& s, const T* dweight_acc, T* dweight) {
  const int ci = s.in_ch, co = s.out_ch;
  for (int k = 0; k < co; ++k) {
    for (int c = 0; c < ci; ++c) {
      T* g = dweight + (static_cast<ptrdiff_t>(k) * ci + c) * 9;
      for (int t = 0; t < 9; ++t) g[t] += dweight_acc[(static_cast<ptrdiff_t>(k) * 9 + t) * ci + c];
    }
  }
}

#define DEEPIG_NN_INSTANTIATE_CONV3X3S2(T)                                                        \
  template void PackConv3x3S2Weights<T>(const PaddedConvShape&, const T*, T*, T*);                \
  template void Conv3x3S2EluForward<T>(const PaddedConvShape&, const T*, const T*, const T*, T*); \
  template void Conv3x3S2EluBackward<T>(const PaddedConvShape&, const T*, const T*, const T*,     \
                                        const T*, T*, T*, T*, T*);                                \
  template void AddConv3x3S2WeightGrad<T>(const PaddedConvShape&, const T*, T*);

DEEPIG_NN_INSTANTIATE_CONV3X3S2(float)
DEEPIG_NN_INSTANTIATE_CONV3X3S2(double)

#undef DEEPIG_NN_INSTANTIATE_CONV3X3S2

}  // namespace deepig::nn
