// The tiled data gradient, 32 input channels (conv3x3s2_kernels.h).
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <utility>

#include "deepig/nn/conv3x3s2_kernels.h"

namespace deepig::nn::conv3x3s2_detail {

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

}  // namespace deepig::nn::conv3x3s2_detail
