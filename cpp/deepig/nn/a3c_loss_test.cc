#include "deepig/nn/a3c_loss.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/gradient_check.h"
#include "deepig/nn/layers.h"

namespace deepig::nn {
namespace {

// Two steps, one robot, two actions; gamma 0.5, lambda 0.8, value_coef 0.5,
// entropy_coef 0.1. V = (0.5, -0.2), bootstrap V(s_2) = 0.3, rewards (1.0, 2.0) (the
// second is clipped to 1), pi(s_0) = (0.25, 0.75) with a_0 = 1, pi(s_1) = (0.5, 0.5) with
// a_1 = 0. By hand:
//   t = 1: R = 0.5 * 0.3 + 1 = 1.15, A = 1.35, delta = 1 + 0.15 + 0.2 = 1.35 = gae,
//          H = ln 2, policy -= ln(0.5) * 1.35 + 0.1 ln 2  ->  policy = 1.25 ln 2
//   t = 0: R = 0.5 * 1.15 + 1 = 1.575, A = 1.075, delta = 1 - 0.1 - 0.5 = 0.4,
//          gae = 1.35 * 0.5 * 0.8 + 0.4 = 0.94, H0 = -(0.25 ln 0.25 + 0.75 ln 0.75),
//          policy -= 0.94 ln 0.75 + 0.1 H0
//   value_loss = 0.5 (1.35^2 + 1.075^2) = 1.4890625
//   loss = 1.25 ln 2 - 0.94 ln 0.75 - 0.1 H0 + 0.5 * 1.4890625 = 1.8251528593427246
//   dL/dV = -0.5 A = (-0.5375, -0.675)
//   dL/dz_j = -gae (1[j = a] - p_j) + 0.1 p_j (ln p_j + H):
//          t = 0: (0.235 - 0.025 (ln 4 - H0), -0.235 + 0.075 (H0 + ln 0.75))
//               = (0.21440101958747293, -0.21440101958747293); t = 1: (-0.675, 0.675)
A3cHyper HandHyper() {
  A3cHyper h;
  h.gamma = 0.5;
  h.gae_lambda = 0.8;
  h.value_coef = 0.5;
  h.entropy_coef = 0.1;
  return h;
}

TEST(A3cLossTest, HandComputedTwoSteps) {
  const std::vector<double> values = {0.5, -0.2};
  const std::vector<double> log_probs = {std::log(0.25), std::log(0.75), std::log(0.5),
                                         std::log(0.5)};
  const std::vector<int> actions = {1, 0};
  const std::vector<double> rewards = {1.0, 2.0};
  const std::vector<double> bootstrap = {0.3};
  std::vector<double> dv(2), dz(4);
  const double loss = A3cLoss(2, 1, 2, values.data(), log_probs.data(), actions.data(),
                              rewards.data(), bootstrap.data(), HandHyper(), dv.data(), dz.data());
  EXPECT_NEAR(loss, 1.8251528593427246, 1e-14);
  EXPECT_NEAR(dv[0], -0.5375, 1e-14);
  EXPECT_NEAR(dv[1], -0.675, 1e-14);
  EXPECT_NEAR(dz[0], 0.21440101958747293, 1e-14);
  EXPECT_NEAR(dz[1], -0.21440101958747293, 1e-14);
  EXPECT_NEAR(dz[2], -0.675, 1e-14);
  EXPECT_NEAR(dz[3], 0.675, 1e-14);

  std::vector<double> ret(2), gae(2);
  A3cTargets(2, 1, values.data(), rewards.data(), bootstrap.data(), HandHyper(), ret.data(),
             gae.data());
  EXPECT_NEAR(ret[0], 1.575, 1e-14);
  EXPECT_NEAR(ret[1], 1.15, 1e-14);
  EXPECT_NEAR(gae[0], 0.94, 1e-14);
  EXPECT_NEAR(gae[1], 1.35, 1e-14);

  // Float gives the same to float precision.
  std::vector<float> vf(values.begin(), values.end()), lf(log_probs.begin(), log_probs.end()),
      rf(rewards.begin(), rewards.end()), bf(bootstrap.begin(), bootstrap.end()), dvf(2), dzf(4);
  const float lossf = A3cLoss(2, 1, 2, vf.data(), lf.data(), actions.data(), rf.data(), bf.data(),
                              HandHyper(), dvf.data(), dzf.data());
  EXPECT_NEAR(lossf, 1.8251528593427246, 1e-6);
  EXPECT_NEAR(dzf[0], 0.21440101958747293, 1e-6);
}

TEST(A3cLossTest, EpisodeEndAndBatchSumsRobots) {
  // Robot 1 of a batch of 2 is the hand example; robot 0 a different one. The batched
  // loss is the sum of the per-robot losses, and each robot's gradients are its own.
  const int steps = 2, batch = 2, na = 2;
  std::vector<double> values = {0.1, 0.5, 0.7, -0.2};  // [t][b]
  std::vector<double> log_probs = {std::log(0.6), std::log(0.4), std::log(0.25), std::log(0.75),
                                   std::log(0.9), std::log(0.1), std::log(0.5),  std::log(0.5)};
  std::vector<int> actions = {0, 1, 0, 0};
  std::vector<double> rewards = {-3.0, 1.0, 0.25, 2.0};
  std::vector<double> bootstrap = {0.0, 0.3};  // robot 0's episode ended
  std::vector<double> dv(4), dz(8);
  const double loss = A3cLoss(steps, batch, na, values.data(), log_probs.data(), actions.data(),
                              rewards.data(), bootstrap.data(), HandHyper(), dv.data(), dz.data());
  // Robot 0 by hand: t = 1: R = 0.25, A = -0.45, delta = 0.25 - 0.7 = -0.45 = gae;
  // t = 0: r = -1 (clipped), R = -1 + 0.125 = -0.875, A = -0.975,
  // delta = -1 + 0.35 - 0.1 = -0.75, gae = -0.45 * 0.4 - 0.75 = -0.93.
  const double h0 = -(0.6 * std::log(0.6) + 0.4 * std::log(0.4));
  const double h1 = -(0.9 * std::log(0.9) + 0.1 * std::log(0.1));
  const double robot0 = -(std::log(0.9) * -0.45 + 0.1 * h1) - (std::log(0.6) * -0.93 + 0.1 * h0) +
                        0.5 * 0.5 * (0.45 * 0.45 + 0.975 * 0.975);
  EXPECT_NEAR(loss, robot0 + 1.8251528593427246, 1e-12);
  EXPECT_NEAR(dv[0], 0.5 * 0.975, 1e-14);
  EXPECT_NEAR(dv[1], -0.5375, 1e-14);
  EXPECT_NEAR(dv[2], 0.5 * 0.45, 1e-14);
  EXPECT_NEAR(dv[3], -0.675, 1e-14);
  EXPECT_NEAR(dz[2], 0.21440101958747293, 1e-14);
  EXPECT_NEAR(dz[6], -0.675, 1e-14);
}

// With reward_min = -3 (a collision penalty of 3) a reward of -3 arrives whole and -5 is
// clipped to -3; the targets are those of the same recursion by hand.
TEST(A3cLossTest, RewardMinWidensTheClipBelow) {
  A3cHyper hyper = HandHyper();
  EXPECT_EQ(RewardMinFor(0.5), -1.0);
  EXPECT_EQ(RewardMinFor(3.0), -3.0);
  hyper.reward_min = RewardMinFor(3.0);
  const std::vector<double> values = {0.1, 0.7};  // [t], one robot
  const std::vector<double> rewards = {-5.0, -3.0};
  const std::vector<double> bootstrap = {0.2};
  std::vector<double> returns(2), gae(2);
  A3cTargets(2, 1, values.data(), rewards.data(), bootstrap.data(), hyper, returns.data(),
             gae.data());
  const double g = hyper.gamma, gl = hyper.gamma * hyper.gae_lambda;
  const double r1 = -3.0 + g * 0.2, r0 = -3.0 + g * r1;
  const double d1 = -3.0 + g * 0.2 - 0.7, d0 = -3.0 + g * 0.7 - 0.1;
  EXPECT_NEAR(returns[1], r1, 1e-14);
  EXPECT_NEAR(returns[0], r0, 1e-14);
  EXPECT_NEAR(gae[1], d1, 1e-14);
  EXPECT_NEAR(gae[0], d0 + gl * d1, 1e-14);
  // The classic clip: -5 and -3 both become -1.
  hyper.reward_min = -1.0;
  A3cTargets(2, 1, values.data(), rewards.data(), bootstrap.data(), hyper, returns.data(),
             gae.data());
  EXPECT_NEAR(returns[1], -1.0 + g * 0.2, 1e-14);
}

TEST(A3cLossTest, LogitGradientMatchesFiniteDifferences) {
  const int steps = 5, batch = 3, na = 4;
  Rng rng(7);
  std::vector<double> logits = RandomVector(&rng, steps * batch * na, -2.0, 2.0);
  std::vector<double> values = RandomVector(&rng, steps * batch);
  std::vector<double> rewards = RandomVector(&rng, steps * batch, -2.0, 2.0);
  std::vector<double> bootstrap = RandomVector(&rng, batch);
  std::vector<int> actions(steps * batch);
  for (auto& a : actions) a = static_cast<int>(rng.UniformInt(0, na - 1));
  A3cHyper hyper;  // Table I defaults
  hyper.entropy_coef = 0.3;
  std::vector<double> lp(logits.size()), dv(values.size()), dz(logits.size());
  auto loss = [&] {
    LogSoftmaxForward(steps * batch, na, logits.data(), lp.data());
    return A3cLoss(steps, batch, na, values.data(), lp.data(), actions.data(), rewards.data(),
                   bootstrap.data(), hyper, dv.data(), dz.data());
  };
  loss();
  const std::vector<double> dlogits = dz;
  GradCheckOptions opts;
  opts.num_checks = 1000;
  const auto r = CheckGradient(logits.data(), logits.size(), dlogits.data(), loss, opts);
  EXPECT_LT(r.max_rel_error, 1e-6) << r.Describe();

  // dvalues is the gradient of the value term with the targets held fixed.
  std::vector<double> ret(values.size()), gae(values.size());
  A3cTargets(steps, batch, values.data(), rewards.data(), bootstrap.data(), hyper, ret.data(),
             gae.data());
  auto value_term = [&] {
    double s = 0.0;
    for (size_t k = 0; k < values.size(); ++k)
      s += 0.5 * (ret[k] - values[k]) * (ret[k] - values[k]);
    return hyper.value_coef * s;
  };
  const std::vector<double> dvalues = dv;
  const auto rv = CheckGradient(values.data(), values.size(), dvalues.data(), value_term, opts);
  EXPECT_LT(rv.max_rel_error, 1e-6) << rv.Describe();
}

}  // namespace
}  // namespace deepig::nn
