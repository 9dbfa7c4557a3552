// Explicit forward / backward kernels of the MR-A3C network's layers (llm.c style),
// for float (training, acting) and double (gradient checks).
//
// Conventions:
//  * Every buffer is a dense row-major array; nothing is allocated (scratch is passed in).
//  * Backward functions ADD into every gradient buffer they are given (parameter and
//    input gradients alike, as in llm.c): callers zero them first. An input-gradient
//    pointer may be nullptr when that gradient is not needed.
//  * Convolution activations are stored channel-major across the batch, [C][B][H][W]
//    ("CBHW"): a batched convolution is then one GEMM per chunk of samples, with no
//    reordering between layers. For one channel (the observation) CBHW is the usual
//    batch-major [B][H][W].
#ifndef DEEPIG_NN_LAYERS_H_
#define DEEPIG_NN_LAYERS_H_

#include <cstddef>

namespace deepig::nn {

// ---------------------------------------------------------------------------------------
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

// in [in_ch][batch][in_h][in_w] -> out [out_ch][batch][out_h][out_w] (CBHW).
template <typename T>
void Conv2dForward(const ConvShape& s, const T* in, const T* weight, const T* bias, T* out, T* col);

// dweight += dL/dweight, dbias += dL/dbias, din += dL/din (din may be nullptr).
template <typename T>
void Conv2dBackward(const ConvShape& s, const T* in, const T* weight, const T* dout, T* dweight,
                    T* dbias, T* din, T* col);

// ---------------------------------------------------------------------------------------
// out[j] += sum_i a[i][j] for a [rows][n], adding row after row (the bias gradients: the
// result does not depend on where the buffers lie).
template <typename T>
void AddColumnSums(int rows, int n, const T* a, T* out);

// ---------------------------------------------------------------------------------------
// ELU with alpha = 1: out = x > 0 ? x : expm1(x). `out` may alias `in`.
template <typename T>
void EluForward(size_t n, const T* in, T* out);

// din += dout * elu'(x), computed from the forward's output (elu' = out > 0 ? 1 : out + 1).
// din must not alias dout.
template <typename T>
void EluBackward(size_t n, const T* out, const T* dout, T* din);

// ---------------------------------------------------------------------------------------
// Linear (PyTorch nn.Linear): out [batch][out_f] = in [batch][in_f] * weight^T + bias,
// weight [out_f][in_f], bias [out_f].
template <typename T>
void LinearForward(int batch, int in_f, int out_f, const T* in, const T* weight, const T* bias,
                   T* out);

// dweight += dout^T in, dbias += colsum(dout), din += dout weight (din may be nullptr).
template <typename T>
void LinearBackward(int batch, int in_f, int out_f, const T* in, const T* weight, const T* dout,
                    T* dweight, T* dbias, T* din);

// ---------------------------------------------------------------------------------------
// LSTMCell (PyTorch nn.LSTMCell, gate order input, forget, cell, output):
//   z = x W_ih^T + b_ih + h W_hh^T + b_hh            [batch][4 hidden]
//   i = sigmoid(z_i), f = sigmoid(z_f), g = tanh(z_g), o = sigmoid(z_o)
//   c_out = f * c + i * g;  h_out = o * tanh(c_out)
// w_ih [4 hidden][in_f], w_hh [4 hidden][hidden], b_ih, b_hh [4 hidden].
// Caches gates [batch][4 hidden] (after their nonlinearities, order i, f, g, o) and
// tanh_c [batch][hidden] = tanh(c_out) for the backward.
template <typename T>
void LstmCellForward(int batch, int in_f, int hidden, const T* x, const T* h, const T* c,
                     const T* w_ih, const T* w_hh, const T* b_ih, const T* b_hh, T* h_out, T* c_out,
                     T* gates, T* tanh_c);

// Given dh_out, dc_out (either may be nullptr = zero): adds the weight / bias gradients
// and dx, dh, dc (each may be nullptr). dgates is scratch [batch][4 hidden].
template <typename T>
void LstmCellBackward(int batch, int in_f, int hidden, const T* x, const T* h, const T* c,
                      const T* w_ih, const T* w_hh, const T* gates, const T* tanh_c,
                      const T* dh_out, const T* dc_out, T* dw_ih, T* dw_hh, T* db_ih, T* db_hh,
                      T* dx, T* dh, T* dc, T* dgates);

// The two halves of the cell without its GEMMs, for callers that compute the products
// themselves (actor_critic.cc, with packed weights):
//  * PointwiseForward: `gates` holds z without biases on entry, [batch][4 hidden]; adds
//    the biases and leaves the gates after their nonlinearities; writes h_out, c_out,
//    tanh_c. LstmCellForward = the two products + this.
//  * PointwiseBackward: writes dgates = dL/dz (overwrites) and adds dL/dc into dc (may be
//    nullptr) from dh_out, dc_out (either may be nullptr = zero); dc and dgates must not
//    overlap each other or the inputs. LstmCellBackward = this + the products with dgates.
template <typename T>
void LstmCellPointwiseForward(int batch, int hidden, const T* c, const T* b_ih, const T* b_hh,
                              T* gates, T* h_out, T* c_out, T* tanh_c);

template <typename T>
void LstmCellPointwiseBackward(int batch, int hidden, const T* c, const T* gates, const T* tanh_c,
                               const T* dh_out, const T* dc_out, T* dc, T* dgates);

// ---------------------------------------------------------------------------------------
// Log-softmax over the last dimension of [batch][n]. `out` may alias `in`.
template <typename T>
void LogSoftmaxForward(int batch, int n, const T* in, T* out);

// din += dout - softmax * rowsum(dout), from the forward's output (log-probabilities).
// din must not alias dout.
template <typename T>
void LogSoftmaxBackward(int batch, int n, const T* out, const T* dout, T* din);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_LAYERS_H_
