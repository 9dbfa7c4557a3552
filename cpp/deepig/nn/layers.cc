#include "deepig/nn/layers.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

namespace deepig::nn {

namespace {

template <typename T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename T>
using MapMat = Eigen::Map<RowMat<T>>;
template <typename T>
using CMapMat = Eigen::Map<const RowMat<T>>;
template <typename T>
using MapMatS = Eigen::Map<RowMat<T>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename T>
using CMapMatS = Eigen::Map<const RowMat<T>, Eigen::Unaligned, Eigen::OuterStride<>>;
template <typename T>
using MapVec = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, 1>>;
template <typename T>
using CMapVec = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>;

// Target size of one im2col chunk (elements): a few samples of the wide layers stay in
// L2 while the narrow deep layers still batch many samples into one GEMM.
constexpr size_t kColBudget = size_t{1} << 17;

// Output columns [lo, hi) whose input column ox * stride - pad + k lies in [0, n).
inline void ValidRange(int out_n, int in_n, int stride, int pad, int k, int* lo, int* hi) {
  int a = 0;
  while (a < out_n && a * stride - pad + k < 0) ++a;
  int b = out_n;
  while (b > a && (b - 1) * stride - pad + k >= in_n) --b;
  *lo = a;
  *hi = b;
}

// col [K][nb * oh * ow] for samples [b0, b0 + nb) of `in` (CBHW).
template <typename T>
void Im2ColGeneric(const ConvShape& s, const T* in, int b0, int nb, T* col) {
  const int oh = s.out_h(), ow = s.out_w();
  const size_t ohw = static_cast<size_t>(oh) * ow;
  const size_t ncols = ohw * nb;
  const size_t in_hw = static_cast<size_t>(s.in_h) * s.in_w;
  size_t r = 0;
  for (int ci = 0; ci < s.in_ch; ++ci) {
    for (int ky = 0; ky < s.kernel; ++ky) {
      int y_lo, y_hi;
      ValidRange(oh, s.in_h, s.stride, s.pad, ky, &y_lo, &y_hi);
      for (int kx = 0; kx < s.kernel; ++kx, ++r) {
        int x_lo, x_hi;
        ValidRange(ow, s.in_w, s.stride, s.pad, kx, &x_lo, &x_hi);
        T* row = col + r * ncols;
        for (int b = 0; b < nb; ++b) {
          const T* src = in + (static_cast<size_t>(ci) * s.batch + b0 + b) * in_hw;
          T* dst = row + b * ohw;
          for (int oy = 0; oy < oh; ++oy) {
            T* d = dst + static_cast<size_t>(oy) * ow;
            if (oy < y_lo || oy >= y_hi) {
              std::fill(d, d + ow, T(0));
              continue;
            }
            const T* srow = src + static_cast<size_t>(oy * s.stride - s.pad + ky) * s.in_w;
            const int off = kx - s.pad;
            for (int ox = 0; ox < x_lo; ++ox) d[ox] = T(0);
            for (int ox = x_lo; ox < x_hi; ++ox) d[ox] = srow[ox * s.stride + off];
            for (int ox = x_hi; ox < ow; ++ox) d[ox] = T(0);
          }
        }
      }
    }
  }
}

// din (CBHW) += col2im(col) for samples [b0, b0 + nb).
template <typename T>
void Col2ImAddGeneric(const ConvShape& s, const T* col, int b0, int nb, T* din) {
  const int oh = s.out_h(), ow = s.out_w();
  const size_t ohw = static_cast<size_t>(oh) * ow;
  const size_t ncols = ohw * nb;
  const size_t in_hw = static_cast<size_t>(s.in_h) * s.in_w;
  size_t r = 0;
  for (int ci = 0; ci < s.in_ch; ++ci) {
    for (int ky = 0; ky < s.kernel; ++ky) {
      int y_lo, y_hi;
      ValidRange(oh, s.in_h, s.stride, s.pad, ky, &y_lo, &y_hi);
      for (int kx = 0; kx < s.kernel; ++kx, ++r) {
        int x_lo, x_hi;
        ValidRange(ow, s.in_w, s.stride, s.pad, kx, &x_lo, &x_hi);
        const T* row = col + r * ncols;
        for (int b = 0; b < nb; ++b) {
          T* dst = din + (static_cast<size_t>(ci) * s.batch + b0 + b) * in_hw;
          const T* src = row + b * ohw;
          for (int oy = y_lo; oy < y_hi; ++oy) {
            const T* d = src + static_cast<size_t>(oy) * ow;
            T* drow = dst + static_cast<size_t>(oy * s.stride - s.pad + ky) * s.in_w;
            const int off = kx - s.pad;
            for (int ox = x_lo; ox < x_hi; ++ox) drow[ox * s.stride + off] += d[ox];
          }
        }
      }
    }
  }
}

// The network's shape, 3x3 / stride 2 / padding 1, with one pass over each input row per
// (channel, ky) that fills the three kx rows of the im2col matrix. Output column ox reads
// input columns 2 ox - 1, 2 ox, 2 ox + 1; only the first (ox = 0) and possibly the last
// (2 ox + 1 = in_w) are padding, and rows likewise.
inline bool IsK3S2P1(const ConvShape& s) { return s.kernel == 3 && s.stride == 2 && s.pad == 1; }

template <typename T>
void Im2ColK3S2P1(const ConvShape& s, const T* in, int b0, int nb, T* col) {
  const int oh = s.out_h(), ow = s.out_w(), iw = s.in_w;
  const size_t ohw = static_cast<size_t>(oh) * ow;
  const size_t ncols = ohw * nb;
  const size_t in_hw = static_cast<size_t>(s.in_h) * iw;
  const int ow2 = 2 * (ow - 1) + 1 < iw ? ow : ow - 1;  // columns with 2 ox + 1 inside
  for (int ci = 0; ci < s.in_ch; ++ci) {
    for (int ky = 0; ky < 3; ++ky) {
      T* r0 = col + (static_cast<size_t>(ci) * 9 + ky * 3) * ncols;
      T* r1 = r0 + ncols;
      T* r2 = r1 + ncols;
      for (int b = 0; b < nb; ++b) {
        const T* src = in + (static_cast<size_t>(ci) * s.batch + b0 + b) * in_hw;
        for (int oy = 0; oy < oh; ++oy) {
          const size_t o = b * ohw + static_cast<size_t>(oy) * ow;
          T* d0 = r0 + o;
          T* d1 = r1 + o;
          T* d2 = r2 + o;
          const int iy = 2 * oy - 1 + ky;
          if (iy < 0 || iy >= s.in_h) {
            std::fill(d0, d0 + ow, T(0));
            std::fill(d1, d1 + ow, T(0));
            std::fill(d2, d2 + ow, T(0));
            continue;
          }
          const T* row = src + static_cast<size_t>(iy) * iw;
          d0[0] = T(0);
          for (int ox = 1; ox < ow; ++ox) d0[ox] = row[2 * ox - 1];
          for (int ox = 0; ox < ow; ++ox) d1[ox] = row[2 * ox];
          for (int ox = 0; ox < ow2; ++ox) d2[ox] = row[2 * ox + 1];
          if (ow2 < ow) d2[ow - 1] = T(0);
        }
      }
    }
  }
}

template <typename T>
void Col2ImAddK3S2P1(const ConvShape& s, const T* col, int b0, int nb, T* din) {
  const int oh = s.out_h(), ow = s.out_w(), iw = s.in_w;
  const size_t ohw = static_cast<size_t>(oh) * ow;
  const size_t ncols = ohw * nb;
  const size_t in_hw = static_cast<size_t>(s.in_h) * iw;
  const int ow2 = 2 * (ow - 1) + 1 < iw ? ow : ow - 1;
  for (int ci = 0; ci < s.in_ch; ++ci) {
    for (int ky = 0; ky < 3; ++ky) {
      const T* r0 = col + (static_cast<size_t>(ci) * 9 + ky * 3) * ncols;
      const T* r1 = r0 + ncols;
      const T* r2 = r1 + ncols;
      for (int b = 0; b < nb; ++b) {
        T* dst = din + (static_cast<size_t>(ci) * s.batch + b0 + b) * in_hw;
        for (int oy = 0; oy < oh; ++oy) {
          const int iy = 2 * oy - 1 + ky;
          if (iy < 0 || iy >= s.in_h) continue;
          const size_t o = b * ohw + static_cast<size_t>(oy) * ow;
          const T* d0 = r0 + o;
          const T* d1 = r1 + o;
          const T* d2 = r2 + o;
          T* row = dst + static_cast<size_t>(iy) * iw;
          for (int ox = 1; ox < ow; ++ox) row[2 * ox - 1] += d0[ox];
          for (int ox = 0; ox < ow; ++ox) row[2 * ox] += d1[ox];
          for (int ox = 0; ox < ow2; ++ox) row[2 * ox + 1] += d2[ox];
        }
      }
    }
  }
}

template <typename T>
void Im2Col(const ConvShape& s, const T* in, int b0, int nb, T* col) {
  if (IsK3S2P1(s)) {
    Im2ColK3S2P1(s, in, b0, nb, col);
  } else {
    Im2ColGeneric(s, in, b0, nb, col);
  }
}

template <typename T>
void Col2ImAdd(const ConvShape& s, const T* col, int b0, int nb, T* din) {
  if (IsK3S2P1(s)) {
    Col2ImAddK3S2P1(s, col, b0, nb, din);
  } else {
    Col2ImAddGeneric(s, col, b0, nb, din);
  }
}

// c [m][n] += a^T b for a [k][m], b [k][n]: a GEMM, or k rank-1 updates when k is tiny
// (a GEMM with inner dimension 1 or 2 spends its time packing).
template <typename T>
void AddTransposedProduct(int k, int m, int n, const T* a, const T* b, T* c) {
  MapMat<T> cm(c, m, n);
  if (k <= 2) {
    for (int i = 0; i < k; ++i) {
      cm.noalias() += CMapVec<T>(a + static_cast<size_t>(i) * m, m) *
                      CMapVec<T>(b + static_cast<size_t>(i) * n, n).transpose();
    }
  } else {
    cm.noalias() += CMapMat<T>(a, k, m).transpose() * CMapMat<T>(b, k, n);
  }
}

}  // namespace

// (Eigen's vectorised column sums peel according to the destination's alignment, so
// their rounding would depend on where the caller's buffer lies: plain loops.)
template <typename T>
void AddColumnSums(int rows, int n, const T* a, T* out) {
  for (int i = 0; i < rows; ++i) {
    const T* r = a + static_cast<size_t>(i) * n;
    for (int j = 0; j < n; ++j) out[j] += r[j];
  }
}

int ConvShape::chunk() const {
  const size_t per_sample = static_cast<size_t>(col_rows()) * out_h() * out_w();
  size_t c = std::max<size_t>(1, kColBudget / std::max<size_t>(1, per_sample));
  if (max_chunk > 0) c = std::min(c, static_cast<size_t>(max_chunk));
  return static_cast<int>(std::min<size_t>(c, static_cast<size_t>(std::max(batch, 1))));
}

// ---------------------------------------------------------------------------------------
template <typename T>
void Conv2dForward(const ConvShape& s, const T* in, const T* weight, const T* bias, T* out,
                   T* col) {
  const int k_rows = s.col_rows();
  const int ohw = s.out_h() * s.out_w();
  const Eigen::Index ld = static_cast<Eigen::Index>(s.batch) * ohw;
  const int chunk = s.chunk();
  CMapMat<T> w(weight, s.out_ch, k_rows);
  CMapVec<T> b(bias, s.out_ch);
  for (int b0 = 0; b0 < s.batch; b0 += chunk) {
    const int nb = std::min(chunk, s.batch - b0);
    const Eigen::Index n = static_cast<Eigen::Index>(nb) * ohw;
    Im2Col(s, in, b0, nb, col);
    CMapMat<T> c(col, k_rows, n);
    MapMatS<T> o(out + static_cast<size_t>(b0) * ohw, s.out_ch, n, Eigen::OuterStride<>(ld));
    o.noalias() = w * c;
    o.colwise() += b;
  }
}

template <typename T>
void Conv2dBackward(const ConvShape& s, const T* in, const T* weight, const T* dout, T* dweight,
                    T* dbias, T* din, T* col) {
  const int k_rows = s.col_rows();
  const int ohw = s.out_h() * s.out_w();
  const Eigen::Index ld = static_cast<Eigen::Index>(s.batch) * ohw;
  const int chunk = s.chunk();
  CMapMat<T> w(weight, s.out_ch, k_rows);
  MapMat<T> dw(dweight, s.out_ch, k_rows);
  for (int b0 = 0; b0 < s.batch; b0 += chunk) {
    const int nb = std::min(chunk, s.batch - b0);
    const Eigen::Index n = static_cast<Eigen::Index>(nb) * ohw;
    CMapMatS<T> d(dout + static_cast<size_t>(b0) * ohw, s.out_ch, n, Eigen::OuterStride<>(ld));
    MapMat<T> c(col, k_rows, n);
    Im2Col(s, in, b0, nb, col);
    dw.noalias() += d * c.transpose();
    if (din != nullptr) {
      c.noalias() = w.transpose() * d;
      Col2ImAdd(s, col, b0, nb, din);
    }
  }
  MapVec<T> db(dbias, s.out_ch);
  db += CMapMat<T>(dout, s.out_ch, ld).rowwise().sum();
}

// ---------------------------------------------------------------------------------------
// expm1 of x <= 0 in float, branch-free so that the compiler vectorises the ELU loop
// (glibc's expm1f is scalar, and Eigen's packet expm1 evaluates both an exp and a log):
// x = n ln2 + r, |r| <= ln2 / 2, expm1(x) = 2^n expm1(r) + (2^n - 1), with expm1(r) by
// its Taylor series to r^7 (truncation < 1e-8 relative). Within a few ulp of expm1f.
// The clamp to [-87, 0] works on the magnitude bits: float compares would stop GCC from
// vectorising the loop under the default -ftrapping-math.
inline float Expm1NonPositive(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof(b));
  uint32_t mag = b & 0x7fffffffu;
  const uint32_t kMag87 = 0x42AE0000u;  // 87.0f: expm1 is -1 in float below ~-17
  mag = mag < kMag87 ? mag : kMag87;    // (NaN -> -87 too: the caller keeps NaN)
  b = mag | 0x80000000u;
  std::memcpy(&x, &b, sizeof(x));
  const float shifter = 12582912.0f;  // 1.5 * 2^23: adding it rounds to an integer
  const float nf = (x * 1.44269504f + shifter) - shifter;
  const float r = (x - nf * 0.693359375f) - nf * -2.12194440e-4f;
  const float p =
      r +
      r * r *
          (0.5f + r * (1.0f / 6 +
                       r * (1.0f / 24 + r * (1.0f / 120 + r * (1.0f / 720 + r * (1.0f / 5040))))));
  const int32_t bits = (static_cast<int32_t>(nf) + 127) << 23;  // 2^n, n in [-126, 0]
  float s;
  std::memcpy(&s, &bits, sizeof(s));
  return s * p + (s - 1.0f);
}

inline double Expm1NonPositive(double x) { return std::expm1(x); }

template <typename T>
inline T Elu(T x) {
  // x itself for x > 0, +inf and NaN; expm1 of x (clamped inside for float) otherwise, so
  // -inf gives -1. simd.h's vector ELU is the same, lane by lane.
  const T neg = x < T(0) ? x : T(0);
  return x <= T(0) ? Expm1NonPositive(neg) : x;
}

template <typename T>
void EluForward(size_t n, const T* in, T* out) {
  if (in == out) {
    // One pointer: otherwise the compiler's overlap check sends in-place calls (the
    // network's) to its scalar fallback.
    for (size_t i = 0; i < n; ++i) out[i] = Elu(out[i]);
  } else {
    for (size_t i = 0; i < n; ++i) out[i] = Elu(in[i]);
  }
}

template <typename T>
void EluBackward(size_t n, const T* out, const T* dout, T* din) {
  for (size_t i = 0; i < n; ++i) {
    const T y = out[i];
    din[i] += y > T(0) ? dout[i] : dout[i] * (y + T(1));
  }
}

// ---------------------------------------------------------------------------------------
template <typename T>
void LinearForward(int batch, int in_f, int out_f, const T* in, const T* weight, const T* bias,
                   T* out) {
  MapMat<T> y(out, batch, out_f);
  y.noalias() = CMapMat<T>(in, batch, in_f) * CMapMat<T>(weight, out_f, in_f).transpose();
  y.rowwise() += CMapVec<T>(bias, out_f).transpose();
}

template <typename T>
void LinearBackward(int batch, int in_f, int out_f, const T* in, const T* weight, const T* dout,
                    T* dweight, T* dbias, T* din) {
  CMapMat<T> d(dout, batch, out_f);
  AddTransposedProduct(batch, out_f, in_f, dout, in, dweight);
  AddColumnSums(batch, out_f, dout, dbias);
  if (din != nullptr) {
    MapMat<T>(din, batch, in_f).noalias() += d * CMapMat<T>(weight, out_f, in_f);
  }
}

// ---------------------------------------------------------------------------------------
template <typename T>
void LstmCellForward(int batch, int in_f, int hidden, const T* x, const T* h, const T* c,
                     const T* w_ih, const T* w_hh, const T* b_ih, const T* b_hh, T* h_out, T* c_out,
                     T* gates, T* tanh_c) {
  const int g4 = 4 * hidden;
  MapMat<T> z(gates, batch, g4);
  z.noalias() = CMapMat<T>(x, batch, in_f) * CMapMat<T>(w_ih, g4, in_f).transpose();
  z.noalias() += CMapMat<T>(h, batch, hidden) * CMapMat<T>(w_hh, g4, hidden).transpose();
  LstmCellPointwiseForward(batch, hidden, c, b_ih, b_hh, gates, h_out, c_out, tanh_c);
}

template <typename T>
void LstmCellPointwiseForward(int batch, int hidden, const T* c, const T* b_ih, const T* b_hh,
                              T* gates, T* h_out, T* c_out, T* tanh_c) {
  const int g4 = 4 * hidden;
  MapMat<T> z(gates, batch, g4);
  z.rowwise() += CMapVec<T>(b_ih, g4).transpose();  // (a sum of the two would be a
  z.rowwise() += CMapVec<T>(b_hh, g4).transpose();  // heap temporary)
  // Nonlinearities: sigmoid on i, f (first 2H columns) and o (last H), tanh on g.
  auto zi_f = z.leftCols(2 * hidden).array();
  zi_f = zi_f.logistic();
  auto zg = z.middleCols(2 * hidden, hidden).array();
  zg = zg.tanh();
  auto zo = z.rightCols(hidden).array();
  zo = zo.logistic();
  for (int b = 0; b < batch; ++b) {
    const T* gi = gates + static_cast<size_t>(b) * g4;
    const T* gf = gi + hidden;
    const T* gg = gf + hidden;
    const size_t row = static_cast<size_t>(b) * hidden;
    const T* cb = c + row;
    T* co = c_out + row;
    for (int j = 0; j < hidden; ++j) co[j] = gf[j] * cb[j] + gi[j] * gg[j];
  }
  MapMat<T> tc(tanh_c, batch, hidden);
  tc.array() = CMapMat<T>(c_out, batch, hidden).array().tanh();
  MapMat<T>(h_out, batch, hidden).array() = z.rightCols(hidden).array() * tc.array();
}

// One robot's row of LstmCellPointwiseBackward: restrict pointers, so that the loop
// vectorises.
template <typename T>
void LstmRowBackward(int hidden, const T* __restrict c, const T* __restrict gates,
                     const T* __restrict tanh_c, const T* __restrict dh_out,
                     const T* __restrict dc_out, T* __restrict dc, T* __restrict dgates) {
  const T* gi = gates;
  const T* gf = gi + hidden;
  const T* gg = gf + hidden;
  const T* go = gg + hidden;
  T* di = dgates;
  T* df = di + hidden;
  T* dg = df + hidden;
  T* dgo = dg + hidden;
  for (int j = 0; j < hidden; ++j) {
    const T dho = dh_out[j];
    const T dct = dc_out[j] + dho * go[j] * (T(1) - tanh_c[j] * tanh_c[j]);
    dgo[j] = dho * tanh_c[j] * go[j] * (T(1) - go[j]);
    di[j] = dct * gg[j] * gi[j] * (T(1) - gi[j]);
    df[j] = dct * c[j] * gf[j] * (T(1) - gf[j]);
    dg[j] = dct * gi[j] * (T(1) - gg[j] * gg[j]);
    dc[j] += dct * gf[j];
  }
}

template <typename T>
void LstmCellPointwiseBackward(int batch, int hidden, const T* c, const T* gates, const T* tanh_c,
                               const T* dh_out, const T* dc_out, T* dc, T* dgates) {
  const int g4 = 4 * hidden;
  // A missing gradient is a row of zeros (a missing dc receives into a discarded row): one
  // row kernel serves every case, the trainer's (everything given) without any buffer.
  std::vector<T> zeros, sink;
  if (dh_out == nullptr || dc_out == nullptr) zeros.assign(static_cast<size_t>(hidden), T(0));
  if (dc == nullptr) sink.resize(static_cast<size_t>(hidden));
  for (int b = 0; b < batch; ++b) {
    const size_t row = static_cast<size_t>(b) * hidden;
    LstmRowBackward(hidden, c + row, gates + static_cast<size_t>(b) * g4, tanh_c + row,
                    dh_out != nullptr ? dh_out + row : zeros.data(),
                    dc_out != nullptr ? dc_out + row : zeros.data(),
                    dc != nullptr ? dc + row : sink.data(), dgates + static_cast<size_t>(b) * g4);
  }
}

template <typename T>
void LstmCellBackward(int batch, int in_f, int hidden, const T* x, const T* h, const T* c,
                      const T* w_ih, const T* w_hh, const T* gates, const T* tanh_c,
                      const T* dh_out, const T* dc_out, T* dw_ih, T* dw_hh, T* db_ih, T* db_hh,
                      T* dx, T* dh, T* dc, T* dgates) {
  const int g4 = 4 * hidden;
  LstmCellPointwiseBackward(batch, hidden, c, gates, tanh_c, dh_out, dc_out, dc, dgates);
  CMapMat<T> dz(dgates, batch, g4);
  AddTransposedProduct(batch, g4, in_f, dgates, x, dw_ih);
  AddTransposedProduct(batch, g4, hidden, dgates, h, dw_hh);
  AddColumnSums(batch, g4, dgates, db_ih);
  AddColumnSums(batch, g4, dgates, db_hh);
  if (dx != nullptr) {
    MapMat<T>(dx, batch, in_f).noalias() += dz * CMapMat<T>(w_ih, g4, in_f);
  }
  if (dh != nullptr) {
    MapMat<T>(dh, batch, hidden).noalias() += dz * CMapMat<T>(w_hh, g4, hidden);
  }
}

// ---------------------------------------------------------------------------------------
template <typename T>
void LogSoftmaxForward(int batch, int n, const T* in, T* out) {
  for (int b = 0; b < batch; ++b) {
    const T* x = in + static_cast<size_t>(b) * n;
    T* y = out + static_cast<size_t>(b) * n;
    T mx = x[0];
    for (int j = 1; j < n; ++j) mx = std::max(mx, x[j]);
    T sum = T(0);
    for (int j = 0; j < n; ++j) sum += std::exp(x[j] - mx);
    const T lse = mx + std::log(sum);
    for (int j = 0; j < n; ++j) y[j] = x[j] - lse;
  }
}

template <typename T>
void LogSoftmaxBackward(int batch, int n, const T* out, const T* dout, T* din) {
  for (int b = 0; b < batch; ++b) {
    const T* y = out + static_cast<size_t>(b) * n;
    const T* dy = dout + static_cast<size_t>(b) * n;
    T* dx = din + static_cast<size_t>(b) * n;
    T sum = T(0);
    for (int j = 0; j < n; ++j) sum += dy[j];
    for (int j = 0; j < n; ++j) dx[j] += dy[j] - std::exp(y[j]) * sum;
  }
}

// ---------------------------------------------------------------------------------------
#define DEEPIG_NN_INSTANTIATE_LAYERS(T)                                                            \
  template void Conv2dForward<T>(const ConvShape&, const T*, const T*, const T*, T*, T*);          \
  template void Conv2dBackward<T>(const ConvShape&, const T*, const T*, const T*, T*, T*, T*, T*); \
  template void AddColumnSums<T>(int, int, const T*, T*);                                          \
  template void EluForward<T>(size_t, const T*, T*);                                               \
  template void EluBackward<T>(size_t, const T*, const T*, T*);                                    \
  template void LinearForward<T>(int, int, int, const T*, const T*, const T*, T*);                 \
  template void LinearBackward<T>(int, int, int, const T*, const T*, const T*, T*, T*, T*);        \
  template void LstmCellForward<T>(int, int, int, const T*, const T*, const T*, const T*,          \
                                   const T*, const T*, const T*, T*, T*, T*, T*);                  \
  template void LstmCellBackward<T>(int, int, int, const T*, const T*, const T*, const T*,         \
                                    const T*, const T*, const T*, const T*, const T*, T*, T*, T*,  \
                                    T*, T*, T*, T*, T*);                                           \
  template void LstmCellPointwiseForward<T>(int, int, const T*, const T*, const T*, T*, T*, T*,    \
                                            T*);                                                   \
  template void LstmCellPointwiseBackward<T>(int, int, const T*, const T*, const T*, const T*,     \
                                             const T*, T*, T*);                                    \
  template void LogSoftmaxForward<T>(int, int, const T*, T*);                                      \
  template void LogSoftmaxBackward<T>(int, int, const T*, const T*, T*);

DEEPIG_NN_INSTANTIATE_LAYERS(float)
DEEPIG_NN_INSTANTIATE_LAYERS(double)

#undef DEEPIG_NN_INSTANTIATE_LAYERS

}  // namespace deepig::nn
