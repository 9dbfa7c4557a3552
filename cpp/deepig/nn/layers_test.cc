#include "deepig/nn/layers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/gradient_check.h"
#include "deepig/nn/reference_layers.h"

namespace deepig::nn {
namespace {

constexpr double kTol = 1e-6;

GradCheckOptions Opts(int checks, uint64_t seed, double eps = 1e-5) {
  GradCheckOptions o;
  o.num_checks = checks;
  o.seed = seed;
  o.eps = eps;
  return o;
}

// Conv and Linear are linear in each argument: a large step has no truncation error and
// keeps the round-off of the difference quotient (~ulp(loss) / eps) small.
constexpr double kLinearEps = 1e-2;

// Direct (loop) convolution on CBHW tensors, the reference for the im2col kernel.
std::vector<double> NaiveConv(const ConvShape& s, const std::vector<double>& in,
                              const std::vector<double>& w, const std::vector<double>& b) {
  const int oh = s.out_h(), ow = s.out_w();
  std::vector<double> out(s.out_size());
  for (int co = 0; co < s.out_ch; ++co) {
    for (int n = 0; n < s.batch; ++n) {
      for (int oy = 0; oy < oh; ++oy) {
        for (int ox = 0; ox < ow; ++ox) {
          double acc = b[co];
          for (int ci = 0; ci < s.in_ch; ++ci) {
            for (int ky = 0; ky < s.kernel; ++ky) {
              for (int kx = 0; kx < s.kernel; ++kx) {
                const int iy = oy * s.stride - s.pad + ky, ix = ox * s.stride - s.pad + kx;
                if (iy < 0 || iy >= s.in_h || ix < 0 || ix >= s.in_w) continue;
                acc += w[((co * s.in_ch + ci) * s.kernel + ky) * s.kernel + kx] *
                       in[((ci * s.batch + n) * s.in_h + iy) * s.in_w + ix];
              }
            }
          }
          out[((co * s.batch + n) * oh + oy) * ow + ox] = acc;
        }
      }
    }
  }
  return out;
}

struct ConvCase {
  ConvShape shape;
  const char* name;
};

class ConvTest : public ::testing::TestWithParam<ConvCase> {};

TEST_P(ConvTest, ForwardMatchesDirectConvolution) {
  const ConvShape s = GetParam().shape;
  Rng rng(11);
  auto in = RandomVector(&rng, s.in_size());
  auto w = RandomVector(&rng, s.weight_size());
  auto b = RandomVector(&rng, static_cast<size_t>(s.out_ch));
  std::vector<double> out(s.out_size()), col(s.col_size());
  Conv2dForward(s, in.data(), w.data(), b.data(), out.data(), col.data());
  const auto ref = NaiveConv(s, in, w, b);
  for (size_t i = 0; i < out.size(); ++i) ASSERT_NEAR(out[i], ref[i], 1e-12) << i;

  // Float agrees with double to float precision.
  std::vector<float> inf(in.begin(), in.end()), wf(w.begin(), w.end()), bf(b.begin(), b.end());
  std::vector<float> outf(s.out_size()), colf(s.col_size());
  Conv2dForward(s, inf.data(), wf.data(), bf.data(), outf.data(), colf.data());
  for (size_t i = 0; i < out.size(); ++i) ASSERT_NEAR(outf[i], ref[i], 1e-4) << i;
}

TEST_P(ConvTest, GradientCheck) {
  const ConvShape s = GetParam().shape;
  Rng rng(12);
  auto in = RandomVector(&rng, s.in_size());
  auto w = RandomVector(&rng, s.weight_size());
  auto b = RandomVector(&rng, static_cast<size_t>(s.out_ch));
  const auto proj = RandomVector(&rng, s.out_size());
  std::vector<double> out(s.out_size()), col(s.col_size());
  auto loss = [&] {
    Conv2dForward(s, in.data(), w.data(), b.data(), out.data(), col.data());
    return Dot(proj.data(), out.data(), out.size());
  };
  loss();
  std::vector<double> din(in.size(), 0.0), dw(w.size(), 0.0), db(b.size(), 0.0);
  Conv2dBackward(s, in.data(), w.data(), proj.data(), dw.data(), db.data(), din.data(), col.data());
  const auto ri = CheckGradient(in.data(), in.size(), din.data(), loss, Opts(300, 1, kLinearEps));
  EXPECT_LT(ri.max_rel_error, kTol) << "input: " << ri.Describe();
  const auto rw = CheckGradient(w.data(), w.size(), dw.data(), loss, Opts(300, 2, kLinearEps));
  EXPECT_LT(rw.max_rel_error, kTol) << "weight: " << rw.Describe();
  const auto rb = CheckGradient(b.data(), b.size(), db.data(), loss, Opts(300, 3, kLinearEps));
  EXPECT_LT(rb.max_rel_error, kTol) << "bias: " << rb.Describe();

  // Backward accumulates (llm.c convention): a second call doubles every gradient, and
  // without din it leaves din alone.
  auto din2 = din, dw2 = dw, db2 = db;
  Conv2dBackward(s, in.data(), w.data(), proj.data(), dw2.data(), db2.data(), din2.data(),
                 col.data());
  for (size_t i = 0; i < din.size(); ++i) ASSERT_NEAR(din2[i], 2 * din[i], 1e-12);
  for (size_t i = 0; i < dw.size(); ++i) ASSERT_NEAR(dw2[i], 2 * dw[i], 1e-12);
  for (size_t i = 0; i < db.size(); ++i) ASSERT_NEAR(db2[i], 2 * db[i], 1e-12);
  std::vector<double> dw3(w.size(), 0.0), db3(b.size(), 0.0);
  Conv2dBackward(s, in.data(), w.data(), proj.data(), dw3.data(), db3.data(),
                 static_cast<double*>(nullptr), col.data());
  for (size_t i = 0; i < dw.size(); ++i) ASSERT_NEAR(dw3[i], dw[i], 1e-12);
}

ConvShape Shape(int batch, int in_ch, int out_ch, int h, int w, int kernel = 3, int stride = 2,
                int pad = 1, int max_chunk = 0) {
  ConvShape s;
  s.batch = batch;
  s.in_ch = in_ch;
  s.out_ch = out_ch;
  s.in_h = h;
  s.in_w = w;
  s.kernel = kernel;
  s.stride = stride;
  s.pad = pad;
  s.max_chunk = max_chunk;
  return s;
}

INSTANTIATE_TEST_SUITE_P(Shapes, ConvTest,
                         ::testing::Values(ConvCase{Shape(2, 3, 4, 7, 6), "small_odd_even"},
                                           ConvCase{Shape(3, 1, 5, 42, 42), "first_layer_42"},
                                           // Chunks of 2 samples, the last one partial.
                                           ConvCase{Shape(5, 32, 4, 11, 11, 3, 2, 1, 2), "chunked"},
                                           ConvCase{Shape(5, 32, 8, 3, 3), "last_layer"},
                                           ConvCase{Shape(2, 2, 3, 5, 5, 3, 1, 0), "stride1_pad0"},
                                           ConvCase{Shape(2, 2, 3, 8, 9, 5, 3, 2),
                                                    "k5_stride3_pad2"}),
                         [](const ::testing::TestParamInfo<ConvCase>& param_info) {
                           return std::string(param_info.param.name);
                         });

TEST(ConvShapeTest, OutputSizesOfTheNetwork) {
  EXPECT_EQ(Shape(1, 1, 32, 42, 42).out_h(), 21);
  EXPECT_EQ(Shape(1, 32, 32, 21, 21).out_h(), 11);
  EXPECT_EQ(Shape(1, 32, 32, 11, 11).out_h(), 6);
  EXPECT_EQ(Shape(1, 32, 32, 6, 6).out_h(), 3);
  for (int b : {1, 3, 64}) {
    for (int h : {42, 21, 11, 6, 3}) {
      const ConvShape s = Shape(b, 32, 32, h, h);
      EXPECT_GE(s.chunk(), 1);
      EXPECT_LE(s.chunk(), b);
      EXPECT_EQ(s.col_size(), static_cast<size_t>(288) * s.chunk() * s.out_h() * s.out_w());
    }
  }
  EXPECT_GE(Shape(64, 32, 32, 3, 3).chunk(), 8);  // narrow layers batch many samples
  EXPECT_EQ(Shape(64, 32, 32, 3, 3, 3, 2, 1, 5).chunk(), 5);
}

TEST(EluTest, ForwardAndGradient) {
  Rng rng(21);
  const size_t n = 400;
  std::vector<double> x(n);
  for (auto& v : x) {
    v = rng.Uniform(-4.0, 4.0);
    if (std::abs(v) < 1e-3) v = 0.5;  // keep the kink out of the finite differences
  }
  std::vector<double> y(n);
  EluForward(n, x.data(), y.data());
  for (size_t i = 0; i < n; ++i) {
    ASSERT_NEAR(y[i], x[i] > 0 ? x[i] : std::expm1(x[i]), 1e-15);
  }
  // In place, and float.
  auto z = x;
  EluForward(n, z.data(), z.data());
  for (size_t i = 0; i < n; ++i) ASSERT_EQ(z[i], y[i]);
  std::vector<float> xf(x.begin(), x.end()), yf(n);
  EluForward(n, xf.data(), yf.data());
  for (size_t i = 0; i < n; ++i) ASSERT_NEAR(yf[i], y[i], 1e-6);

  // The float path's own expm1 against the double one, relative, across the range.
  for (double v = -100.0; v < 1.0; v += 1.0 / 64) {
    for (double u : {v, v * 1e-3, v * 1e-6, v * 1e-30}) {
      const float f = static_cast<float>(u);
      float out;
      EluForward(1, &f, &out);
      const double ref = f > 0 ? f : std::expm1(static_cast<double>(f));
      ASSERT_LE(std::abs(out - ref), 3e-7 * std::abs(ref) + 1e-37) << "x = " << f;
    }
  }

  const auto proj = RandomVector(&rng, n);
  auto loss = [&] {
    EluForward(n, x.data(), y.data());
    return Dot(proj.data(), y.data(), n);
  };
  loss();
  std::vector<double> dx(n, 0.0);
  EluBackward(n, y.data(), proj.data(), dx.data());
  const auto r = CheckGradient(x.data(), n, dx.data(), loss, Opts(1000, 4));
  EXPECT_LT(r.max_rel_error, kTol) << r.Describe();
}

TEST(LinearTest, GradientCheck) {
  const int batch = 3, in_f = 7, out_f = 5;
  Rng rng(31);
  auto x = RandomVector(&rng, batch * in_f);
  auto w = RandomVector(&rng, out_f * in_f);
  auto b = RandomVector(&rng, out_f);
  const auto proj = RandomVector(&rng, batch * out_f);
  std::vector<double> y(batch * out_f);
  auto loss = [&] {
    LinearForward(batch, in_f, out_f, x.data(), w.data(), b.data(), y.data());
    return Dot(proj.data(), y.data(), y.size());
  };
  loss();
  // Forward against the definition.
  for (int n = 0; n < batch; ++n) {
    for (int o = 0; o < out_f; ++o) {
      double acc = b[o];
      for (int i = 0; i < in_f; ++i) acc += x[n * in_f + i] * w[o * in_f + i];
      ASSERT_NEAR(y[n * out_f + o], acc, 1e-12);
    }
  }
  std::vector<double> dx(x.size(), 0.0), dw(w.size(), 0.0), db(b.size(), 0.0);
  LinearBackward(batch, in_f, out_f, x.data(), w.data(), proj.data(), dw.data(), db.data(),
                 dx.data());
  const auto rx = CheckGradient(x.data(), x.size(), dx.data(), loss, Opts(1000, 5, kLinearEps));
  EXPECT_LT(rx.max_rel_error, kTol) << "input: " << rx.Describe();
  const auto rw = CheckGradient(w.data(), w.size(), dw.data(), loss, Opts(1000, 6, kLinearEps));
  EXPECT_LT(rw.max_rel_error, kTol) << "weight: " << rw.Describe();
  const auto rb = CheckGradient(b.data(), b.size(), db.data(), loss, Opts(1000, 7, kLinearEps));
  EXPECT_LT(rb.max_rel_error, kTol) << "bias: " << rb.Describe();
}

double Sigmoid(double v) { return 1.0 / (1.0 + std::exp(-v)); }

class LstmTest : public ::testing::TestWithParam<int> {};

TEST_P(LstmTest, ForwardMatchesDefinitionAndGradientCheck) {
  const int batch = GetParam(), in_f = 6, hid = 5, g4 = 4 * hid;
  Rng rng(41 + static_cast<uint64_t>(batch));
  auto x = RandomVector(&rng, batch * in_f);
  auto h = RandomVector(&rng, batch * hid);
  auto c = RandomVector(&rng, batch * hid, -2.0, 2.0);
  auto w_ih = RandomVector(&rng, g4 * in_f);
  auto w_hh = RandomVector(&rng, g4 * hid);
  auto b_ih = RandomVector(&rng, g4);
  auto b_hh = RandomVector(&rng, g4);
  const auto proj_h = RandomVector(&rng, batch * hid);
  const auto proj_c = RandomVector(&rng, batch * hid);
  std::vector<double> h_out(batch * hid), c_out(batch * hid), gates(batch * g4),
      tanh_c(batch * hid);
  auto forward = [&] {
    LstmCellForward(batch, in_f, hid, x.data(), h.data(), c.data(), w_ih.data(), w_hh.data(),
                    b_ih.data(), b_hh.data(), h_out.data(), c_out.data(), gates.data(),
                    tanh_c.data());
  };
  auto loss = [&] {
    forward();
    return Dot(proj_h.data(), h_out.data(), h_out.size()) +
           Dot(proj_c.data(), c_out.data(), c_out.size());
  };
  forward();
  for (int n = 0; n < batch; ++n) {
    for (int j = 0; j < hid; ++j) {
      double z[4];
      for (int k = 0; k < 4; ++k) {
        const int r = k * hid + j;
        z[k] = b_ih[r] + b_hh[r];
        for (int i = 0; i < in_f; ++i) z[k] += w_ih[r * in_f + i] * x[n * in_f + i];
        for (int i = 0; i < hid; ++i) z[k] += w_hh[r * hid + i] * h[n * hid + i];
      }
      const double cc = Sigmoid(z[1]) * c[n * hid + j] + Sigmoid(z[0]) * std::tanh(z[2]);
      ASSERT_NEAR(c_out[n * hid + j], cc, 1e-12);
      ASSERT_NEAR(h_out[n * hid + j], Sigmoid(z[3]) * std::tanh(cc), 1e-12);
      ASSERT_NEAR(gates[n * g4 + 2 * hid + j], std::tanh(z[2]), 1e-12);
    }
  }
  std::vector<double> dx(x.size(), 0.0), dh(h.size(), 0.0), dc(c.size(), 0.0),
      dw_ih(w_ih.size(), 0.0), dw_hh(w_hh.size(), 0.0), db_ih(g4, 0.0), db_hh(g4, 0.0),
      dgates(batch * g4);
  LstmCellBackward(batch, in_f, hid, x.data(), h.data(), c.data(), w_ih.data(), w_hh.data(),
                   gates.data(), tanh_c.data(), proj_h.data(), proj_c.data(), dw_ih.data(),
                   dw_hh.data(), db_ih.data(), db_hh.data(), dx.data(), dh.data(), dc.data(),
                   dgates.data());
  struct Item {
    const char* name;
    std::vector<double>* x;
    const std::vector<double>* g;
  } items[] = {{"x", &x, &dx},          {"h", &h, &dh},          {"c", &c, &dc},
               {"w_ih", &w_ih, &dw_ih}, {"w_hh", &w_hh, &dw_hh}, {"b_ih", &b_ih, &db_ih},
               {"b_hh", &b_hh, &db_hh}};
  uint64_t seed = 100;
  for (const auto& it : items) {
    const auto r = CheckGradient(it.x->data(), it.x->size(), it.g->data(), loss, Opts(500, ++seed));
    EXPECT_LT(r.max_rel_error, kTol) << it.name << ": " << r.Describe();
  }

  // Only dh_out (dc_out = nullptr means zero): matches the loss on h_out alone.
  auto loss_h = [&] {
    forward();
    return Dot(proj_h.data(), h_out.data(), h_out.size());
  };
  std::vector<double> dx2(x.size(), 0.0), dw_ih2(w_ih.size(), 0.0), dw_hh2(w_hh.size(), 0.0),
      db_ih2(g4, 0.0), db_hh2(g4, 0.0);
  forward();
  LstmCellBackward(batch, in_f, hid, x.data(), h.data(), c.data(), w_ih.data(), w_hh.data(),
                   gates.data(), tanh_c.data(), proj_h.data(), static_cast<const double*>(nullptr),
                   dw_ih2.data(), dw_hh2.data(), db_ih2.data(), db_hh2.data(), dx2.data(),
                   static_cast<double*>(nullptr), static_cast<double*>(nullptr), dgates.data());
  const auto r = CheckGradient(x.data(), x.size(), dx2.data(), loss_h, Opts(500, 200));
  EXPECT_LT(r.max_rel_error, kTol) << "x (dh_out only): " << r.Describe();
}

INSTANTIATE_TEST_SUITE_P(Batches, LstmTest, ::testing::Values(1, 3));

TEST(LogSoftmaxTest, ForwardAndGradient) {
  const int batch = 4, n = 5;
  Rng rng(51);
  auto x = RandomVector(&rng, batch * n, -3.0, 3.0);
  x[3] = 800.0;  // stable for huge logits
  std::vector<double> y(batch * n);
  LogSoftmaxForward(batch, n, x.data(), y.data());
  for (int b = 0; b < batch; ++b) {
    double s = 0.0;
    for (int j = 0; j < n; ++j) s += std::exp(y[b * n + j]);
    ASSERT_NEAR(s, 1.0, 1e-12);
  }
  x[3] = 0.3;
  const auto proj = RandomVector(&rng, batch * n);
  auto loss = [&] {
    LogSoftmaxForward(batch, n, x.data(), y.data());
    return Dot(proj.data(), y.data(), y.size());
  };
  loss();
  std::vector<double> dx(x.size(), 0.0);
  LogSoftmaxBackward(batch, n, y.data(), proj.data(), dx.data());
  const auto r = CheckGradient(x.data(), x.size(), dx.data(), loss, Opts(1000, 8));
  EXPECT_LT(r.max_rel_error, kTol) << r.Describe();
}

}  // namespace
}  // namespace deepig::nn
