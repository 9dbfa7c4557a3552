// The global network: Adam steps tensor by tensor, and the fused re-sync of
// ApplyGradients(grads, params_out).
#include "deepig/a3c/global_network.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/a3c/test_support.h"

namespace deepig::a3c {
namespace {

nn::ActorCriticLayout SmallLayout() {
  nn::ActorCriticConfig net;
  net.in_height = 8;
  net.in_width = 8;
  net.hidden = 16;
  return nn::ActorCriticLayout(net);
}

using testing::Ramp;

TEST(GlobalNetworkTest, ApplyGradientsMovesEveryTensorAndCounts) {
  const auto layout = SmallLayout();
  const auto init = Ramp(layout.num_params(), 0.01f);
  GlobalNetwork net(layout, init, nn::AdamConfig{});
  net.ApplyGradients(Ramp(layout.num_params(), 1.0f).data());
  std::vector<float> p(layout.num_params());
  net.CopyParams(p.data());
  EXPECT_EQ(net.updates().load(), 1);
  for (const auto& spec : layout.params()) {
    bool moved = false;
    for (size_t i = 0; i < spec.size; ++i) moved |= p[spec.offset + i] != init[spec.offset + i];
    EXPECT_TRUE(moved) << spec.name;
  }
}

TEST(GlobalNetworkTest, FusedResyncEqualsACopyAfterTheUpdate) {
  const auto layout = SmallLayout();
  const size_t n = layout.num_params();
  const auto init = Ramp(n, 0.01f);
  GlobalNetwork plain(layout, init, nn::AdamConfig{}), fused(layout, init, nn::AdamConfig{});
  std::vector<float> local(n, -3.0f), copied(n);
  for (int step = 0; step < 3; ++step) {
    const auto g = Ramp(n, 0.5f * static_cast<float>(step + 1));
    plain.ApplyGradients(g.data());
    fused.ApplyGradients(g.data(), local.data());
    plain.CopyParams(copied.data());
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(local[i], copied[i]) << "step " << step << " at " << i;
  }
  const auto a = plain.Snapshot(), b = fused.Snapshot();
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.m, b.m);
  EXPECT_EQ(a.v, b.v);
  EXPECT_EQ(a.steps, b.steps);
}

// set_lr changes the rate of the following steps only. Adam's first step moves each
// parameter by lr * g / (|g| + eps) (bias corrections cancel), so by about lr.
TEST(GlobalNetworkTest, SetLrScalesTheNextStep) {
  const auto layout = SmallLayout();
  const size_t n = layout.num_params();
  const auto init = Ramp(n, 0.01f);
  GlobalNetwork net(layout, init, nn::AdamConfig{});
  EXPECT_EQ(net.lr(), nn::AdamConfig{}.lr);
  net.set_lr(1e-2);
  EXPECT_EQ(net.lr(), 1e-2);
  std::vector<float> g(n, 0.0f);
  for (size_t i = 0; i < n; ++i) g[i] = (i % 2 == 0) ? 0.5f : -2.0f;
  net.ApplyGradients(g.data());
  std::vector<float> p(n);
  net.CopyParams(p.data());
  for (size_t i = 0; i < n; ++i) {
    const double expected = -1e-2 * g[i] / (std::fabs(g[i]) + 1e-8);
    ASSERT_NEAR(p[i] - init[i], expected, 1e-6) << i;
  }
}

}  // namespace
}  // namespace deepig::a3c
