// out [m][n] (+)= a [m][k] * w^T + a2 [m][k2] * w2^T for a few rows m (the robots of one
// step) against weight matrices in PyTorch's Linear layout, w [n][k] and w2 [n][k2], read
// where they lie: the LSTM's gates z = x W_ih^T + h W_hh^T (ActorCritic::Forward) with no
// packed copy of the weights. Each output entry is a dot product of one of a's rows with
// one of w's rows, both contiguous.
//
// For float the kernel keeps, for two rows of w and half a vector's width of rows of a,
// one vector of partial sums per pair (simd.h: 16 accumulators on AVX-512), streams the
// two weight rows once over the whole inner dimension (both operands), and then reduces
// the accumulators to their sums with a tree of two-vector shuffles. The weight rows are
// prefetched two rows ahead: they live in L3 (2.2 MB for the LSTM, more than L2 keeps
// with the rest of a step's traffic), and the rows of a (17 KB for 8 robots) in L1.
// Inner dimensions that are not a whole number of vectors and double run plain loops.
// Nothing is allocated.
#ifndef DEEPIG_NN_DOT_GEMM_H_
#define DEEPIG_NN_DOT_GEMM_H_

#include <cstddef>

namespace deepig::nn {

// One term of the product: a [m][k] (row stride lda) times w^T, w [n][k] (row stride ldw).
template <typename T>
struct DotOperand {
  const T* a = nullptr;
  size_t lda = 0;
  const T* w = nullptr;
  size_t ldw = 0;
  int k = 0;  // 0: the term is absent
};

// out[i * ldo + j] (+)= sum_l x.a[i * x.lda + l] * x.w[j * x.ldw + l] summed over the two
// terms x = first, second, for i < m, j < n; accumulate chooses += over =.
template <typename T>
void DotGemm(int m, int n, const DotOperand<T>& first, const DotOperand<T>& second, T* out,
             size_t ldo, bool accumulate);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_DOT_GEMM_H_
