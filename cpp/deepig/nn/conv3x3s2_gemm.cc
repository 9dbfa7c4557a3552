// The float kernels for the channel counts the register tiles do not take (conv3x3s2.h;
// e.g. the 64-filter network of docs/training.md, "Network size"): blocks of output pixels
// whose windows are copied into a matrix (one row per pixel, the 9 taps x in_ch values in
// the forward weights' [tap][in] order, each kernel row's 3 taps one contiguous run of the
// padded layout), multiplied with RowGemm (row_gemm.h) on the stack, nothing allocated.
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

}  // namespace

bool GemmTakes(const PaddedConvShape& s) { return BlockPixels(s) >= 1; }

void ForwardGemm(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                 float* out) {
  const Strides st(s);
  const int k = 9 * s.in_ch, co = s.out_ch;
  alignas(64) float cols[kGemmFloats];
  alignas(64) float z[kGemmFloats];
  ForEachBlock(s, [&](const Pixel* px, int n) {
    Gather(s, st, px, n, in, cols);
    for (int r = 0; r < n; ++r) std::copy(bias, bias + co, z + static_cast<size_t>(r) * co);
    RowGemm(n, co, k, cols, static_cast<size_t>(k), wf, static_cast<size_t>(co), z,
            static_cast<size_t>(co), true);
    for (int r = 0; r < n; ++r) {
      EluForward(static_cast<size_t>(co), z + static_cast<size_t>(r) * co, out + px[r].out_off);
    }
  });
}

void WeightGradGemm(const PaddedConvShape& s, const float* in, const float* dz, float* dwt) {
  const Strides st(s);
  const int k = 9 * s.in_ch, co = s.out_ch;
  alignas(64) float cols[kGemmFloats];
  alignas(64) float cols_t[kGemmFloats];
  ForEachBlock(s, [&](const Pixel* px, int n) {
    Gather(s, st, px, n, in, cols);
    TransposeMatrix(n, k, cols, static_cast<size_t>(k), cols_t, static_cast<size_t>(n));
    // dwt [9 ci][co] += cols^T [9 ci][n] x dz [n][co] (the block's pixels are consecutive).
    RowGemm(k, co, n, cols_t, static_cast<size_t>(n), dz + px[0].q * co, static_cast<size_t>(co),
            dwt, static_cast<size_t>(co), true);
  });
}

void DataGradGemm(const PaddedConvShape& s, const float* dz, const float* wb, float* din) {
  const Strides st(s);
  const int k = 9 * s.in_ch, co = s.out_ch;
  const size_t run = static_cast<size_t>(3) * s.in_ch;
  std::fill(din, din + s.in_size(), 0.0f);
  alignas(64) float dcols[kGemmFloats];
  ForEachBlock(s, [&](const Pixel* px, int n) {
    // dcols [n][9 ci] = dz [n][co] x backward_w [co][9 ci], added back onto the windows.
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
