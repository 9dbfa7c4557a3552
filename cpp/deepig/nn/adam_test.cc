#include "deepig/nn/adam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace deepig::nn {
namespace {

TEST(AdamTest, HandComputedSteps) {
  // p = 1, lr = 0.1, g = 0.5 then -1:
  //  t = 1: m = 0.05, v = 0.00025, m^ = 0.5, v^ = 0.25 -> p = 1 - 0.1 * 0.5 / (0.5 + 1e-8)
  //  t = 2: m = 0.045 - 0.1 = -0.055, v = 0.999 * 0.00025 + 0.001 = 0.00124975,
  //         m^ = -0.055 / 0.19, v^ = 0.00124975 / 0.001999 -> p = 0.9366103542405653
  AdamConfig cfg;
  cfg.lr = 0.1;
  AdamState st(1);
  float p = 1.0f;
  float g = 0.5f;
  st.Step(cfg, &p, &g);
  EXPECT_EQ(st.step(), 1);
  EXPECT_NEAR(st.m()[0], 0.05f, 1e-8);
  EXPECT_NEAR(st.v()[0], 0.00025f, 1e-10);
  EXPECT_NEAR(p, 0.9000000019999999, 1e-7);
  g = -1.0f;
  st.Step(cfg, &p, &g);
  EXPECT_EQ(st.step(), 2);
  EXPECT_NEAR(st.m()[0], -0.055f, 1e-8);
  EXPECT_NEAR(st.v()[0], 0.00124975f, 1e-9);
  EXPECT_NEAR(p, 0.9366103542405653, 2e-7);
}

TEST(AdamTest, ResumedStateContinuesTheSameTrajectory) {
  AdamConfig cfg;  // Table I
  const std::vector<float> grads = {0.3f, -2.0f, 1e-3f, 0.0f};
  std::vector<float> p1 = {1.0f, -1.0f, 0.5f, 0.25f}, p2 = p1;
  AdamState a(4), b(4);
  for (int i = 0; i < 3; ++i) a.Step(cfg, p1.data(), grads.data());
  for (int i = 0; i < 2; ++i) b.Step(cfg, p2.data(), grads.data());
  AdamState c(4);
  c.m() = b.m();
  c.v() = b.v();
  c.set_step(b.step());
  c.Step(cfg, p2.data(), grads.data());
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(p1[i], p2[i]);
  EXPECT_EQ(c.step(), 3);
  // A zero gradient from zero moments leaves the parameter alone.
  EXPECT_EQ(p1[3], 0.25f);
  // The first step moves each parameter by about lr against its gradient's sign.
  AdamState d(2);
  std::vector<float> q = {0.0f, 0.0f};
  const std::vector<float> gq = {5.0f, -0.01f};
  d.Step(cfg, q.data(), gq.data());
  EXPECT_NEAR(q[0], -1e-4, 1e-9);
  EXPECT_NEAR(q[1], 1e-4, 1e-9);
}

TEST(AdamTest, TheCopyReceivesTheUpdatedParameters) {
  AdamConfig cfg;
  std::vector<float> grads(37), p1(37), p2(37), copy(37, -7.0f);
  for (size_t i = 0; i < grads.size(); ++i) {
    grads[i] = 0.1f * static_cast<float>(i % 7) - 0.3f;
    p1[i] = p2[i] = 0.01f * static_cast<float>(i);
  }
  AdamState a(37), b(37);
  for (int step = 0; step < 3; ++step) {
    a.Step(cfg, p1.data(), grads.data());
    b.Step(cfg, p2.data(), grads.data(), copy.data());
    for (size_t i = 0; i < p1.size(); ++i) {
      ASSERT_EQ(p2[i], p1[i]) << i;  // the same update, bit for bit
      ASSERT_EQ(copy[i], p2[i]) << i;
    }
  }
  EXPECT_EQ(a.m(), b.m());
  EXPECT_EQ(a.v(), b.v());
}

TEST(ClipGradNormTest, ClipToAGivenNormIsClipGradNormsScaling) {
  std::vector<float> a = {3.0f, 4.0f, -12.0f}, b = a;  // norm 13
  const float norm = ClipGradNorm(a.data(), a.size(), 6.5f);
  ClipGradToNorm(b.data(), b.size(), 13.0, 6.5f);
  EXPECT_FLOAT_EQ(norm, 13.0f);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
  EXPECT_NEAR(b[2], -6.0f, 1e-5);
  ClipGradToNorm(b.data(), b.size(), 6.5, 100.0f);  // below max_norm: untouched
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
}

TEST(ClipGradNormTest, ClipsLikeTorch) {
  std::vector<float> g = {3.0f, 4.0f};
  const float norm = ClipGradNorm(g.data(), g.size(), 1.0f);
  EXPECT_FLOAT_EQ(norm, 5.0f);
  EXPECT_NEAR(g[0], 3.0 / (5.0 + 1e-6), 1e-7);
  EXPECT_NEAR(g[1], 4.0 / (5.0 + 1e-6), 1e-7);

  std::vector<double> h = {3.0, 4.0};
  EXPECT_DOUBLE_EQ(ClipGradNorm(h.data(), h.size(), 50.0), 5.0);
  EXPECT_EQ(h[0], 3.0);  // below max_norm: untouched
  EXPECT_EQ(h[1], 4.0);

  std::vector<double> z = {0.0, 0.0};
  EXPECT_EQ(ClipGradNorm(z.data(), z.size(), 1.0), 0.0);
  EXPECT_EQ(z[0], 0.0);
}

}  // namespace
}  // namespace deepig::nn
