#include "deepig/nn/conv3x3s2.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <type_traits>
#include <utility>

#include "deepig/nn/layers.h"

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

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

// Visits every output pixel q = (b, y, x) in order with the offsets of its window's
// top-left input element and of its output element.
template <typename F>
void ForEachPixel(const PaddedConvShape& s, F&& f) {
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  size_t q = 0;
  for (int b = 0; b < s.batch; ++b) {
    for (int y = 0; y < oh; ++y) {
      for (int x = 0; x < ow; ++x, ++q) {
        const ptrdiff_t in_off = b * st.in_img + 2 * y * st.in_row + 2 * x * s.in_ch;
        const ptrdiff_t out_off = b * st.out_img + (y + 1) * st.out_row + (x + 1) * s.out_ch;
        f(q, in_off, out_off);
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
  ForEachPixel(s, [&](size_t, ptrdiff_t in_off, ptrdiff_t out_off) {
    T* o = out + out_off;
    std::copy(bias, bias + co, o);
    for (int ky = 0; ky < 3; ++ky) {
      for (int kx = 0; kx < 3; ++kx) {
        const T* src = in + in_off + ky * st.in_row + kx * ci;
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
  ForEachPixel(s, [&](size_t q, ptrdiff_t in_off, ptrdiff_t) {
    const T* d = dz + q * co;
    for (int ky = 0; ky < 3; ++ky) {
      for (int kx = 0; kx < 3; ++kx) {
        const T* src = in + in_off + ky * st.in_row + kx * ci;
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

// din (window of q) += backward_w^T dz(q).
template <typename T>
void DataGradGeneric(const PaddedConvShape& s, const T* dz, const T* wb, T* din) {
  const Strides st(s);
  const int ci = s.in_ch, co = s.out_ch;
  ForEachPixel(s, [&](size_t q, ptrdiff_t in_off, ptrdiff_t) {
    const T* d = dz + q * co;
    for (int k = 0; k < co; ++k) {
      const T g = d[k];
      const T* w = wb + static_cast<ptrdiff_t>(k) * 9 * ci;
      for (int ky = 0; ky < 3; ++ky) {
        for (int kx = 0; kx < 3; ++kx) {
          T* dst = din + in_off + ky * st.in_row + kx * ci;
          const T* wt = w + (ky * 3 + kx) * ci;
          for (int c = 0; c < ci; ++c) dst[c] += g * wt[c];
        }
      }
    }
  });
}

// ---------------------------------------------------------------------------------------
// AVX-512 register tiles for float, 32 output channels (two 16-float vectors per pixel).
#if defined(__AVX512F__)
constexpr int kMaxTile = 12;  // pixels per forward tile: 2 x 12 accumulators + 2 weights

using FwdTileFn = void (*)(const float* in, ptrdiff_t in_row, const float* wf, const float* bias,
                           float* out, ptrdiff_t out_row);

// A tile of RY x RX output pixels; `in` points at the window of its top-left pixel, `out`
// at that pixel's output. Pixel (ry, rx) reads in + 2 ry in_row + 2 rx CIN.
template <int CIN, int RY, int RX>
void FwdTile(const float* in, ptrdiff_t in_row, const float* wf, const float* bias, float* out,
             ptrdiff_t out_row) {
  constexpr int kR = RY * RX;
  __m512 a0[kR], a1[kR];
  const __m512 b0 = _mm512_loadu_ps(bias), b1 = _mm512_loadu_ps(bias + 16);
#pragma GCC unroll 12
  for (int r = 0; r < kR; ++r) {
    a0[r] = b0;
    a1[r] = b1;
  }
  for (int ky = 0; ky < 3; ++ky) {
    for (int kx = 0; kx < 3; ++kx) {
      const float* w = wf + (ky * 3 + kx) * CIN * 32;
      const float* p = in + ky * in_row + kx * CIN;
      for (int c = 0; c < CIN; ++c) {
        const __m512 w0 = _mm512_loadu_ps(w + c * 32), w1 = _mm512_loadu_ps(w + c * 32 + 16);
#pragma GCC unroll 3
        for (int ry = 0; ry < RY; ++ry) {
          const float* pr = p + 2 * ry * in_row + c;
#pragma GCC unroll 12
          for (int rx = 0; rx < RX; ++rx) {
            const __m512 x = _mm512_set1_ps(pr[2 * rx * CIN]);
            a0[ry * RX + rx] = _mm512_fmadd_ps(x, w0, a0[ry * RX + rx]);
            a1[ry * RX + rx] = _mm512_fmadd_ps(x, w1, a1[ry * RX + rx]);
          }
        }
      }
    }
  }
#pragma GCC unroll 3
  for (int ry = 0; ry < RY; ++ry) {
    float* o = out + ry * out_row;
#pragma GCC unroll 12
    for (int rx = 0; rx < RX; ++rx) {
      _mm512_storeu_ps(o + rx * 32, a0[ry * RX + rx]);
      _mm512_storeu_ps(o + rx * 32 + 16, a1[ry * RX + rx]);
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

// kFwdTiles<CIN>[ry - 1][rx - 1] for ry <= 3, rx <= 12, ry * rx <= 12.
template <int CIN>
constexpr std::array<std::array<FwdTileFn, kMaxTile>, 3> kFwdTiles = {
    FwdRow<CIN, 1>(std::make_integer_sequence<int, kMaxTile>{}),
    FwdRow<CIN, 2>(std::make_integer_sequence<int, kMaxTile>{}),
    FwdRow<CIN, 3>(std::make_integer_sequence<int, kMaxTile>{})};

template <int CIN>
void ForwardAvx512(const PaddedConvShape& s, const float* in, const float* wf, const float* bias,
                   float* out) {
  const Strides st(s);
  const int oh = s.out_h(), ow = s.out_w();
  int ry = 1, rx = ow;
  if (ow <= kMaxTile) {
    ry = std::min({3, kMaxTile / ow, oh});
  } else {
    const int tiles = (ow + kMaxTile - 1) / kMaxTile;
    rx = (ow + tiles - 1) / tiles;
  }
  for (int b = 0; b < s.batch; ++b) {
    for (int y0 = 0; y0 < oh; y0 += ry) {
      const int ty = std::min(ry, oh - y0);
      for (int x0 = 0; x0 < ow; x0 += rx) {
        const int tx = std::min(rx, ow - x0);
        const float* src = in + b * st.in_img + 2 * y0 * st.in_row + 2 * x0 * CIN;
        float* dst = out + b * st.out_img + (y0 + 1) * st.out_row + (x0 + 1) * 32;
        kFwdTiles<CIN>[static_cast<size_t>(ty - 1)][static_cast<size_t>(tx - 1)](
            src, st.in_row, wf, bias, dst, st.out_row);
        for (int r = 0; r < ty; ++r) {
          float* o = dst + r * st.out_row;
          EluForward(static_cast<size_t>(tx) * 32, o, o);
        }
      }
    }
  }
}

// Pixels per pass of the weight-gradient kernel (their dz, 16 KiB, stays in L1).
constexpr int kWgradChunk = 128;

// dwt [tap][CIN][32] += sum_q window(q) x dz(q), in chunks of pixels; each chunk runs
// every (tap, 8 input channels) block over its pixels with 8 x 2 accumulators.
template <int CIN>
void WeightGradAvx512(const PaddedConvShape& s, const float* in, const float* dz, float* dwt) {
  const Strides st(s);
  const float* base[kWgradChunk];
  const size_t n = s.pixels();
  size_t q0 = 0;
  int b = 0, y = 0, x = 0;
  const int oh = s.out_h(), ow = s.out_w();
  while (q0 < n) {
    const int m = static_cast<int>(std::min<size_t>(kWgradChunk, n - q0));
    for (int i = 0; i < m; ++i) {
      base[i] = in + b * st.in_img + 2 * y * st.in_row + 2 * x * CIN;
      if (++x == ow) {
        x = 0;
        if (++y == oh) {
          y = 0;
          ++b;
        }
      }
    }
    const float* d = dz + q0 * 32;
    if constexpr (CIN == 1) {
      // Rows are the 9 taps.
      __m512 a0[9], a1[9];
#pragma GCC unroll 9
      for (int t = 0; t < 9; ++t) {
        a0[t] = _mm512_loadu_ps(dwt + t * 32);
        a1[t] = _mm512_loadu_ps(dwt + t * 32 + 16);
      }
      for (int i = 0; i < m; ++i) {
        const __m512 d0 = _mm512_loadu_ps(d + i * 32), d1 = _mm512_loadu_ps(d + i * 32 + 16);
#pragma GCC unroll 3
        for (int ky = 0; ky < 3; ++ky) {
          const float* p = base[i] + ky * st.in_row;
#pragma GCC unroll 3
          for (int kx = 0; kx < 3; ++kx) {
            const __m512 v = _mm512_set1_ps(p[kx]);
            a0[ky * 3 + kx] = _mm512_fmadd_ps(v, d0, a0[ky * 3 + kx]);
            a1[ky * 3 + kx] = _mm512_fmadd_ps(v, d1, a1[ky * 3 + kx]);
          }
        }
      }
#pragma GCC unroll 9
      for (int t = 0; t < 9; ++t) {
        _mm512_storeu_ps(dwt + t * 32, a0[t]);
        _mm512_storeu_ps(dwt + t * 32 + 16, a1[t]);
      }
    } else {
      static_assert(CIN % 8 == 0, "blocks of 8 input channels");
      for (int ky = 0; ky < 3; ++ky) {
        for (int kx = 0; kx < 3; ++kx) {
          const ptrdiff_t tap_off = ky * st.in_row + kx * CIN;
          for (int c0 = 0; c0 < CIN; c0 += 8) {
            float* rows = dwt + ((ky * 3 + kx) * CIN + c0) * 32;
            __m512 a0[8], a1[8];
#pragma GCC unroll 8
            for (int j = 0; j < 8; ++j) {
              a0[j] = _mm512_loadu_ps(rows + j * 32);
              a1[j] = _mm512_loadu_ps(rows + j * 32 + 16);
            }
            for (int i = 0; i < m; ++i) {
              const __m512 d0 = _mm512_loadu_ps(d + i * 32);
              const __m512 d1 = _mm512_loadu_ps(d + i * 32 + 16);
              const float* p = base[i] + tap_off + c0;
#pragma GCC unroll 8
              for (int j = 0; j < 8; ++j) {
                const __m512 v = _mm512_set1_ps(p[j]);
                a0[j] = _mm512_fmadd_ps(v, d0, a0[j]);
                a1[j] = _mm512_fmadd_ps(v, d1, a1[j]);
              }
            }
#pragma GCC unroll 8
            for (int j = 0; j < 8; ++j) {
              _mm512_storeu_ps(rows + j * 32, a0[j]);
              _mm512_storeu_ps(rows + j * 32 + 16, a1[j]);
            }
          }
        }
      }
    }
    q0 += static_cast<size_t>(m);
  }
}

// din (window of q) += backward_w^T dz(q) for 32 input channels: the 9 x 32 window
// gradient of one pixel in 18 accumulators, then added into din.
void DataGradAvx512(const PaddedConvShape& s, const float* dz, const float* wb, float* din) {
  const Strides st(s);
  ForEachPixel(s, [&](size_t q, ptrdiff_t in_off, ptrdiff_t) {
    const float* d = dz + q * 32;
    __m512 acc[18];
#pragma GCC unroll 18
    for (int j = 0; j < 18; ++j) acc[j] = _mm512_setzero_ps();
    for (int k = 0; k < 32; ++k) {
      const __m512 g = _mm512_set1_ps(d[k]);
      const float* w = wb + k * 288;
#pragma GCC unroll 18
      for (int j = 0; j < 18; ++j) acc[j] = _mm512_fmadd_ps(g, _mm512_loadu_ps(w + 16 * j), acc[j]);
    }
#pragma GCC unroll 3
    for (int ky = 0; ky < 3; ++ky) {
#pragma GCC unroll 3
      for (int kx = 0; kx < 3; ++kx) {
        float* dst = din + in_off + ky * st.in_row + kx * 32;
        const int j = 2 * (ky * 3 + kx);
        _mm512_storeu_ps(dst, _mm512_add_ps(_mm512_loadu_ps(dst), acc[j]));
        _mm512_storeu_ps(dst + 16, _mm512_add_ps(_mm512_loadu_ps(dst + 16), acc[j + 1]));
      }
    }
  });
}
#endif  // __AVX512F__

// Which kernels a shape runs: the AVX-512 tiles need float, 32 output channels and 1 or
// 32 input channels.
template <typename T>
bool UseTiles(const PaddedConvShape& s) {
#if defined(__AVX512F__)
  return std::is_same_v<T, float> && s.out_ch == 32 && (s.in_ch == 1 || s.in_ch == 32);
#else
  (void)s;
  return false;
#endif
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
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      if (s.in_ch == 1) {
        ForwardAvx512<1>(s, in, forward_w, bias, out);
      } else {
        ForwardAvx512<32>(s, in, forward_w, bias, out);
      }
      return;
    }
  }
#endif
  ForwardGeneric(s, in, forward_w, bias, out);
}

template <typename T>
void Conv3x3S2EluBackward(const PaddedConvShape& s, const T* in, const T* out, const T* dout,
                          const T* backward_w, T* dweight, T* dbias, T* din, T* scratch) {
  const int ci = s.in_ch, co = s.out_ch;
  T* dz = scratch;                // [pixels][out]
  T* dwt = dz + s.pixels() * co;  // [tap][in][out]
  // dz = dout * elu'(out), elu' = out > 0 ? 1 : out + 1; dbias += sum of dz.
  ForEachPixel(s, [&](size_t q, ptrdiff_t, ptrdiff_t out_off) {
    const T* y = out + out_off;
    const T* g = dout + out_off;
    T* d = dz + q * co;
    for (int k = 0; k < co; ++k) d[k] = y[k] > T(0) ? g[k] : g[k] * (y[k] + T(1));
    for (int k = 0; k < co; ++k) dbias[k] += d[k];
  });
  std::fill(dwt, dwt + s.weight_size(), T(0));
  bool tiled = false;
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      tiled = true;
      if (s.in_ch == 1) {
        WeightGradAvx512<1>(s, in, dz, dwt);
      } else {
        WeightGradAvx512<32>(s, in, dz, dwt);
        if (din != nullptr) DataGradAvx512(s, dz, backward_w, din);
      }
      // (din for one input channel, the observation, is never needed by the network;
      // it runs the plain loops below.)
      if (din != nullptr && s.in_ch == 1) DataGradGeneric(s, dz, backward_w, din);
    }
  }
#endif
  if (!tiled) {
    WeightGradGeneric(s, in, dz, dwt);
    if (din != nullptr) DataGradGeneric(s, dz, backward_w, din);
  }
  for (int k = 0; k < co; ++k) {
    for (int c = 0; c < ci; ++c) {
      for (int t = 0; t < 9; ++t) {
        dweight[(static_cast<ptrdiff_t>(k) * ci + c) * 9 + t] +=
            dwt[(static_cast<ptrdiff_t>(t) * ci + c) * co + k];
      }
    }
  }
}

#define DEEPIG_NN_INSTANTIATE_CONV3X3S2(T)                                                        \
  template void PackConv3x3S2Weights<T>(const PaddedConvShape&, const T*, T*, T*);                \
  template void Conv3x3S2EluForward<T>(const PaddedConvShape&, const T*, const T*, const T*, T*); \
  template void Conv3x3S2EluBackward<T>(const PaddedConvShape&, const T*, const T*, const T*,     \
                                        const T*, T*, T*, T*, T*);

DEEPIG_NN_INSTANTIATE_CONV3X3S2(float)
DEEPIG_NN_INSTANTIATE_CONV3X3S2(double)

#undef DEEPIG_NN_INSTANTIATE_CONV3X3S2

}  // namespace deepig::nn
