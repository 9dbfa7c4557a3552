#include "deepig/nn/conv3x3s2.h"

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <type_traits>

#include "deepig/nn/conv3x3s2_kernels.h"

namespace deepig::nn {

namespace {

using namespace conv3x3s2_detail;  // NOLINT(build/namespaces): the kernels' own pieces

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

// Which kernels a shape runs: the register tiles need float, 32 output channels and 1 or
// 32 input channels (the paper's network); other float shapes run the GEMM kernels
// (conv3x3s2_gemm.cc) and double the plain loops.
template <typename T>
bool UseTiles(const PaddedConvShape& s) {
  return std::is_same_v<T, float> && s.out_ch == 32 && (s.in_ch == 1 || s.in_ch == 32);
}
template <typename T>
bool UseGemm(const PaddedConvShape& s) {
  return std::is_same_v<T, float> && !UseTiles<T>(s) && GemmTakes(s);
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
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      if (s.in_ch == 1) {
        ForwardIn1(s, in, forward_w, bias, out);
      } else {
        ForwardIn32(s, in, forward_w, bias, out);
      }
      return;
    }
    if (UseGemm<T>(s)) {
      ForwardGemm(s, in, forward_w, bias, out);
      return;
    }
  }
  ForwardGeneric(s, in, forward_w, bias, out);
}

void Conv3x3S2EluForwardWith(ConvVariant variant, const PaddedConvShape& s, const float* in,
                             const float* forward_w, const float* bias, float* out) {
  const bool tiles = UseTiles<float>(s);
  if (variant == ConvVariant::kAuto) {
    variant = tiles ? ConvVariant::kUniformReuse
                    : (GemmTakes(s) ? ConvVariant::kGemm : ConvVariant::kPlain);
  }
  if (variant == ConvVariant::kGemm && !GemmTakes(s)) {
    throw std::invalid_argument("conv3x3s2: the GEMM variant needs at most 2048 input channels");
  }
  if ((variant == ConvVariant::kTiles || variant == ConvVariant::kUniformReuse) && !tiles) {
    throw std::invalid_argument(
        "conv3x3s2: the tiled variants need 32 output channels and 1 or 32 input channels");
  }
  switch (variant) {
    case ConvVariant::kPlain:
      ForwardGeneric(s, in, forward_w, bias, out);
      return;
    case ConvVariant::kGemm:
      ForwardGemm(s, in, forward_w, bias, out);
      return;
    case ConvVariant::kTiles:
      if (s.in_ch == 1) {
        ForwardTiled<1>(s, in, forward_w, bias, out);
      } else {
        ForwardTiled<32>(s, in, forward_w, bias, out);
      }
      return;
    default:
      if (s.in_ch == 1) {
        ForwardIn1(s, in, forward_w, bias, out);
      } else {
        ForwardIn32(s, in, forward_w, bias, out);
      }
      return;
  }
}

void Conv3x3S2EluForwardEveryWindow(const PaddedConvShape& s, const float* in,
                                    const float* forward_w, const float* bias, float* out) {
  if (UseTiles<float>(s) && s.in_ch == 1) {
    ForwardTiled<1>(s, in, forward_w, bias, out);
  } else if (UseTiles<float>(s)) {
    ForwardTiled<32>(s, in, forward_w, bias, out);
  } else {
    Conv3x3S2EluForward(s, in, forward_w, bias, out);
  }
}

template <typename T>
void Conv3x3S2EluBackward(const PaddedConvShape& s, const T* in, const T* out, const T* dout,
                          const T* backward_w, T* dweight_acc, T* dbias, T* din, T* scratch) {
  const int co = s.out_ch;
  T* dz = scratch;                // [pixels][out]
  T* dwt = dz + s.pixels() * co;  // [tap][in][out], for the plain loops and one input channel
  // dz = dout * elu'(out), elu' = out > 0 ? 1 : out + 1; dbias += sum of dz.
  if constexpr (std::is_same_v<T, float>) {
    if (UseTiles<T>(s)) {
      if (s.in_ch == 1) {
        std::fill(dwt, dwt + s.weight_size(), T(0));
        WeightGradEluTiledIn1(s, in, out, dout, dwt, dbias);
        AddTapMajor(s, dwt, dweight_acc);
        // (din of the observation is never needed by the network: dz, then plain loops.)
        if (din != nullptr) {
          EluGradTiled(s, out, dout, dz, nullptr);
          DataGradGeneric(s, dz, backward_w, din);
        }
      } else {
        EluGradTiled(s, out, dout, dz, dbias);
        WeightGradTiledIn32(s, in, dz, dweight_acc);
        if (din != nullptr) DataGradTiled(s, dz, backward_w, din);
      }
      return;
    }
  }
  ForEachPixel(s, [&](const Pixel& px) {
    const T* y = out + px.out_off;
    const T* g = dout + px.out_off;
    T* d = dz + px.q * co;
    for (int k = 0; k < co; ++k) d[k] = y[k] > T(0) ? g[k] : g[k] * (y[k] + T(1));
    for (int k = 0; k < co; ++k) dbias[k] += d[k];
  });
  std::fill(dwt, dwt + s.weight_size(), T(0));
  if constexpr (std::is_same_v<T, float>) {
    if (UseGemm<T>(s)) {
      WeightGradGemm(s, in, dz, dwt);
      AddTapMajor(s, dwt, dweight_acc);
      if (din != nullptr) DataGradGemm(s, dz, backward_w, din);
      return;
    }
  }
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
