// Isolated timings of the actor-critic's convolution kernels (conv3x3s2.h) on the
// network's shapes, for comparing two builds of one kernel: each call is timed on its
// own, the three measurements of a layer take turns in 20 rounds, and the fastest call
// of each is reported. The machine's slow phases last seconds and slow everything in
// them by up to 30%, so the minimum over calls spread across rounds is what repeats; run
// two builds alternately and compare minima. Shapes: a chunk of 4 samples (as the
// network runs them) of the first layer (1 x 42 x 42 -> 32 x 21 x 21) and of the
// 32-channel layers (21 -> 11, 11 -> 6, 6 -> 3); with a second argument F, the same layers
// with F filters (F output channels, and F inputs after the first layer).
//   cmake --build build/bench --target conv_kernels && build/bench/conv_kernels [calls] [F]
// Prints, per layer, microseconds and GFLOP/s of the forward (with ELU), the backward
// without the input gradient (ELU gradient and weight gradient) and the input gradient
// (the difference of the backward with and without it).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "deepig/common/aligned.h"
#include "deepig/common/rng.h"
#include "deepig/nn/conv3x3s2.h"

namespace {

using Clock = std::chrono::steady_clock;

// Lowers *best to the fastest of `calls` calls of f.
template <typename F>
void Fastest(F&& f, int calls, double* best) {
  for (int i = 0; i < calls; ++i) {
    const auto t0 = Clock::now();
    f();
    *best = std::min(*best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
}

// Values in the interior of a padded [batch][h + 2][w + 2][ch] buffer; the border stays 0.
void FillInterior(const deepig::nn::PaddedConvShape& s, bool input, deepig::Rng* rng, float* v) {
  const int h = input ? s.in_h : s.out_h(), w = input ? s.in_w : s.out_w();
  const int ch = input ? s.in_ch : s.out_ch;
  for (int b = 0; b < s.batch; ++b) {
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        float* p = v + ((static_cast<size_t>(b) * (h + 2) + y + 1) * (w + 2) + x + 1) * ch;
        for (int c = 0; c < ch; ++c) p[c] = static_cast<float>(rng->Uniform(-1.0, 1.0));
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  using deepig::nn::PaddedConvShape;
  const int calls = argc > 1 ? std::max(1, std::atoi(argv[1])) : 3000;
  const int filters = argc > 2 ? std::max(1, std::atoi(argv[2])) : 32;
  deepig::Rng rng(7);
  struct Layer {
    int in_ch, in_hw;
  };
  for (const Layer& layer :
       {Layer{1, 42}, Layer{filters, 21}, Layer{filters, 11}, Layer{filters, 6}}) {
    PaddedConvShape s;
    s.batch = 4;
    s.in_ch = layer.in_ch;
    s.out_ch = filters;
    s.in_h = s.in_w = layer.in_hw;
    deepig::AlignedVector<float> in(s.in_size(), 0.0f), out(s.out_size(), 0.0f),
        dout(s.out_size(), 0.0f), din(s.in_size(), 0.0f), weight(s.weight_size()),
        wf(s.weight_size()), wb(s.weight_size()), dweight(s.weight_size(), 0.0f),
        bias(filters, 0.01f), dbias(filters, 0.0f), scratch(s.backward_scratch_size());
    FillInterior(s, true, &rng, in.data());
    FillInterior(s, false, &rng, dout.data());
    for (auto& w : weight) w = static_cast<float>(rng.Uniform(-0.1, 0.1));
    deepig::nn::PackConv3x3S2Weights(s, weight.data(), wf.data(), wb.data());
    double fwd = 1e30, wgrad = 1e30, both = 1e30;
    constexpr int kRounds = 20;
    const int per_round = std::max(1, calls / kRounds);
    for (int round = 0; round < kRounds; ++round) {
      Fastest(
          [&] {
            deepig::nn::Conv3x3S2EluForward(s, in.data(), wf.data(), bias.data(), out.data());
          },
          per_round, &fwd);
      Fastest(
          [&] {
            deepig::nn::Conv3x3S2EluBackward(s, in.data(), out.data(), dout.data(), wb.data(),
                                             dweight.data(), dbias.data(),
                                             static_cast<float*>(nullptr), scratch.data());
          },
          per_round, &wgrad);
      Fastest(
          [&] {
            deepig::nn::Conv3x3S2EluBackward(s, in.data(), out.data(), dout.data(), wb.data(),
                                             dweight.data(), dbias.data(), din.data(),
                                             scratch.data());
          },
          per_round, &both);
    }
    const double flop = 2.0 * static_cast<double>(s.pixels()) * filters * 9 * s.in_ch;
    std::printf(
        "%2d x %2d x %2d: forward %6.2f us (%3.0f GFLOP/s), weight gradient %6.2f us (%3.0f)",
        s.in_ch, s.in_h, s.in_w, fwd * 1e6, flop / fwd * 1e-9, wgrad * 1e6, flop / wgrad * 1e-9);
    if (s.in_ch > 1) {
      std::printf(", input gradient %6.2f us (%3.0f)", (both - wgrad) * 1e6,
                  flop / (both - wgrad) * 1e-9);
    }
    std::printf("\n");
  }
  return 0;
}
