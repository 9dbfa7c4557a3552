// The one-input-channel forward with uniform windows computed once (conv3x3s2_kernels.h).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <utility>

#include "deepig/nn/conv3x3s2_kernels.h"

namespace deepig::nn::conv3x3s2_detail {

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

}  // namespace deepig::nn::conv3x3s2_detail
