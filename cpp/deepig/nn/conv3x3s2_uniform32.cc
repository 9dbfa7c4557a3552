// The 32-input-channel forward with uniform windows computed once (conv3x3s2_kernels.h).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <utility>

#include "deepig/nn/conv3x3s2_kernels.h"

namespace deepig::nn::conv3x3s2_detail {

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

}  // namespace deepig::nn::conv3x3s2_detail
