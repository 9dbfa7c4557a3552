// Reference layers the network's kernels are tested against (test-only, header-only: not
// compiled into the library): a general Conv2d by im2col and GEMM on channel-major
// (CBHW) tensors, the whole LSTMCell forward and backward, and LogSoftmax's backward,
// written the plain way (PyTorch semantics). conv3x3s2_test, layers_test and
// actor_critic_test compare the fast paths with these, and these with finite differences.
#ifndef DEEPIG_NN_REFERENCE_LAYERS_H_
#define DEEPIG_NN_REFERENCE_LAYERS_H_

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "deepig/nn/eigen_maps.h"
#include "deepig/nn/layers.h"

namespace deepig::nn {

// Conv2d (square kernel, PyTorch semantics: zero padding, cross-correlation).
// weight [out_ch][in_ch][kernel][kernel], bias [out_ch].
struct ConvShape {
  int batch = 1;
  int in_ch = 1;
  int out_ch = 32;
  int in_h = 42;
  int in_w = 42;
  int kernel = 3;
  int stride = 2;
  int pad = 1;
  // Caps the samples per GEMM (0: automatic, about 512 KiB of im2col per chunk).
  int max_chunk = 0;

  int out_h() const { return (in_h + 2 * pad - kernel) / stride + 1; }
  int out_w() const { return (in_w + 2 * pad - kernel) / stride + 1; }
  // Rows of the im2col matrix (= columns of the weight matrix).
  int col_rows() const { return in_ch * kernel * kernel; }
  size_t in_size() const { return static_cast<size_t>(in_ch) * batch * in_h * in_w; }
  size_t out_size() const { return static_cast<size_t>(out_ch) * batch * out_h() * out_w(); }
  size_t weight_size() const { return static_cast<size_t>(out_ch) * col_rows(); }
  // Samples processed per GEMM (the im2col buffer holds this many samples).
  int chunk() const;
  // Elements of the `col` scratch that Conv2dForward / Conv2dBackward need.
  size_t col_size() const { return static_cast<size_t>(col_rows()) * chunk() * out_h() * out_w(); }
};

namespace reference_detail {

// Target size of one im2col chunk (elements): a few samples of the wide layers stay in
// L2 while the narrow deep layers still batch many samples into one GEMM.
inline constexpr size_t kColBudget = size_t{1} << 17;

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
inline void Im2ColGeneric(const ConvShape& s, const T* in, int b0, int nb, T* col) {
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
inline void Col2ImAddGeneric(const ConvShape& s, const T* col, int b0, int nb, T* din) {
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
inline void Im2ColK3S2P1(const ConvShape& s, const T* in, int b0, int nb, T* col) {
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
inline void Col2ImAddK3S2P1(const ConvShape& s, const T* col, int b0, int nb, T* din) {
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
inline void Im2Col(const ConvShape& s, const T* in, int b0, int nb, T* col) {
  if (IsK3S2P1(s)) {
    Im2ColK3S2P1(s, in, b0, nb, col);
  } else {
    Im2ColGeneric(s, in, b0, nb, col);
  }
}

template <typename T>
inline void Col2ImAdd(const ConvShape& s, const T* col, int b0, int nb, T* din) {
  if (IsK3S2P1(s)) {
    Col2ImAddK3S2P1(s, col, b0, nb, din);
  } else {
    Col2ImAddGeneric(s, col, b0, nb, din);
  }
}

}  // namespace reference_detail

inline int ConvShape::chunk() const {
  const size_t per_sample = static_cast<size_t>(col_rows()) * out_h() * out_w();
  size_t c = std::max<size_t>(1, reference_detail::kColBudget / std::max<size_t>(1, per_sample));
  if (max_chunk > 0) c = std::min(c, static_cast<size_t>(max_chunk));
  return static_cast<int>(std::min<size_t>(c, static_cast<size_t>(std::max(batch, 1))));
}

// in [in_ch][batch][in_h][in_w] -> out [out_ch][batch][out_h][out_w] (CBHW).
template <typename T>
inline void Conv2dForward(const ConvShape& s, const T* in, const T* weight, const T* bias, T* out,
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
    reference_detail::Im2Col(s, in, b0, nb, col);
    CMapMat<T> c(col, k_rows, n);
    MapMatS<T> o(out + static_cast<size_t>(b0) * ohw, s.out_ch, n, Eigen::OuterStride<>(ld));
    o.noalias() = w * c;
    o.colwise() += b;
  }
}

template <typename T>
inline void Conv2dBackward(const ConvShape& s, const T* in, const T* weight, const T* dout,
                           T* dweight, T* dbias, T* din, T* col) {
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
    reference_detail::Im2Col(s, in, b0, nb, col);
    dw.noalias() += d * c.transpose();
    if (din != nullptr) {
      c.noalias() = w.transpose() * d;
      reference_detail::Col2ImAdd(s, col, b0, nb, din);
    }
  }
  MapVec<T> db(dbias, s.out_ch);
  db += CMapMat<T>(dout, s.out_ch, ld).rowwise().sum();
}

// LSTMCell (PyTorch nn.LSTMCell, gate order input, forget, cell, output):
//   z = x W_ih^T + b_ih + h W_hh^T + b_hh            [batch][4 hidden]
//   i = sigmoid(z_i), f = sigmoid(z_f), g = tanh(z_g), o = sigmoid(z_o)
//   c_out = f * c + i * g;  h_out = o * tanh(c_out)
// w_ih [4 hidden][in_f], w_hh [4 hidden][hidden], b_ih, b_hh [4 hidden].
// Caches gates [batch][4 hidden] (after their nonlinearities, order i, f, g, o) and
// tanh_c [batch][hidden] = tanh(c_out) for the backward.
template <typename T>
inline void LstmCellForward(int batch, int in_f, int hidden, const T* x, const T* h, const T* c,
                            const T* w_ih, const T* w_hh, const T* b_ih, const T* b_hh, T* h_out,
                            T* c_out, T* gates, T* tanh_c) {
  const int g4 = 4 * hidden;
  MapMat<T> z(gates, batch, g4);
  z.noalias() = CMapMat<T>(x, batch, in_f) * CMapMat<T>(w_ih, g4, in_f).transpose();
  z.noalias() += CMapMat<T>(h, batch, hidden) * CMapMat<T>(w_hh, g4, hidden).transpose();
  LstmCellPointwiseForward(batch, hidden, c, b_ih, b_hh, gates, h_out, c_out, tanh_c);
}

// Given dh_out, dc_out (either may be nullptr = zero): adds the weight / bias gradients
// and dx, dh, dc (each may be nullptr). dgates is scratch [batch][4 hidden].
template <typename T>
inline void LstmCellBackward(int batch, int in_f, int hidden, const T* x, const T* h, const T* c,
                             const T* w_ih, const T* w_hh, const T* gates, const T* tanh_c,
                             const T* dh_out, const T* dc_out, T* dw_ih, T* dw_hh, T* db_ih,
                             T* db_hh, T* dx, T* dh, T* dc, T* dgates) {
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

// din += dout - softmax * rowsum(dout), from the forward's output (log-probabilities).
// din must not alias dout.
template <typename T>
inline void LogSoftmaxBackward(int batch, int n, const T* out, const T* dout, T* din) {
  for (int b = 0; b < batch; ++b) {
    const T* y = out + static_cast<size_t>(b) * n;
    const T* dy = dout + static_cast<size_t>(b) * n;
    T* dx = din + static_cast<size_t>(b) * n;
    T sum = T(0);
    for (int j = 0; j < n; ++j) sum += dy[j];
    for (int j = 0; j < n; ++j) dx[j] += dy[j] - std::exp(y[j]) * sum;
  }
}

}  // namespace deepig::nn

#endif  // DEEPIG_NN_REFERENCE_LAYERS_H_
