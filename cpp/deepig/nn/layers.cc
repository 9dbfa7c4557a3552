#include "deepig/nn/layers.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "deepig/nn/eigen_maps.h"

namespace deepig::nn {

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

// (Eigen's vectorised column sums peel according to the destination's alignment, so
// their rounding would depend on where the caller's buffer lies: plain loops.)
template <typename T>
void AddColumnSums(int rows, int n, const T* a, T* out) {
  for (int i = 0; i < rows; ++i) {
    const T* r = a + static_cast<size_t>(i) * n;
    for (int j = 0; j < n; ++j) out[j] += r[j];
  }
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

// ---------------------------------------------------------------------------------------
#define DEEPIG_NN_INSTANTIATE_LAYERS(T)                                                         \
  template void AddColumnSums<T>(int, int, const T*, T*);                                       \
  template void AddTransposedProduct<T>(int, int, int, const T*, const T*, T*);                 \
  template void EluForward<T>(size_t, const T*, T*);                                            \
  template void EluBackward<T>(size_t, const T*, const T*, T*);                                 \
  template void LinearForward<T>(int, int, int, const T*, const T*, const T*, T*);              \
  template void LinearBackward<T>(int, int, int, const T*, const T*, const T*, T*, T*, T*);     \
  template void LstmCellPointwiseForward<T>(int, int, const T*, const T*, const T*, T*, T*, T*, \
                                            T*);                                                \
  template void LstmCellPointwiseBackward<T>(int, int, const T*, const T*, const T*, const T*,  \
                                             const T*, T*, T*);                                 \
  template void LogSoftmaxForward<T>(int, int, const T*, T*);

DEEPIG_NN_INSTANTIATE_LAYERS(float)
DEEPIG_NN_INSTANTIATE_LAYERS(double)

#undef DEEPIG_NN_INSTANTIATE_LAYERS

}  // namespace deepig::nn
