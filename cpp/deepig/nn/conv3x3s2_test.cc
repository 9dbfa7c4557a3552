#include "deepig/nn/conv3x3s2.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/gradient_check.h"
#include "deepig/nn/layers.h"
#include "deepig/nn/reference_layers.h"

namespace deepig::nn {
namespace {

// The general channel-major Conv2d of reference_layers.h (itself checked against a direct
// convolution and by central differences) is the reference.
ConvShape Reference(const PaddedConvShape& p) {
  ConvShape s;
  s.batch = p.batch;
  s.in_ch = p.in_ch;
  s.out_ch = p.out_ch;
  s.in_h = p.in_h;
  s.in_w = p.in_w;
  return s;
}

// CBHW [c][b][h][w] <-> padded NHWC [b][h + 2][w + 2][c] (zero border).
template <typename T>
std::vector<T> ToPadded(const std::vector<double>& cbhw, int batch, int c, int h, int w) {
  std::vector<T> out(static_cast<size_t>(batch) * (h + 2) * (w + 2) * c, T(0));
  for (int ci = 0; ci < c; ++ci) {
    for (int b = 0; b < batch; ++b) {
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          out[((static_cast<size_t>(b) * (h + 2) + y + 1) * (w + 2) + x + 1) * c + ci] =
              static_cast<T>(cbhw[((static_cast<size_t>(ci) * batch + b) * h + y) * w + x]);
        }
      }
    }
  }
  return out;
}

template <typename T>
double PaddedAt(const std::vector<T>& p, int batch, int c, int h, int w, int ci, int b, int y,
                int x) {
  (void)batch;
  return static_cast<double>(
      p[((static_cast<size_t>(b) * (h + 2) + y + 1) * (w + 2) + x + 1) * c + ci]);
}

struct Case {
  PaddedConvShape shape;
  const char* name;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

PaddedConvShape Shape(int batch, int in_ch, int out_ch, int h, int w) {
  PaddedConvShape s;
  s.batch = batch;
  s.in_ch = in_ch;
  s.out_ch = out_ch;
  s.in_h = h;
  s.in_w = w;
  return s;
}

class Conv3x3S2Test : public ::testing::TestWithParam<Case> {};

// Forward and backward of type T against the CBHW reference in double; tol is relative
// to the largest reference magnitude of each output.
// `colours` vectors of `channels` values, uniform in [-1, 1), the first the zero vector.
std::vector<std::vector<double>> RandomPalette(Rng* rng, int colours, int channels) {
  std::vector<std::vector<double>> palette(static_cast<size_t>(colours),
                                           std::vector<double>(static_cast<size_t>(channels)));
  for (size_t k = 1; k < palette.size(); ++k) {
    for (double& v : palette[k]) v = rng->Uniform(-1.0, 1.0);
  }
  return palette;
}

// A picture of cells (CBHW, as the reference takes it), as the renderer draws
// observations: cells of `cell` pixels, each one vector of in_ch values from `palette`
// (chosen at random), and specks (single pixels of the last colour) with probability
// `specks`: the uniform windows the kernels compute once (forward) or sum once (weight
// gradient), and windows that differ from uniform at one tap.
std::vector<double> CellPicture(Rng* rng, const ConvShape& r, int cell,
                                const std::vector<std::vector<double>>& palette, double specks) {
  const int colours = static_cast<int>(palette.size());
  std::vector<double> in(r.in_size());
  const int cells_x = (r.in_w + cell - 1) / cell;
  for (int b = 0; b < r.batch; ++b) {
    std::vector<int> colour(static_cast<size_t>((r.in_h + cell - 1) / cell) * cells_x);
    for (int& c : colour) c = static_cast<int>(rng->UniformInt(0, colours - 1));
    for (int y = 0; y < r.in_h; ++y) {
      for (int x = 0; x < r.in_w; ++x) {
        const bool speck = rng->Uniform() < specks;
        const auto& v = palette[static_cast<size_t>(
            speck ? colours - 1 : colour[static_cast<size_t>(y / cell) * cells_x + x / cell])];
        for (int c = 0; c < r.in_ch; ++c) {
          in[((static_cast<size_t>(c) * r.batch + b) * r.in_h + y) * r.in_w + x] =
              v[static_cast<size_t>(c)];
        }
      }
    }
  }
  return in;
}

// With cells > 0 the input is a CellPicture of cells of that size, of `colours` vectors,
// instead of random.
template <typename T>
void CheckAgainstReference(const PaddedConvShape& s, double tol, int cells = 0, int colours = 3) {
  const ConvShape r = Reference(s);
  const int oh = s.out_h(), ow = s.out_w();
  Rng rng(21);
  const auto in = cells > 0
                      ? CellPicture(&rng, r, cells, RandomPalette(&rng, colours, r.in_ch), 0.03)
                      : RandomVector(&rng, r.in_size());
  const auto w = RandomVector(&rng, r.weight_size(), -0.3, 0.3);
  const auto bias = RandomVector(&rng, static_cast<size_t>(s.out_ch), -0.3, 0.3);
  const auto dy = RandomVector(&rng, r.out_size());

  // Reference: conv, ELU, and the backward of both.
  std::vector<double> z(r.out_size()), y(r.out_size()), col(r.col_size());
  Conv2dForward(r, in.data(), w.data(), bias.data(), z.data(), col.data());
  EluForward(z.size(), z.data(), y.data());
  std::vector<double> dz(z.size(), 0.0), din(in.size(), 0.0), dw(w.size(), 0.0),
      db(bias.size(), 0.0);
  EluBackward(y.size(), y.data(), dy.data(), dz.data());
  Conv2dBackward(r, in.data(), w.data(), dz.data(), dw.data(), db.data(), din.data(), col.data());

  // Padded NHWC kernels.
  const auto pin = ToPadded<T>(in, s.batch, s.in_ch, s.in_h, s.in_w);
  const auto pdy = ToPadded<T>(dy, s.batch, s.out_ch, oh, ow);
  std::vector<T> wt(w.begin(), w.end()), bt(bias.begin(), bias.end());
  std::vector<T> wf(s.weight_size()), wb(s.weight_size());
  PackConv3x3S2Weights(s, wt.data(), wf.data(), wb.data());
  std::vector<T> out(s.out_size(), T(0));
  Conv3x3S2EluForward(s, pin.data(), wf.data(), bt.data(), out.data());
  // The parameter gradients start non-zero: the backward must add into them. din starts
  // as NaN: the backward overwrites its interior, so every entry must be stored before
  // anything adds to it.
  std::vector<T> pdin(s.in_size(), std::numeric_limits<T>::quiet_NaN()),
      gw(s.weight_size(), T(0.5)), gb(static_cast<size_t>(s.out_ch), T(-1));
  std::vector<T> scratch(s.backward_scratch_size());
  std::vector<T> acc(s.weight_size(), T(0));
  Conv3x3S2EluBackward(s, pin.data(), out.data(), pdy.data(), wb.data(), acc.data(), gb.data(),
                       pdin.data(), scratch.data());
  AddConv3x3S2WeightGrad(s, acc.data(), gw.data());

  auto scale = [](const std::vector<double>& v) {
    double m = 1e-12;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
  };
  const double sy = scale(y), sin = scale(din), sw = scale(dw), sb = scale(db);
  // The output's border stays zero; its interior is the reference.
  const size_t oh2 = static_cast<size_t>(oh) + 2, ow2 = static_cast<size_t>(ow) + 2;
  for (int b = 0; b < s.batch; ++b) {
    for (size_t yy = 0; yy < oh2; ++yy) {
      for (size_t xx = 0; xx < ow2; ++xx) {
        for (int c = 0; c < s.out_ch; ++c) {
          const double v = static_cast<double>(
              out[((static_cast<size_t>(b) * oh2 + yy) * ow2 + xx) * s.out_ch + c]);
          if (yy == 0 || xx == 0 || yy == oh2 - 1 || xx == ow2 - 1) {
            ASSERT_EQ(v, 0.0) << "border written at b " << b << " y " << yy << " x " << xx;
          } else {
            const double ref =
                y[((static_cast<size_t>(c) * s.batch + b) * oh + yy - 1) * ow + xx - 1];
            ASSERT_NEAR(v, ref, tol * sy) << "forward c " << c << " b " << b;
          }
        }
      }
    }
  }
  for (int c = 0; c < s.in_ch; ++c) {
    for (int b = 0; b < s.batch; ++b) {
      for (int yy = 0; yy < s.in_h; ++yy) {
        for (int xx = 0; xx < s.in_w; ++xx) {
          const double ref =
              din[((static_cast<size_t>(c) * s.batch + b) * s.in_h + yy) * s.in_w + xx];
          ASSERT_NEAR(PaddedAt(pdin, s.batch, s.in_ch, s.in_h, s.in_w, c, b, yy, xx), ref,
                      tol * sin)
              << "din c " << c << " b " << b << " y " << yy << " x " << xx;
        }
      }
    }
  }
  for (size_t i = 0; i < dw.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(gw[i]) - 0.5, dw[i], tol * sw) << "dweight " << i;
  }
  for (size_t i = 0; i < db.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(gb[i]) + 1.0, db[i], tol * sb) << "dbias " << i;
  }

  // Without din, the parameter gradients are the same.
  // A second call adds into the same accumulator: twice the gradient.
  std::vector<T> gw2(s.weight_size(), T(0)), gb2(static_cast<size_t>(s.out_ch), T(0));
  Conv3x3S2EluBackward(s, pin.data(), out.data(), pdy.data(), wb.data(), acc.data(), gb2.data(),
                       static_cast<T*>(nullptr), scratch.data());
  AddConv3x3S2WeightGrad(s, acc.data(), gw2.data());
  for (size_t i = 0; i < dw.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(gw2[i]), 2 * dw[i], 2 * tol * sw);
  }
  for (size_t i = 0; i < db.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(gb2[i]), db[i], tol * sb) << "dbias without din " << i;
  }
}

TEST_P(Conv3x3S2Test, DoubleMatchesReference) {
  CheckAgainstReference<double>(GetParam().shape, 1e-12);
}

// Float runs the register tiles (simd.h) where the shape allows (32 output channels, 1 or 32 input
// channels) and the GEMM kernels otherwise.
TEST_P(Conv3x3S2Test, FloatMatchesReference) {
  CheckAgainstReference<float>(GetParam().shape, 2e-5);
}

// Pictures of cells of 3 and 5 pixels: mostly uniform windows; and of cells of 3 pixels
// in more colours than the kernels keep sums for (16 vectors, 32 values).
TEST_P(Conv3x3S2Test, FloatMatchesReferenceOnCellPictures) {
  CheckAgainstReference<float>(GetParam().shape, 2e-5, 3);
  CheckAgainstReference<float>(GetParam().shape, 2e-5, 5);
  CheckAgainstReference<float>(GetParam().shape, 2e-5, 3, 60);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, Conv3x3S2Test,
    ::testing::Values(
        // The network's four layers (batch 3).
        Case{Shape(3, 1, 32, 42, 42), "conv1"}, Case{Shape(3, 32, 32, 21, 21), "conv2"},
        Case{Shape(3, 32, 32, 11, 11), "conv3"}, Case{Shape(3, 32, 32, 6, 6), "conv4"},
        // Tiles with partial rows and columns, a 1x1 output, non-square inputs.
        Case{Shape(2, 32, 32, 3, 3), "out2x2"}, Case{Shape(2, 1, 32, 1, 1), "in1x1"},
        Case{Shape(2, 32, 32, 9, 30), "wide_9x30"}, Case{Shape(1, 1, 32, 50, 7), "tall_50x7"},
        Case{Shape(5, 32, 32, 5, 14), "out3x7"},
        // Shapes the tiles do not take: the GEMM kernels for float, the plain loops for
        // double. The 64-filter network's layers; blocks of windows that end inside an
        // image (conv2 at batch 3: 363 pixels, blocks of 32), odd channel counts.
        Case{Shape(2, 3, 5, 7, 6), "generic_3_to_5"}, Case{Shape(2, 16, 32, 8, 8), "generic_in16"},
        Case{Shape(2, 32, 8, 6, 6), "generic_out8"}, Case{Shape(3, 1, 64, 42, 42), "conv1_64"},
        Case{Shape(3, 64, 64, 21, 21), "conv2_64"}, Case{Shape(3, 64, 64, 6, 6), "conv4_64"},
        Case{Shape(2, 64, 48, 9, 30), "in64_out48"}, Case{Shape(1, 7, 33, 5, 5), "in7_out33"}),
    [](const ::testing::TestParamInfo<Case>& p) { return std::string(p.param.name); });

// The forward of random weights on the picture `in` (CBHW) with the reuse of uniform
// windows and with every window computed: the same bits everywhere, border included.
void ExpectSameBitsAsEveryWindow(Rng* rng, const PaddedConvShape& s, const std::vector<double>& in,
                                 int cell) {
  const std::vector<float> pin = ToPadded<float>(in, s.batch, s.in_ch, s.in_h, s.in_w);
  const auto wd = RandomVector(rng, s.weight_size());
  const auto bd = RandomVector(rng, static_cast<size_t>(s.out_ch));
  const std::vector<float> weight(wd.begin(), wd.end()), bias(bd.begin(), bd.end());
  std::vector<float> forward_w(s.weight_size()), backward_w(s.weight_size());
  PackConv3x3S2Weights(s, weight.data(), forward_w.data(), backward_w.data());
  std::vector<float> reused(s.out_size(), 7.0f), every(s.out_size(), 7.0f);
  Conv3x3S2EluForward(s, pin.data(), forward_w.data(), bias.data(), reused.data());
  Conv3x3S2EluForwardEveryWindow(s, pin.data(), forward_w.data(), bias.data(), every.data());
  ASSERT_EQ(0, std::memcmp(reused.data(), every.data(), reused.size() * sizeof(float)))
      << s.batch << "x" << s.in_ch << "x" << s.in_h << "x" << s.in_w << " cells of " << cell;
}

// With one input channel, a window whose taps all hold one value is computed once per
// value and copied; the result must be the same bits as computing every window, for the
// first row (which leaves out the border's kernel row), odd sizes (a last row that leaves
// out its third kernel row), +0 against -0, a NaN, and more distinct values than the
// kept outputs hold.
TEST(Conv3x3S2UniformTest, SameBitsAsEveryWindow) {
  Rng rng(8);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> many;
  for (int i = 0; i < 80; ++i) many.push_back(static_cast<float>(rng.Uniform(-2.0, 2.0)));
  struct Picture {
    PaddedConvShape shape;
    int cell;
    std::vector<float> palette;
  };
  const std::vector<Picture> pictures = {
      {Shape(3, 1, 32, 42, 42), 4, {1.0f, 0.0f, 0.25f, 0.5f, 0.75f}},
      {Shape(2, 1, 32, 42, 42), 5, many},
      {Shape(2, 1, 32, 9, 13), 3, {1.0f, 0.0f, -0.0f, 0.3f}},
      {Shape(1, 1, 32, 50, 7), 6, {1.0f, nan, -1.5f}},
      {Shape(2, 1, 32, 1, 1), 1, {1.0f, 0.0f}},
      {Shape(1, 1, 32, 2, 3), 2, {0.0f, 2.0f}},
      // Rows of more windows than one mask holds (31).
      {Shape(2, 1, 32, 7, 70), 3, {1.0f, 0.0f, 0.5f}}};
  for (const Picture& p : pictures) {
    std::vector<std::vector<double>> palette;
    for (float v : p.palette) palette.push_back({static_cast<double>(v)});
    const auto in = CellPicture(&rng, Reference(p.shape), p.cell, palette, 0.0);
    ExpectSameBitsAsEveryWindow(&rng, p.shape, in, p.cell);
  }
}

// The same for 32 input channels: pictures whose cells each hold one vector of 32 values
// (from a palette that includes the zero vector), as the first layer's output does over
// uniform regions; with more vectors than are kept, pictures of one cell each (so that
// the copies waiting for their source are flushed in the middle of a call), and specks
// (single pixels of another vector, so that windows differ from uniform at one tap).
TEST(Conv3x3S2UniformTest, SameBitsAsEveryWindow32) {
  Rng rng(9);
  struct Picture {
    PaddedConvShape shape;
    int cell, colours;
    double specks = 0.0;  // the chance that a pixel is the last colour instead
  };
  const std::vector<Picture> pictures = {
      {Shape(6, 32, 32, 21, 21), 21, 2}, {Shape(8, 32, 32, 21, 21), 21, 3, 0.04},
      {Shape(3, 32, 32, 21, 21), 5, 4},  {Shape(8, 32, 32, 21, 21), 9, 3},
      {Shape(2, 32, 32, 21, 21), 3, 40}, {Shape(2, 32, 32, 11, 11), 4, 3},
      {Shape(3, 32, 32, 6, 6), 4, 2},    {Shape(1, 32, 32, 9, 30), 5, 5},
      {Shape(2, 32, 32, 3, 3), 3, 1},    {Shape(2, 32, 32, 1, 1), 1, 2},
      {Shape(5, 32, 32, 5, 14), 2, 3}};
  for (const Picture& p : pictures) {
    const ConvShape r = Reference(p.shape);
    const auto in = CellPicture(&rng, r, p.cell, RandomPalette(&rng, p.colours, r.in_ch), p.specks);
    ExpectSameBitsAsEveryWindow(&rng, p.shape, in, p.cell);
  }
}

// An independent check of the fused ELU: central differences of a projection of the
// output, in double.
// Every named variant against the plain loops (the reference), on random inputs and on
// cell pictures; the tiled ones agree with each other bit for bit (the uniform-window
// test above), the plain loops to rounding. A variant the shape does not allow is refused.
TEST(Conv3x3S2VariantTest, EveryVariantMatchesThePlainLoops) {
  Rng rng(41);
  for (const int in_ch : {1, 32}) {
    PaddedConvShape s;
    s.batch = 3;
    s.in_h = 11;
    s.in_w = 9;
    s.in_ch = in_ch;
    std::vector<float> in(s.in_size(), 0.0f), wf(s.weight_size()), wb(s.weight_size()),
        w(s.weight_size()), bias(32);
    for (int b = 0; b < s.batch; ++b) {
      for (int y = 1; y <= s.in_h; ++y) {
        for (int x = 1; x <= s.in_w; ++x) {
          for (int c = 0; c < in_ch; ++c) {
            // Runs of equal values, so that the reuse has uniform windows to find.
            const float v = static_cast<float>((x / 3 + y / 4) % 3) - 1.0f;
            in[((static_cast<size_t>(b) * (s.in_h + 2) + y) * (s.in_w + 2) + x) * in_ch + c] =
                rng.Uniform() < 0.2 ? static_cast<float>(rng.Uniform() - 0.5) : v;
          }
        }
      }
    }
    for (float& v : w) v = static_cast<float>(rng.Uniform() - 0.5);
    for (float& v : bias) v = static_cast<float>(rng.Uniform() - 0.5);
    PackConv3x3S2Weights(s, w.data(), wf.data(), wb.data());
    std::vector<float> plain(s.out_size(), 0.0f);
    Conv3x3S2EluForwardWith(ConvVariant::kPlain, s, in.data(), wf.data(), bias.data(),
                            plain.data());
    for (const ConvVariant v : {ConvVariant::kAuto, ConvVariant::kTiles, ConvVariant::kUniformReuse,
                                ConvVariant::kGemm}) {
      std::vector<float> out(s.out_size(), 0.0f);
      Conv3x3S2EluForwardWith(v, s, in.data(), wf.data(), bias.data(), out.data());
      for (size_t i = 0; i < out.size(); ++i) {
        ASSERT_NEAR(out[i], plain[i], 1e-5)
            << "variant " << static_cast<int>(v) << ", in " << in_ch;
      }
    }
  }
  PaddedConvShape other;
  other.in_ch = 3;
  std::vector<float> buf(other.in_size() + other.out_size() + other.weight_size() + 32, 0.0f);
  EXPECT_THROW(Conv3x3S2EluForwardWith(ConvVariant::kTiles, other, buf.data(), buf.data(),
                                       buf.data(), buf.data()),
               std::invalid_argument);
  // More input channels than the GEMM kernels' blocks hold (a window of 9 x 2049 values).
  PaddedConvShape huge;
  huge.in_ch = 2049;
  huge.in_h = huge.in_w = 1;
  huge.out_ch = 1;
  EXPECT_THROW(Conv3x3S2EluForwardWith(ConvVariant::kGemm, huge, buf.data(), buf.data(), buf.data(),
                                       buf.data()),
               std::invalid_argument);
}

TEST(Conv3x3S2GradTest, CentralDifferences) {
  const PaddedConvShape s = Shape(2, 3, 4, 7, 5);
  Rng rng(5);
  const ConvShape r = Reference(s);
  auto in_cbhw = RandomVector(&rng, r.in_size());
  std::vector<double> in = ToPadded<double>(in_cbhw, s.batch, s.in_ch, s.in_h, s.in_w);
  auto w = RandomVector(&rng, s.weight_size());
  auto bias = RandomVector(&rng, static_cast<size_t>(s.out_ch));
  const auto proj = RandomVector(&rng, s.out_size());
  std::vector<double> wf(s.weight_size()), wb(s.weight_size()), out(s.out_size(), 0.0);
  auto loss = [&] {
    PackConv3x3S2Weights(s, w.data(), wf.data(), wb.data());
    Conv3x3S2EluForward(s, in.data(), wf.data(), bias.data(), out.data());
    return Dot(proj.data(), out.data(), out.size());
  };
  loss();
  std::vector<double> din(in.size(), 0.0), dw(w.size(), 0.0), db(bias.size(), 0.0),
      scratch(s.backward_scratch_size()), acc(s.weight_size(), 0.0);
  Conv3x3S2EluBackward(s, in.data(), out.data(), proj.data(), wb.data(), acc.data(), db.data(),
                       din.data(), scratch.data());
  AddConv3x3S2WeightGrad(s, acc.data(), dw.data());
  GradCheckOptions o;
  o.num_checks = 200;
  const auto rw = CheckGradient(w.data(), w.size(), dw.data(), loss, o);
  EXPECT_LT(rw.max_rel_error, 1e-6) << "weight: " << rw.Describe();
  const auto rb = CheckGradient(bias.data(), bias.size(), db.data(), loss, o);
  EXPECT_LT(rb.max_rel_error, 1e-6) << "bias: " << rb.Describe();
  // Only the interior of din is meaningful: check interior entries.
  std::vector<double> din_interior;
  for (int b = 0; b < s.batch; ++b) {
    for (int y = 0; y < s.in_h; ++y) {
      for (int x = 0; x < s.in_w; ++x) {
        for (int c = 0; c < s.in_ch; ++c) {
          const size_t i =
              ((static_cast<size_t>(b) * (s.in_h + 2) + y + 1) * (s.in_w + 2) + x + 1) * s.in_ch +
              c;
          const double analytic = din[i];
          const double saved = in[i];
          in[i] = saved + 1e-5;
          const double lp = loss();
          in[i] = saved - 1e-5;
          const double lm = loss();
          in[i] = saved;
          const double numeric = (lp - lm) / 2e-5;
          ASSERT_LT(GradRelError(analytic, numeric, 1e-4), 1e-6) << "din " << i;
        }
      }
    }
  }
}

}  // namespace
}  // namespace deepig::nn
