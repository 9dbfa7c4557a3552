// The float kernels for the channel counts the register tiles do not take (conv3x3s2.h;
// e.g. the 64-filter network of docs/training.md, "Network size"): blocks of output pixels
// whose windows are copied into a matrix (one row per pixel, the 9 taps x in_ch values in
// the forward weights' [tap][in] order, each kernel row's 3 taps one contiguous run of the
// padded layout), multiplied with RowGemm (row_gemm.h) on the stack, nothing allocated.
// As in the tiled kernels, a window whose nine taps hold one vector is computed once per
// vector and copied (forward), and its weight gradient summed per vector (backward).
#include <algorithm>
#include <cstddef>
#include <cstring>

#include "deepig/nn/conv3x3s2_kernels.h"
#include "deepig/nn/row_gemm.h"

namespace deepig::nn::conv3x3s2_detail {

namespace {

// Floats of each stack matrix (72 KiB): a block's windows, or its outputs.
constexpr int kGemmFloats = 18432;
constexpr int kMaxBlock = 64;

// Pixels per block: as many as fit both a block's windows (9 in_ch each) and its outputs.
int BlockPixels(const PaddedConvShape& s) {
  const int per = std::max(9 * s.in_ch, s.out_ch);
  return std::max(0, std::min(kMaxBlock, kGemmFloats / per));
}

// Runs f(px, n) over the output pixels in blocks of at most BlockPixels(s), px[0 .. n - 1]
// the block's pixels in ForEachPixel's order.
template <typename F>
void ForEachBlock(const PaddedConvShape& s, F&& f) {
  const int block = BlockPixels(s);
  Pixel px[kMaxBlock];
  int n = 0;
  ForEachPixel(s, [&](const Pixel& p) {
    px[n++] = p;
    if (n == block) {
      f(px, n);
      n = 0;
    }
  });
  if (n > 0) f(px, n);
}

// cols [n][9 ci] = the windows of the n pixels.
void Gather(const PaddedConvShape& s, const Strides& st, const Pixel* px, int n, const float* in,
            float* cols) {
  const size_t run = static_cast<size_t>(3) * s.in_ch;
  for (int r = 0; r < n; ++r) {
    float* row = cols + static_cast<size_t>(r) * 3 * run;
    for (int ky = 0; ky < 3; ++ky) {
      std::memcpy(row + ky * run, in + px[r].in_off + ky * st.in_row, run * sizeof(float));
    }
  }
}

// Whether the window of px holds one vector of in_ch values at all nine taps (bit for
// bit) and reads no border: the observation's cells make most first-layer windows so, and
// many of the second layer's (conv3x3s2_kernels.h). Such a window's output depends on
// that vector only, and its weight gradient is the vector times dz at every tap.
bool UniformWindow(const PaddedConvShape& s, const Strides& st, const Pixel& px, const float* in) {
  if (ReadsBorder(s, px.y, px.x)) return false;
  const float* u = in + px.in_off;
  const size_t bytes = static_cast<size_t>(s.in_ch) * sizeof(float);
  for (int ky = 0; ky < 3; ++ky) {
    for (int kx = ky == 0 ? 1 : 0; kx < 3; ++kx) {
      if (std::memcmp(u + ky * st.in_row + kx * s.in_ch, u, bytes) != 0) return false;
    }
  }
  return true;
}

// The vectors of the uniform windows met so far (each a pointer to its window's first
// tap), newest searched first; when all kCapacity are taken, other uniform windows are
// computed as any window (the capacity bounds only the reuse).
struct KeptWindows {
  static constexpr int kCapacity = 16;
  int size = 0;
  const float* in[kCapacity];

  int Find(const float* u, size_t bytes) const {
    for (int i = size - 1; i >= 0; --i) {
      if (std::memcmp(in[i], u, bytes) == 0) return i;
    }
    return -1;
  }
  int Add(const float* u) {
    if (size == kCapacity) return -1;
    in[size] = u;
    return size++;
  }
};

// The weight gradient's reuse keeps one dz sum per kept vector, on the stack: for at most
// this many output channels.
constexpr int kMaxReuseOut = 256;

}  // namespace

bool GemmTakes(const PaddedConvShape& s) { return BlockPixels(s) >= 1; }

void ForwardGemm(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                 float* out) {
  const Strides st(s);
  const int k = 9 * s.in_ch, co = s.out_ch, block = BlockPixels(s);
  const size_t in_bytes = static_cast<size_t>(s.in_ch) * sizeof(float);
  const size_t out_bytes = static_cast<size_t>(co) * sizeof(float);
  alignas(64) float cols[kGemmFloats];
  alignas(64) float z[kGemmFloats];
  Pixel rows[kMaxBlock];
  int n = 0;
  // A uniform window whose vector was met before copies that window's output (the first
  // such window's, in `out`), at once if it is computed, else after its block.
  KeptWindows kept;
  float* kept_out[KeptWindows::kCapacity];
  bool computed[KeptWindows::kCapacity];
  constexpr int kCopies = 256;
  int copies = 0;
  float* copy_dst[kCopies];
  int copy_src[kCopies];
  const auto flush = [&] {
    if (n > 0) {
      Gather(s, st, rows, n, in, cols);
      for (int r = 0; r < n; ++r) std::copy(bias, bias + co, z + static_cast<size_t>(r) * co);
      RowGemm(n, co, k, cols, static_cast<size_t>(k), wf, static_cast<size_t>(co), z,
              static_cast<size_t>(co), true);
      for (int r = 0; r < n; ++r) {
        EluForward(static_cast<size_t>(co), z + static_cast<size_t>(r) * co, out + rows[r].out_off);
      }
      n = 0;
    }
    for (int e = 0; e < kept.size; ++e) computed[e] = true;
    for (int i = 0; i < copies; ++i) std::memcpy(copy_dst[i], kept_out[copy_src[i]], out_bytes);
    copies = 0;
  };
  ForEachPixel(s, [&](const Pixel& px) {
    if (UniformWindow(s, st, px, in)) {
      const float* u = in + px.in_off;
      int e = kept.Find(u, in_bytes);
      if (e >= 0) {
        float* dst = out + px.out_off;
        if (computed[e]) {
          std::memcpy(dst, kept_out[e], out_bytes);
        } else {
          copy_dst[copies] = dst;
          copy_src[copies] = e;
          if (++copies == kCopies) flush();
        }
        return;
      }
      e = kept.Add(u);
      if (e >= 0) {
        kept_out[e] = out + px.out_off;
        computed[e] = false;
      }
    }
    rows[n++] = px;
    if (n == block) flush();
  });
  flush();
}

void WeightGradGemm(const PaddedConvShape& s, const float* in, const float* dz, float* dwt) {
  const Strides st(s);
  const int ci = s.in_ch, k = 9 * ci, co = s.out_ch, block = BlockPixels(s);
  const size_t in_bytes = static_cast<size_t>(ci) * sizeof(float);
  alignas(64) float cols[kGemmFloats];
  alignas(64) float cols_t[kGemmFloats];
  alignas(64) float dzb[kGemmFloats];
  Pixel rows[kMaxBlock];
  int n = 0;
  const auto flush = [&] {
    if (n == 0) return;
    Gather(s, st, rows, n, in, cols);
    TransposeMatrix(n, k, cols, static_cast<size_t>(k), cols_t, static_cast<size_t>(n));
    for (int r = 0; r < n; ++r) {
      std::memcpy(dzb + static_cast<size_t>(r) * co, dz + rows[r].q * co,
                  static_cast<size_t>(co) * sizeof(float));
    }
    // dwt [9 ci][co] += cols^T [9 ci][n] x dz [n][co].
    RowGemm(k, co, n, cols_t, static_cast<size_t>(n), dzb, static_cast<size_t>(co), dwt,
            static_cast<size_t>(co), true);
    n = 0;
  };
  // A uniform window of vector u adds u x dz(q) at every tap: the dz of the windows of one
  // vector are summed first, and each sum multiplied out once at the end.
  const bool reuse = co <= kMaxReuseOut;
  KeptWindows kept;
  alignas(64) float kept_dz[KeptWindows::kCapacity][kMaxReuseOut];
  ForEachPixel(s, [&](const Pixel& px) {
    if (reuse && UniformWindow(s, st, px, in)) {
      const float* u = in + px.in_off;
      int e = kept.Find(u, in_bytes);
      if (e < 0) {
        e = kept.Add(u);
        if (e >= 0) std::fill(kept_dz[e], kept_dz[e] + co, 0.0f);
      }
      if (e >= 0) {
        const float* g = dz + px.q * co;
        for (int j = 0; j < co; ++j) kept_dz[e][j] += g[j];
        return;
      }
    }
    rows[n++] = px;
    if (n == block) flush();
  });
  flush();
  for (int e = 0; e < kept.size; ++e) {
    const float* u = kept.in[e];
    for (int t = 0; t < 9; ++t) {
      for (int c = 0; c < ci; ++c) {
        const float a = u[c];
        float* row = dwt + (static_cast<size_t>(t) * ci + c) * co;
        for (int j = 0; j < co; ++j) row[j] += a * kept_dz[e][j];
      }
    }
  }
}

void DataGradGemm(const PaddedConvShape& s, const float* dz, const float* wb, float* din) {
  const Strides st(s);
  const int k = 9 * s.in_ch, co = s.out_ch;
  const size_t run = static_cast<size_t>(3) * s.in_ch;
  std::fill(din, din + s.in_size(), 0.0f);
  alignas(64) float dcols[kGemmFloats];
  ForEachBlock(s, [&](const Pixel* px, int n) {
    // dcols [n][9 ci] = dz [n][co] x backward_w [co][9 ci], added back onto the windows
    // (the block's pixels are consecutive).
    RowGemm(n, k, co, dz + px[0].q * co, static_cast<size_t>(co), wb, static_cast<size_t>(k), dcols,
            static_cast<size_t>(k), false);
    for (int r = 0; r < n; ++r) {
      const float* row = dcols + static_cast<size_t>(r) * 3 * run;
      for (int ky = 0; ky < 3; ++ky) {
        float* dst = din + px[r].in_off + ky * st.in_row;
        const float* src = row + ky * run;
        for (size_t i = 0; i < run; ++i) dst[i] += src[i];
      }
    }
  });
}

}  // namespace deepig::nn::conv3x3s2_detail
