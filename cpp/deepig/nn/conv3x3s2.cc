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

// ELU (alpha 1) of 16 floats: x > 0 ? x : expm1(x), with expm1 of min(x, 0) computed as
// layers.cc's scalar Expm1NonPositive does (same reduction, polynomial and operation
// order, so the same rounding): x = n ln2 + r, expm1(x) = 2^n expm1(r) + (2^n - 1).
inline __m512 EluAvx512(__m512 x) {
  const __m512 neg = _mm512_min_ps(x, _mm512_setzero_ps());  // NaN x gives 0: pos keeps NaN
  const __m512 pos = _mm512_sub_ps(x, neg);
  const __m512 z = _mm512_max_ps(neg, _mm512_set1_ps(-87.0f));
  const __m512 nf = _mm512_roundscale_ps(_mm512_mul_ps(z, _mm512_set1_ps(1.44269504f)),
                                         _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m512 r = _mm512_sub_ps(_mm512_sub_ps(z, _mm512_mul_ps(nf, _mm512_set1_ps(0.693359375f))),
                                 _mm512_mul_ps(nf, _mm512_set1_ps(-2.12194440e-4f)));
  __m512 q =
      _mm512_add_ps(_mm512_set1_ps(1.0f / 720), _mm512_mul_ps(r, _mm512_set1_ps(1.0f / 5040)));
  q = _mm512_add_ps(_mm512_set1_ps(1.0f / 120), _mm512_mul_ps(r, q));
  q = _mm512_add_ps(_mm512_set1_ps(1.0f / 24), _mm512_mul_ps(r, q));
  q = _mm512_add_ps(_mm512_set1_ps(1.0f / 6), _mm512_mul_ps(r, q));
  q = _mm512_add_ps(_mm512_set1_ps(0.5f), _mm512_mul_ps(r, q));
  const __m512 p = _mm512_add_ps(r, _mm512_mul_ps(_mm512_mul_ps(r, r), q));
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 two_n = _mm512_scalef_ps(one, nf);
  const __m512 em1 = _mm512_add_ps(_mm512_mul_ps(two_n, p), _mm512_sub_ps(two_n, one));
  return _mm512_add_ps(pos, em1);
}

using FwdTileFn = void (*)(const float* in, ptrdiff_t in_row, const float* wf, const float* bias,
                           float* out, ptrdiff_t out_row);

// A tile of RY x RX output pixels (ELU applied before the store); `in` points at the window of its
// top-left pixel, `out` at that pixel's output. Pixel (ry, rx) reads in + 2 ry in_row + 2 rx CIN.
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
      _mm512_storeu_ps(o + rx * 32, EluAvx512(a0[ry * RX + rx]));
      _mm512_storeu_ps(o + rx * 32 + 16, EluAvx512(a1[ry * RX + rx]));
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
      }
    }
  }
}

// Window offsets (into the padded input) of pixels q0 .. q0 + m - 1; (b, y, x) is q0's
// position and advances past the last one.
struct PixelCursor {
  const PaddedConvShape& s;
  Strides st;
  int b = 0, y = 0, x = 0;
  explicit PixelCursor(const PaddedConvShape& shape) : s(shape), st(shape) {}
  void Fill(int m, ptrdiff_t* off) {
    const int oh = s.out_h(), ow = s.out_w();
    for (int i = 0; i < m; ++i) {
      off[i] = b * st.in_img + 2 * y * st.in_row + 2 * x * s.in_ch;
      if (++x == ow) {
        x = 0;
        if (++y == oh) {
          y = 0;
          ++b;
        }
      }
    }
  }
};

// Pixels per pass of the weight-gradient kernels: their dz and windows stay in L1.
constexpr int kWgradChunk = 48;

// dwt [tap][1][32] += sum_q window(q) x dz(q) for one input channel (the observation):
// the 9 taps x 32 outputs in 18 accumulators.
void WeightGradAvx512In1(const PaddedConvShape& s, const float* in, const float* dz, float* dwt) {
  const Strides st(s);
  PixelCursor cur(s);
  ptrdiff_t off[kWgradChunk];
  const size_t n = s.pixels();
  __m512 a0[9], a1[9];
#pragma GCC unroll 9
  for (int t = 0; t < 9; ++t) {
    a0[t] = _mm512_loadu_ps(dwt + t * 32);
    a1[t] = _mm512_loadu_ps(dwt + t * 32 + 16);
  }
  for (size_t q0 = 0; q0 < n; q0 += kWgradChunk) {
    const int m = static_cast<int>(std::min<size_t>(kWgradChunk, n - q0));
    cur.Fill(m, off);
    const float* d = dz + q0 * 32;
    for (int i = 0; i < m; ++i) {
      const __m512 d0 = _mm512_loadu_ps(d + i * 32), d1 = _mm512_loadu_ps(d + i * 32 + 16);
#pragma GCC unroll 3
      for (int ky = 0; ky < 3; ++ky) {
        const float* p = in + off[i] + ky * st.in_row;
#pragma GCC unroll 3
        for (int kx = 0; kx < 3; ++kx) {
          const __m512 v = _mm512_set1_ps(p[kx]);
          a0[ky * 3 + kx] = _mm512_fmadd_ps(v, d0, a0[ky * 3 + kx]);
          a1[ky * 3 + kx] = _mm512_fmadd_ps(v, d1, a1[ky * 3 + kx]);
        }
      }
    }
  }
#pragma GCC unroll 9
  for (int t = 0; t < 9; ++t) {
    _mm512_storeu_ps(dwt + t * 32, a0[t]);
    _mm512_storeu_ps(dwt + t * 32 + 16, a1[t]);
  }
}

// dwb [32 out][tap][32 in] += sum_q dz(q) x window(q) for 32 input channels. A tile is 4
// output channels x one kernel row (3 taps x 32 inputs, 96 contiguous floats of the
// window): per pixel 6 vector loads and 4 broadcasts feed 24 FMAs.
void WeightGradAvx512In32(const PaddedConvShape& s, const float* in, const float* dz, float* dwb) {
  const Strides st(s);
  PixelCursor cur(s);
  ptrdiff_t off[kWgradChunk];
  const size_t n = s.pixels();
  for (size_t q0 = 0; q0 < n; q0 += kWgradChunk) {
    const int m = static_cast<int>(std::min<size_t>(kWgradChunk, n - q0));
    cur.Fill(m, off);
    const float* d = dz + q0 * 32;
    for (int ky = 0; ky < 3; ++ky) {
      for (int k0 = 0; k0 < 32; k0 += 4) {
        __m512 acc[4][6];
#pragma GCC unroll 4
        for (int k = 0; k < 4; ++k) {
#pragma GCC unroll 6
          for (int j = 0; j < 6; ++j) {
            acc[k][j] = _mm512_loadu_ps(dwb + (k0 + k) * 288 + ky * 96 + 16 * j);
          }
        }
        for (int i = 0; i < m; ++i) {
          const float* p = in + off[i] + ky * st.in_row;
          const float* g = d + i * 32 + k0;
          __m512 v[6];
#pragma GCC unroll 6
          for (int j = 0; j < 6; ++j) v[j] = _mm512_loadu_ps(p + 16 * j);
#pragma GCC unroll 4
          for (int k = 0; k < 4; ++k) {
            const __m512 gk = _mm512_set1_ps(g[k]);
#pragma GCC unroll 6
            for (int j = 0; j < 6; ++j) acc[k][j] = _mm512_fmadd_ps(gk, v[j], acc[k][j]);
          }
        }
#pragma GCC unroll 4
        for (int k = 0; k < 4; ++k) {
#pragma GCC unroll 6
          for (int j = 0; j < 6; ++j) {
            _mm512_storeu_ps(dwb + (k0 + k) * 288 + ky * 96 + 16 * j, acc[k][j]);
          }
        }
      }
    }
  }
}

// din (window rows) += backward_w^T dz for 32 input channels. A tile is P <= 4 pixels x
// one kernel row (3 taps x 32 inputs = 6 vectors): per output channel 6 weight loads and
// P broadcasts feed 6 P FMAs. Kernel rows are the outer loop, so one row's weights (12
// KiB) stay in L1 across all pixels.
template <int P>
void DataGradTile(const float* dz, const float* wb_row, float* const* dst) {
  __m512 acc[P][6];
#pragma GCC unroll 4
  for (int p = 0; p < P; ++p) {
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) acc[p][j] = _mm512_setzero_ps();
  }
  for (int k = 0; k < 32; ++k) {
    const float* w = wb_row + k * 288;
    __m512 v[6];
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) v[j] = _mm512_loadu_ps(w + 16 * j);
#pragma GCC unroll 4
    for (int p = 0; p < P; ++p) {
      const __m512 g = _mm512_set1_ps(dz[p * 32 + k]);
#pragma GCC unroll 6
      for (int j = 0; j < 6; ++j) acc[p][j] = _mm512_fmadd_ps(g, v[j], acc[p][j]);
    }
  }
  // In pixel order: neighbouring windows overlap by one column.
#pragma GCC unroll 4
  for (int p = 0; p < P; ++p) {
#pragma GCC unroll 6
    for (int j = 0; j < 6; ++j) {
      float* o = dst[p] + 16 * j;
      _mm512_storeu_ps(o, _mm512_add_ps(_mm512_loadu_ps(o), acc[p][j]));
    }
  }
}

void DataGradAvx512(const PaddedConvShape& s, const float* dz, const float* wb, float* din) {
  const Strides st(s);
  const size_t n = s.pixels();
  constexpr int kP = 4;
  for (int ky = 0; ky < 3; ++ky) {
    PixelCursor cur(s);
    ptrdiff_t off[kP];
    float* dst[kP];
    for (size_t q0 = 0; q0 < n; q0 += kP) {
      const int m = static_cast<int>(std::min<size_t>(kP, n - q0));
      cur.Fill(m, off);
      for (int i = 0; i < m; ++i) dst[i] = din + off[i] + ky * st.in_row;
      const float* d = dz + q0 * 32;
      const float* w = wb + ky * 96;
      switch (m) {
        case 4:
          DataGradTile<4>(d, w, dst);
          break;
        case 3:
          DataGradTile<3>(d, w, dst);
          break;
        case 2:
          DataGradTile<2>(d, w, dst);
          break;
        default:
          DataGradTile<1>(d, w, dst);
          break;
      }
    }
  }
}
#endif  // __AVX512F__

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
                          const T* backward_w, T* dweight_acc, T* dbias, T* din, T* scratch) {
  const int co = s.out_ch;
  T* dz = scratch;                // [pixels][out]
  T* dwt = dz + s.pixels() * co;  // [tap][in][out], for the plain loops and one input channel
  // dz = dout * elu'(out), elu' = out > 0 ? 1 : out + 1; dbias += sum of dz.
  ForEachPixel(s, [&](size_t q, ptrdiff_t, ptrdiff_t out_off) {
    const T* y = out + out_off;
    const T* g = dout + out_off;
    T* d = dz + q * co;
    for (int k = 0; k < co; ++k) d[k] = y[k] > T(0) ? g[k] : g[k] * (y[k] + T(1));
    for (int k = 0; k < co; ++k) dbias[k] += d[k];
  });
#if defined(__AVX512F__)
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      if (s.in_ch == 1) {
        std::fill(dwt, dwt + s.weight_size(), T(0));
        WeightGradAvx512In1(s, in, dz, dwt);
        AddTapMajor(s, dwt, dweight_acc);
        // (din of the observation is never needed by the network: plain loops.)
        if (din != nullptr) DataGradGeneric(s, dz, backward_w, din);
      } else {
        WeightGradAvx512In32(s, in, dz, dweight_acc);
        if (din != nullptr) DataGradAvx512(s, dz, backward_w, din);
      }
      return;
    }
  }
#endif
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
