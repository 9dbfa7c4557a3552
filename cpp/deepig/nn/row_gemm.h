// c [m][n] (+)= a [m][k] * b [k][n], all three row-major and used where they lie (no
// packing): the rollout-wide products of the LSTM's backward (ActorCritic::BackwardRollout),
// where every operand is read a handful of times and packing it, as Eigen's GEMM does on
// each call, costs a good part of the arithmetic. The weight gradients dW = dz^T x run as
// RowGemm on dz transposed once (TransposeMatrix) for both of them.
//
// For float the kernel holds a register tile of a few rows of c x a few vectors of
// columns (simd.h), broadcasts a's entries and streams b's rows: c is walked in column
// blocks, each block's b rows in inner-index blocks that stay in L1 while every row tile of
// c passes over them. Columns beyond the last whole vector and double run plain loops.
// Nothing is allocated.
#ifndef DEEPIG_NN_ROW_GEMM_H_
#define DEEPIG_NN_ROW_GEMM_H_

#include <cstddef>

namespace deepig::nn {

// c[i * ldc + j] (+)= sum_l a[i * lda + l] * b[l * ldb + j] for i < m, j < n;
// accumulate chooses += over =. Each entry's sum runs over l in increasing order, in blocks
// whose partial sums are added to c one after the other. With sum_squares, also adds the
// sum of the squares of c's m x n entries as stored (for a gradient's norm without another
// pass over it; summed in float per register tile, in double across tiles).
template <typename T>
void RowGemm(int m, int n, int k, const T* a, size_t lda, const T* b, size_t ldb, T* c, size_t ldc,
             bool accumulate, double* sum_squares = nullptr);

// dst[j * ldd + i] = src[i * lds + j] for i < rows, j < cols.
template <typename T>
void TransposeMatrix(int rows, int cols, const T* src, size_t lds, T* dst, size_t ldd);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_ROW_GEMM_H_
