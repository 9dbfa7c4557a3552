// The network's convolution (3x3 kernel, stride 2, zero padding 1) fused with its ELU,
// on "padded NHWC" activations: a [batch][h + 2][w + 2][channels] buffer whose one-pixel
// border is zero, so that every output pixel reads its 3x3 window without bounds checks
// (output pixel (y, x) reads padded rows 2y .. 2y + 2 and columns 2x .. 2x + 2). Each
// pixel's channels are contiguous, so the window is 9 contiguous channel vectors.
//
// This is the layout the actor-critic runs on (actor_critic.cc); reference_layers.h (test-only)
// keeps the general channel-major Conv2d, the reference these kernels are tested against
// (conv3x3s2_test.cc). For float with 32 output channels and 1 or 32 input channels (the
// network's shapes) the kernels are hand-blocked register tiles written on simd.h's
// vectors (no im2col, no GEMM packing); float with other channel counts (a network of 64
// filters) copies blocks of windows into a matrix and multiplies it with RowGemm; double
// runs plain loops. All have the same results up to rounding.
//
// Conventions as in layers.h: nothing is allocated (scratch is passed in); backward
// functions ADD into the parameter gradients they are given (the input gradient din is
// overwritten, see Conv3x3S2EluBackward).
#ifndef DEEPIG_NN_CONV3X3S2_H_
#define DEEPIG_NN_CONV3X3S2_H_

#include <cstddef>

namespace deepig::nn {

struct PaddedConvShape {
  int batch = 1;
  int in_h = 42;
  int in_w = 42;
  int in_ch = 1;
  int out_ch = 32;

  int out_h() const { return (in_h - 1) / 2 + 1; }
  int out_w() const { return (in_w - 1) / 2 + 1; }
  // Elements of the padded input and output buffers.
  size_t in_size() const { return static_cast<size_t>(batch) * (in_h + 2) * (in_w + 2) * in_ch; }
  size_t out_size() const {
    return static_cast<size_t>(batch) * (out_h() + 2) * (out_w() + 2) * out_ch;
  }
  size_t pixels() const { return static_cast<size_t>(batch) * out_h() * out_w(); }
  size_t weight_size() const { return static_cast<size_t>(out_ch) * in_ch * 9; }
  // Elements of the `scratch` that Conv3x3S2EluBackward needs.
  size_t backward_scratch_size() const { return pixels() * out_ch + weight_size(); }
};

// Rearranges PyTorch-layout weights [out][in][3][3] into the kernels' two layouts:
// forward_w [tap][in][out] and backward_w [out][tap][in] (tap = 3 ky + kx), weight_size()
// elements each.
template <typename T>
void PackConv3x3S2Weights(const PaddedConvShape& s, const T* weight, T* forward_w, T* backward_w);

// Interior of `out` = ELU(conv(in) + bias), ELU with alpha 1; the border of `out` is not
// written (keep it zero). `in` must have a zero border. For float, a window whose taps all
// hold the same values (bit for bit) is computed once per such value and copied; with 32
// outputs (the tiles) with the same bits as computing it (Conv3x3S2EluForwardEveryWindow).
template <typename T>
void Conv3x3S2EluForward(const PaddedConvShape& s, const T* in, const T* forward_w, const T* bias,
                         T* out);

// The forward's implementations, by name (docs/architecture.md, "How to add a kernel
// variant"): kPlain, the plain loops (any type and channel counts: the reference of the
// others); kTiles, the register tiles computing every window; kUniformReuse, the tiles
// computing each uniform window once (the same bits as kTiles); kGemm, blocks of windows
// multiplied by RowGemm (up to 2048 input channels). kAuto is the dispatcher's own
// choice: kUniformReuse where the tiles apply (float, 32 outputs, 1 or 32 inputs), kGemm
// elsewhere.
enum class ConvVariant { kAuto, kPlain, kTiles, kUniformReuse, kGemm };

// Conv3x3S2EluForward by the named variant, for tests and benchmarks; std::invalid_argument
// when the tiles are asked for on a shape they do not cover.
void Conv3x3S2EluForwardWith(ConvVariant variant, const PaddedConvShape& s, const float* in,
                             const float* forward_w, const float* bias, float* out);

// The same for float, computing every window in place (the tiled kernels without the
// reuse of uniform windows): what the reuse is tested against, bit for bit. For tests and
// benchmarks; shapes the tiles do not take run Conv3x3S2EluForward (the GEMM kernels, with
// their reuse).
void Conv3x3S2EluForwardEveryWindow(const PaddedConvShape& s, const float* in,
                                    const float* forward_w, const float* bias, float* out);

// Backward of Conv3x3S2EluForward, from its input `in`, its output `out` and dout, the
// gradient with respect to `out` (interior read, border ignored):
//   dweight_acc += dL/dweight in the backward_w layout [out][tap][in] (a rollout sums
//   every step there and converts once, with AddConv3x3S2WeightGrad),
//   dbias += dL/dbias, din (padded, may be nullptr) = dL/din in its interior, overwritten
//   (din needs no zeroing); its border is left holding values of no meaning (ignore it).
// `scratch` holds backward_scratch_size() elements. For float with 32 inputs and outputs,
// and for the GEMM kernels' shapes, the weight gradient sums the dz of the windows whose
// nine taps hold one vector before multiplying by that vector (the same sum in another
// order).
template <typename T>
void Conv3x3S2EluBackward(const PaddedConvShape& s, const T* in, const T* out, const T* dout,
                          const T* backward_w, T* dweight_acc, T* dbias, T* din, T* scratch);

// dweight [out][in][3][3] (PyTorch layout) += dweight_acc [out][tap][in].
template <typename T>
void AddConv3x3S2WeightGrad(const PaddedConvShape& s, const T* dweight_acc, T* dweight);

}  // namespace deepig::nn

#endif  // DEEPIG_NN_CONV3X3S2_H_
