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
// c [m][n] += a^T b for a [k][m], b [k][n]: a GEMM, or k rank-1 updates when k is tiny
// (a GEMM with inner dimension 1 or 2 spends its time packing).
template <typename T>
void AddTransposedProduct(int k, int m, int n, const T* a, const T* b, T* c);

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
// The two halves of the cell without its GEMMs, for callers that compute the products
// themselves (actor_critic.cc, with packed weights):
//  * PointwiseForward: `gates` holds z without biases on entry, [batch][4 hidden]; adds
//    the biases and leaves the gates after their nonlinearities; writes h_out, c_out,
//    tanh_c. reference_layers.h's LstmCellForward = the two products + this.
//  * PointwiseBackward: writes dgates = dL/dz (overwrites) and adds dL/dc into dc (may be
//    nullptr) from dh_out, dc_out (either may be nullptr = zero); dc and dgates must not
//    overlap each other or the inputs. Its LstmCellBackward = this + the products with dgates.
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

}  // namespace deepig::nn

#endif  // DEEPIG_NN_LAYERS_H_
