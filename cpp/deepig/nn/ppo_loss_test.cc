#include "deepig/nn/ppo_loss.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "deepig/common/rng.h"

namespace deepig::nn {
namespace {

// log-softmax of logits [n x actions].
std::vector<double> LogSoftmax(const std::vector<double>& z, int actions) {
  std::vector<double> out(z.size());
  for (size_t k = 0; k < z.size() / actions; ++k) {
    double m = z[k * actions], s = 0.0;
    for (int j = 1; j < actions; ++j) m = std::max(m, z[k * actions + j]);
    for (int j = 0; j < actions; ++j) s += std::exp(z[k * actions + j] - m);
    for (int j = 0; j < actions; ++j) out[k * actions + j] = z[k * actions + j] - m - std::log(s);
  }
  return out;
}

struct Case {
  int steps = 3, batch = 2, actions = 4;
  std::vector<double> logits, old_lp, values, returns, adv, rewards;
  std::vector<int> taken;
};

Case RandomCase(uint64_t seed, double spread) {
  Case c;
  Rng rng(seed);
  const size_t n = static_cast<size_t>(c.steps) * c.batch;
  for (size_t k = 0; k < n * c.actions; ++k) c.logits.push_back(rng.Normal());
  // Old policy: the current logits moved by `spread`, so some ratios leave the clip range.
  std::vector<double> old = c.logits;
  for (double& z : old) z += spread * rng.Normal();
  c.old_lp = LogSoftmax(old, c.actions);
  for (size_t k = 0; k < n; ++k) {
    c.values.push_back(rng.Normal());
    c.returns.push_back(rng.Normal());
    c.adv.push_back(rng.Normal());
    c.rewards.push_back(rng.Uniform());
    c.taken.push_back(static_cast<int>(rng.Uniform() * c.actions) % c.actions);
  }
  return c;
}

double Loss(const Case& c, const std::vector<double>& logits, const std::vector<double>& values,
            const PpoHyper& ppo, std::vector<double>* dv, std::vector<double>* dz) {
  A3cHyper h;
  h.entropy_coef = 0.05;
  h.value_coef = 0.5;
  const std::vector<double> lp = LogSoftmax(logits, c.actions);
  return PpoLoss(c.steps, c.batch, c.actions, values.data(), lp.data(), c.old_lp.data(),
                 c.taken.data(), c.returns.data(), c.adv.data(), c.rewards.data(), h, ppo,
                 dv->data(), dz->data());
}

// The analytic gradients against central differences of the loss, with ratios inside
// and outside the clip range, with and without normalised advantages.
TEST(PpoLossTest, GradientsMatchFiniteDifferences) {
  for (bool normalize : {false, true}) {
    for (uint64_t seed : {1u, 2u, 3u}) {
      const Case c = RandomCase(seed, 0.4);
      PpoHyper ppo;
      ppo.clip = 0.2;
      ppo.normalize = normalize;
      const size_t n = c.values.size();
      std::vector<double> dv(n), dz(c.logits.size()), tv(n), tz(c.logits.size());
      Loss(c, c.logits, c.values, ppo, &dv, &dz);
      const double eps = 1e-6;
      for (size_t i = 0; i < c.logits.size(); ++i) {
        std::vector<double> up = c.logits, down = c.logits;
        up[i] += eps;
        down[i] -= eps;
        const double fd =
            (Loss(c, up, c.values, ppo, &tv, &tz) - Loss(c, down, c.values, ppo, &tv, &tz)) /
            (2 * eps);
        EXPECT_NEAR(dz[i], fd, 1e-6) << "logit " << i << " normalize " << normalize;
      }
      for (size_t i = 0; i < n; ++i) {
        std::vector<double> up = c.values, down = c.values;
        up[i] += eps;
        down[i] -= eps;
        const double fd =
            (Loss(c, c.logits, up, ppo, &tv, &tz) - Loss(c, c.logits, down, ppo, &tv, &tz)) /
            (2 * eps);
        EXPECT_NEAR(dv[i], fd, 1e-6) << "value " << i;
      }
    }
  }
}

// Clipping is active: with a large policy change some gradients of the chosen action's
// log-probability vanish (the clipped branch is the minimum), and they do not without it.
TEST(PpoLossTest, ClippedStepsHaveNoPolicyGradient) {
  const Case c = RandomCase(7, 3.0);
  PpoHyper ppo;
  ppo.clip = 0.1;
  A3cHyper h;
  h.entropy_coef = 0.0;
  const size_t n = c.values.size();
  std::vector<double> dv(n), dz(c.logits.size());
  const std::vector<double> lp = LogSoftmax(c.logits, c.actions);
  PpoLoss(c.steps, c.batch, c.actions, c.values.data(), lp.data(), c.old_lp.data(), c.taken.data(),
          c.returns.data(), c.adv.data(), c.rewards.data(), h, ppo, dv.data(), dz.data());
  int zero = 0, nonzero = 0;
  for (size_t k = 0; k < n; ++k) {
    const int a = c.taken[k];
    const double ratio = std::exp(lp[k * c.actions + a] - c.old_lp[k * c.actions + a]);
    const bool clipped = (c.adv[k] > 0 && ratio > 1.1) || (c.adv[k] < 0 && ratio < 0.9);
    double norm = 0.0;
    for (int j = 0; j < c.actions; ++j) norm += std::abs(dz[k * c.actions + j]);
    if (clipped) {
      EXPECT_EQ(norm, 0.0) << k;
      ++zero;
    } else {
      EXPECT_GT(norm, 0.0) << k;
      ++nonzero;
    }
  }
  EXPECT_GT(zero, 0);
  EXPECT_GT(nonzero, 0);
}

// With the old policy equal to the current one and no normalisation, the policy
// gradient is A3cLoss's for the same advantages: A3cLoss with lambda = 1 uses the
// discounted returns minus V as its advantages (A3cTargets' gae).
TEST(PpoLossTest, RatioOneIsTheA3cGradient) {
  const int steps = 4, batch = 3, actions = 4;
  Rng rng(11);
  std::vector<double> logits, values, rewards, bootstrap;
  std::vector<int> taken;
  for (int k = 0; k < steps * batch * actions; ++k) logits.push_back(rng.Normal());
  for (int k = 0; k < steps * batch; ++k) {
    values.push_back(rng.Normal());
    rewards.push_back(rng.Uniform());
    taken.push_back(static_cast<int>(rng.Uniform() * actions) % actions);
  }
  for (int b = 0; b < batch; ++b) bootstrap.push_back(rng.Normal());
  A3cHyper h;
  h.gamma = 0.9;
  h.gae_lambda = 0.95;
  h.entropy_coef = 0.01;
  h.reward_scale = 3.0;
  const std::vector<double> lp = LogSoftmax(logits, actions);
  std::vector<double> dv_a(values.size()), dz_a(logits.size());
  const double a3c = A3cLoss(steps, batch, actions, values.data(), lp.data(), taken.data(),
                             rewards.data(), bootstrap.data(), h, dv_a.data(), dz_a.data());
  std::vector<double> ret(values.size()), gae(values.size());
  A3cTargets(steps, batch, values.data(), rewards.data(), bootstrap.data(), h, ret.data(),
             gae.data());
  std::vector<double> dv_p(values.size()), dz_p(logits.size());
  PpoHyper ppo;
  const double pg =
      PpoLoss(steps, batch, actions, values.data(), lp.data(), lp.data(), taken.data(), ret.data(),
              gae.data(), rewards.data(), h, ppo, dv_p.data(), dz_p.data());
  for (size_t i = 0; i < dz_a.size(); ++i) EXPECT_NEAR(dz_p[i], dz_a[i], 1e-12) << i;
  for (size_t i = 0; i < dv_a.size(); ++i) EXPECT_NEAR(dv_p[i], dv_a[i], 1e-12) << i;
  // The losses differ by the constant sum of A (the surrogate's value at ratio 1 is A,
  // A3C's is A log pi), not in their gradients.
  double adv_sum = 0.0, logp_term = 0.0;
  for (size_t k = 0; k < gae.size(); ++k) {
    adv_sum += gae[k];
    logp_term += gae[k] * lp[k * actions + taken[k]];
  }
  EXPECT_NEAR(pg - a3c, -adv_sum + logp_term, 1e-9);
}

}  // namespace
}  // namespace deepig::nn
