#include "deepig/nn/actor_critic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "deepig/common/rng.h"
#include "deepig/nn/a3c_loss.h"
#include "deepig/nn/gradient_check.h"
#include "deepig/nn/layers.h"
#include "deepig/nn/reference_layers.h"

namespace deepig::nn {
namespace {

// A small network (13 x 11 -> 7 x 6 -> 4 x 3 -> 2 x 2 -> 1 x 1) for exhaustive checks.
ActorCriticConfig SmallConfig() {
  ActorCriticConfig c;
  c.in_height = 13;
  c.in_width = 11;
  c.channels = 3;
  c.hidden = 5;
  c.actions = 4;
  return c;
}

TEST(ActorCriticLayoutTest, NamesShapesAndOrderMatchThePyTorchModule) {
  ActorCriticLayout layout;
  const std::vector<std::pair<std::string, std::vector<int>>> expected = {
      {"conv1.weight", {32, 1, 3, 3}},    {"conv1.bias", {32}},
      {"conv2.weight", {32, 32, 3, 3}},   {"conv2.bias", {32}},
      {"conv3.weight", {32, 32, 3, 3}},   {"conv3.bias", {32}},
      {"conv4.weight", {32, 32, 3, 3}},   {"conv4.bias", {32}},
      {"lstm.weight_ih", {1024, 288}},    {"lstm.weight_hh", {1024, 256}},
      {"lstm.bias_ih", {1024}},           {"lstm.bias_hh", {1024}},
      {"critic_linear.weight", {1, 256}}, {"critic_linear.bias", {1}},
      {"actor_linear.weight", {4, 256}},  {"actor_linear.bias", {4}}};
  ASSERT_EQ(layout.params().size(), expected.size());
  size_t offset = 0;
  for (size_t i = 0; i < expected.size(); ++i) {
    const auto& p = layout.params()[i];
    EXPECT_EQ(p.name, expected[i].first);
    EXPECT_EQ(p.shape, expected[i].second);
    EXPECT_EQ(p.offset, offset);
    offset += p.size;
  }
  EXPECT_EQ(layout.num_params(), offset);
  EXPECT_EQ(layout.num_params(),
            288u + 32u + 3u * (9216u + 32u) + 1024u * 288u + 1024u * 256u + 2048u + 257u + 1028u);
  for (int k = 0, h = 42; k <= 4; ++k) {
    EXPECT_EQ(layout.conv_height(k), h);
    EXPECT_EQ(layout.conv_width(k), h);
    h = (h - 1) / 2 + 1;
  }
  EXPECT_EQ(layout.conv_height(4), 3);
  EXPECT_EQ(layout.feature_size(), 288);
  EXPECT_EQ(layout.Find("lstm.bias_hh").shape, std::vector<int>{1024});
  EXPECT_THROW(layout.Find("lstm.bias"), std::out_of_range);
  EXPECT_EQ(layout.Signature(), ActorCriticLayout().Signature());
  EXPECT_NE(layout.Signature(), ActorCriticLayout(SmallConfig()).Signature());
  ActorCriticConfig other;
  other.in_height = 84;
  EXPECT_NE(layout.Signature(), ActorCriticLayout(other).Signature());
  ActorCriticConfig bad;
  bad.hidden = 0;
  EXPECT_THROW(ActorCriticLayout{bad}, std::invalid_argument);
}

TEST(ActorCriticTest, InitializationFollowsTheReference) {
  ActorCritic<float> net;
  const auto& layout = net.layout();
  std::vector<float> p(net.num_params()), q(net.num_params()), r(net.num_params());
  net.Initialize(123, p.data());
  net.Initialize(123, q.data());
  net.Initialize(124, r.data());
  EXPECT_EQ(p, q);
  EXPECT_NE(p, r);
  for (const auto& spec : layout.params()) {
    const float* w = p.data() + spec.offset;
    if (spec.shape.size() == 1) {
      for (size_t i = 0; i < spec.size; ++i) ASSERT_EQ(w[i], 0.0f) << spec.name;
      continue;
    }
    const size_t rows = static_cast<size_t>(spec.shape[0]), cols = spec.size / rows;
    if (spec.name.rfind("conv", 0) == 0) {
      const double bound =
          std::sqrt(6.0 / ((spec.shape[1] + spec.shape[0]) * 9.0));  // fan_in + fan_out
      double mx = 0.0, mean = 0.0, sq = 0.0;
      for (size_t i = 0; i < spec.size; ++i) {
        mx = std::max(mx, std::abs(static_cast<double>(w[i])));
        mean += w[i];
        sq += static_cast<double>(w[i]) * w[i];
      }
      mean /= static_cast<double>(spec.size);
      EXPECT_LE(mx, bound) << spec.name;
      EXPECT_GT(mx, 0.95 * bound) << spec.name;
      EXPECT_NEAR(mean, 0.0, 0.1 * bound) << spec.name;
      // U(-b, b) has variance b^2 / 3.
      EXPECT_NEAR(sq / static_cast<double>(spec.size), bound * bound / 3.0, 0.15 * bound * bound)
          << spec.name;
    } else if (spec.name.rfind("lstm", 0) == 0) {
      double mx = 0.0;
      for (size_t i = 0; i < spec.size; ++i) mx = std::max(mx, std::abs(static_cast<double>(w[i])));
      EXPECT_LE(mx, 1.0 / 16.0) << spec.name;
      EXPECT_GT(mx, 0.99 / 16.0) << spec.name;
    } else {
      const double target = spec.name.rfind("actor", 0) == 0 ? 0.01 : 1.0;
      for (size_t row = 0; row < rows; ++row) {
        double sq = 0.0;
        for (size_t j = 0; j < cols; ++j)
          sq += static_cast<double>(w[row * cols + j]) * w[row * cols + j];
        EXPECT_NEAR(std::sqrt(sq), target, 1e-6 * target) << spec.name << " row " << row;
      }
    }
  }
}

template <typename T>
struct Inputs {
  std::vector<T> params, obs, h, c;
};

template <typename T>
Inputs<T> RandomInputs(const ActorCritic<T>& net, int batch, uint64_t seed) {
  Inputs<T> in;
  const auto& cfg = net.layout().config();
  in.params.resize(net.num_params());
  net.Initialize(seed, in.params.data());
  Rng rng(seed + 1000);
  // Non-zero biases so that their gradients and the ELU's both branches are exercised.
  for (const auto& spec : net.layout().params()) {
    if (spec.shape.size() == 1) {
      for (size_t i = 0; i < spec.size; ++i) {
        in.params[spec.offset + i] = static_cast<T>(rng.Uniform(-0.1, 0.1));
      }
    }
  }
  const size_t b = static_cast<size_t>(batch);
  in.obs.resize(b * cfg.in_height * cfg.in_width);
  for (auto& v : in.obs) v = static_cast<T>(rng.Uniform(0.0, 1.0));
  in.h.resize(b * cfg.hidden);
  in.c.resize(b * cfg.hidden);
  for (auto& v : in.h) v = static_cast<T>(rng.Uniform(-0.5, 0.5));
  for (auto& v : in.c) v = static_cast<T>(rng.Uniform(-1.0, 1.0));
  return in;
}

TEST(ActorCriticTest, BatchedForwardEqualsPerRobotForward) {
  ActorCritic<float> net;
  const int batch = 5, hid = net.hidden(), na = net.actions();
  const auto in = RandomInputs(net, batch, 3);
  const size_t obs_size = 42 * 42;
  std::vector<float> v(batch), lp(batch * na), h(batch * hid), c(batch * hid);
  auto cache = net.NewCache(batch);
  net.Forward(in.params.data(), batch, in.obs.data(), in.h.data(), in.c.data(), v.data(), lp.data(),
              h.data(), c.data(), cache.get());
  for (int b = 0; b < batch; ++b) {
    double s = 0.0;
    for (int j = 0; j < na; ++j) s += std::exp(lp[b * na + j]);
    EXPECT_NEAR(s, 1.0, 1e-5);
    float v1, lp1[4];
    std::vector<float> h1(hid), c1(hid);
    net.Forward(in.params.data(), 1, in.obs.data() + b * obs_size, in.h.data() + b * hid,
                in.c.data() + b * hid, &v1, lp1, h1.data(), c1.data(), nullptr);
    EXPECT_NEAR(v1, v[b], 1e-5);
    for (int j = 0; j < na; ++j) EXPECT_NEAR(lp1[j], lp[b * na + j], 1e-5);
    for (int j = 0; j < hid; ++j) {
      ASSERT_NEAR(h1[j], h[b * hid + j], 1e-5);
      ASSERT_NEAR(c1[j], c[b * hid + j], 1e-5);
    }
  }
  // In-place state update (h_out = h, c_out = c) gives the same.
  auto h2 = in.h, c2 = in.c;
  std::vector<float> v2(batch), lp2(batch * na);
  net.Forward(in.params.data(), batch, in.obs.data(), h2.data(), c2.data(), v2.data(), lp2.data(),
              h2.data(), c2.data(), nullptr);
  EXPECT_EQ(h2, h);
  EXPECT_EQ(c2, c);
  EXPECT_EQ(v2, v);
  // A cache too small is refused.
  auto small = net.NewCache(2);
  EXPECT_THROW(net.Forward(in.params.data(), batch, in.obs.data(), in.h.data(), in.c.data(),
                           v.data(), lp.data(), h.data(), c.data(), small.get()),
               std::invalid_argument);
}

// The forward's two LSTM products (PackedWeights: packed panels, or the weights where they
// lie) give the same outputs up to float rounding, and the backward that follows the
// same gradient.
TEST(ActorCriticTest, LstmPanelsAndInPlaceWeightsAgree) {
  ActorCritic<float> net;
  const int hid = net.hidden(), na = net.actions();
  for (int batch : {1, 8, 13}) {
    const auto in = RandomInputs(net, batch, 50 + static_cast<uint64_t>(batch));
    PackedWeights<float> panels;
    net.Pack(in.params.data(), &panels, /*lstm_panels=*/true);
    // The in-place path, from a pack that had panels before and is repacked without them
    // (it must not use the stale ones).
    PackedWeights<float> repacked;
    net.Pack(in.params.data(), &repacked, true);
    net.Pack(in.params.data(), &repacked, false);
    EXPECT_FALSE(repacked.lstm_panels);
    std::vector<float> v[2], lp[2], h[2], c[2], g[2];
    for (int k = 0; k < 2; ++k) {
      const PackedWeights<float>* pack = k == 0 ? &panels : &repacked;
      v[k].resize(batch);
      lp[k].resize(static_cast<size_t>(batch) * na);
      h[k].resize(static_cast<size_t>(batch) * hid);
      c[k].resize(static_cast<size_t>(batch) * hid);
      auto cache = net.NewCache(batch);
      net.Forward(in.params.data(), batch, in.obs.data(), in.h.data(), in.c.data(), v[k].data(),
                  lp[k].data(), h[k].data(), c[k].data(), cache.get(), pack);
      std::vector<float> dv(static_cast<size_t>(batch), 1.0f), dl(lp[k].size(), 0.25f);
      g[k].assign(net.num_params(), 0.0f);
      net.Backward(in.params.data(), *cache, dv.data(), dl.data(), nullptr, nullptr, g[k].data(),
                   nullptr, nullptr, pack);
    }
    for (int b = 0; b < batch; ++b) EXPECT_NEAR(v[0][b], v[1][b], 1e-5) << batch;
    for (size_t i = 0; i < lp[0].size(); ++i) ASSERT_NEAR(lp[0][i], lp[1][i], 1e-5) << batch;
    for (size_t i = 0; i < h[0].size(); ++i) {
      ASSERT_NEAR(h[0][i], h[1][i], 1e-5) << batch;
      ASSERT_NEAR(c[0][i], c[1][i], 1e-5) << batch;
    }
    double scale = 0.0;
    for (float x : g[0]) scale = std::max(scale, std::abs(static_cast<double>(x)));
    for (size_t i = 0; i < g[0].size(); ++i) {
      ASSERT_NEAR(g[0][i], g[1][i], 1e-5 * scale) << batch << " at " << i;
    }
  }
}

// Scalar test loss of one step: random projections of every output.
struct StepProjection {
  std::vector<double> wv, wl, wh, wc;
};

double StepLoss(const ActorCritic<double>& net, const Inputs<double>& in, int batch,
                const StepProjection& w, ActorCriticCache<double>* cache, std::vector<double>* lp) {
  const int hid = net.hidden(), na = net.actions();
  std::vector<double> v(batch), h(batch * hid), c(batch * hid);
  lp->resize(static_cast<size_t>(batch) * na);
  net.Forward(in.params.data(), batch, in.obs.data(), in.h.data(), in.c.data(), v.data(),
              lp->data(), h.data(), c.data(), cache);
  return Dot(w.wv.data(), v.data(), v.size()) + Dot(w.wl.data(), lp->data(), lp->size()) +
         Dot(w.wh.data(), h.data(), h.size()) + Dot(w.wc.data(), c.data(), c.size());
}

void CheckNetworkGradient(const ActorCriticConfig& config, int batch, int checks_per_tensor,
                          uint64_t seed) {
  ActorCritic<double> net(config);
  const int hid = net.hidden(), na = net.actions();
  auto in = RandomInputs(net, batch, seed);
  Rng rng(seed + 7);
  StepProjection w;
  w.wv = RandomVector(&rng, batch);
  w.wl = RandomVector(&rng, static_cast<size_t>(batch) * na);
  w.wh = RandomVector(&rng, static_cast<size_t>(batch) * hid);
  w.wc = RandomVector(&rng, static_cast<size_t>(batch) * hid);
  auto cache = net.NewCache(batch);
  std::vector<double> lp;
  StepLoss(net, in, batch, w, cache.get(), &lp);
  std::vector<double> dlogits(lp.size(), 0.0);
  LogSoftmaxBackward(batch, na, lp.data(), w.wl.data(), dlogits.data());
  std::vector<double> grads(net.num_params(), 0.0), dh(in.h.size()), dc(in.c.size());
  net.Backward(in.params.data(), *cache, w.wv.data(), dlogits.data(), w.wh.data(), w.wc.data(),
               grads.data(), dh.data(), dc.data());

  auto loss = [&] {
    std::vector<double> scratch;
    return StepLoss(net, in, batch, w, nullptr, &scratch);
  };
  uint64_t s = seed * 100;
  for (const auto& spec : net.layout().params()) {
    GradCheckOptions opts;
    opts.num_checks = checks_per_tensor;
    opts.seed = ++s;
    const auto r = CheckGradient(in.params.data() + spec.offset, spec.size,
                                 grads.data() + spec.offset, loss, opts);
    EXPECT_LT(r.max_rel_error, 1e-6) << spec.name << ": " << r.Describe();
    EXPECT_GT(r.max_abs_analytic, 0.0) << spec.name;
  }
  GradCheckOptions opts;
  opts.num_checks = 2 * checks_per_tensor;
  const auto rh = CheckGradient(in.h.data(), in.h.size(), dh.data(), loss, opts);
  EXPECT_LT(rh.max_rel_error, 1e-6) << "h: " << rh.Describe();
  const auto rc = CheckGradient(in.c.data(), in.c.size(), dc.data(), loss, opts);
  EXPECT_LT(rc.max_rel_error, 1e-6) << "c: " << rc.Describe();
}

TEST(ActorCriticGradientTest, SmallNetworkEveryTensor) {
  CheckNetworkGradient(SmallConfig(), 3, 60, 5);
}

TEST(ActorCriticGradientTest, FullNetwork42x42) {
  CheckNetworkGradient(ActorCriticConfig{}, 2, 4, 6);
}

// The A3C loss over a rollout, with BPTT through the LSTM state, against central
// differences of the loss (targets R_t and gae_t held fixed, as the loss defines them).
TEST(ActorCriticGradientTest, RolloutLossWithBptt) {
  for (const bool done : {false, true}) {
    const ActorCriticConfig config = SmallConfig();
    ActorCritic<double> net(config);
    const int steps = 4, batch = 2, hid = net.hidden(), na = net.actions();
    const size_t obs_size = static_cast<size_t>(config.in_height) * config.in_width;
    auto in = RandomInputs(net, batch, 17);
    Rng rng(99);
    std::vector<double> obs((steps + 1) * batch * obs_size);
    for (auto& v : obs) v = rng.Uniform(0.0, 1.0);
    std::vector<int> actions(steps * batch);
    for (auto& a : actions) a = static_cast<int>(rng.UniformInt(0, na - 1));
    std::vector<double> rewards = RandomVector(&rng, steps * batch, -1.5, 1.5);
    A3cHyper hyper;
    hyper.gae_lambda = 0.9;
    hyper.entropy_coef = 0.05;

    std::vector<std::unique_ptr<ActorCriticCache<double>>> caches;
    for (int t = 0; t < steps; ++t) caches.push_back(net.NewCache(batch));
    std::vector<double> values(steps * batch), lps(steps * batch * na), bootstrap(batch, 0.0);
    // Runs the rollout from in.h, in.c; fills values, lps and (unless done) bootstrap.
    auto rollout = [&](bool keep) {
      std::vector<double> h = in.h, c = in.c;
      for (int t = 0; t < steps; ++t) {
        net.Forward(in.params.data(), batch, obs.data() + t * batch * obs_size, h.data(), c.data(),
                    values.data() + t * batch, lps.data() + t * batch * na, h.data(), c.data(),
                    keep ? caches[t].get() : nullptr);
      }
      if (!done && keep) {
        std::vector<double> lp(batch * na);
        net.Forward(in.params.data(), batch, obs.data() + steps * batch * obs_size, h.data(),
                    c.data(), bootstrap.data(), lp.data(), h.data(), c.data(), nullptr);
      }
    };
    rollout(true);
    const std::vector<double> boot = bootstrap;  // detached, like R = value.detach()
    std::vector<double> dvalues(values.size()), dlogits(lps.size());
    const double loss0 =
        A3cLoss(steps, batch, na, values.data(), lps.data(), actions.data(), rewards.data(),
                boot.data(), hyper, dvalues.data(), dlogits.data());
    std::vector<double> grads(net.num_params(), 0.0), dh(batch * hid, 0.0), dc(batch * hid, 0.0);
    for (int t = steps - 1; t >= 0; --t) {
      net.Backward(in.params.data(), *caches[t], dvalues.data() + t * batch,
                   dlogits.data() + t * batch * na, dh.data(), dc.data(), grads.data(), dh.data(),
                   dc.data());
    }

    std::vector<double> ret(values.size()), gae(values.size());
    A3cTargets(steps, batch, values.data(), rewards.data(), boot.data(), hyper, ret.data(),
               gae.data());
    auto surrogate = [&] {
      rollout(false);
      double l = 0.0;
      for (int k = 0; k < steps * batch; ++k) {
        const double* lp = lps.data() + k * na;
        double ent = 0.0;
        for (int j = 0; j < na; ++j) ent -= std::exp(lp[j]) * lp[j];
        l += -lp[actions[k]] * gae[k] - hyper.entropy_coef * ent +
             hyper.value_coef * 0.5 * (ret[k] - values[k]) * (ret[k] - values[k]);
      }
      return l;
    };
    EXPECT_NEAR(surrogate(), loss0, 1e-12);
    uint64_t s = 500;
    for (const auto& spec : net.layout().params()) {
      GradCheckOptions opts;
      opts.num_checks = 40;
      // The rollout loss sums 8 robot-steps, so the difference quotient's round-off
      // (~ulp(loss) / eps) is larger than for one step; a wider step keeps it under the
      // tolerance, and the truncation error (~eps^2) stays far below it.
      opts.eps = 3e-5;
      opts.seed = ++s;
      const auto r = CheckGradient(in.params.data() + spec.offset, spec.size,
                                   grads.data() + spec.offset, surrogate, opts);
      EXPECT_LT(r.max_rel_error, 1e-6)
          << "done=" << done << " " << spec.name << ": " << r.Describe();
    }
    GradCheckOptions opts;
    opts.num_checks = 100;
    const auto rh = CheckGradient(in.h.data(), in.h.size(), dh.data(), surrogate, opts);
    EXPECT_LT(rh.max_rel_error, 1e-6) << "h0: " << rh.Describe();
    const auto rc = CheckGradient(in.c.data(), in.c.size(), dc.data(), surrogate, opts);
    EXPECT_LT(rc.max_rel_error, 1e-6) << "c0: " << rc.Describe();
  }
}

// Float Forward / Backward agree with double on the full network.
TEST(ActorCriticTest, FloatMatchesDouble) {
  ActorCritic<double> netd;
  ActorCritic<float> netf;
  const int batch = 3, hid = netd.hidden(), na = netd.actions();
  const auto ind = RandomInputs(netd, batch, 8);
  Inputs<float> inf;
  inf.params.assign(ind.params.begin(), ind.params.end());
  inf.obs.assign(ind.obs.begin(), ind.obs.end());
  inf.h.assign(ind.h.begin(), ind.h.end());
  inf.c.assign(ind.c.begin(), ind.c.end());
  Rng rng(4);
  const auto dv = RandomVector(&rng, batch);
  const auto dz = RandomVector(&rng, batch * na);
  const auto dho = RandomVector(&rng, batch * hid);
  const auto dco = RandomVector(&rng, batch * hid);
  std::vector<double> vd(batch), lpd(batch * na), hd(batch * hid), cd(batch * hid);
  std::vector<double> gd(netd.num_params(), 0.0), dhd(batch * hid), dcd(batch * hid);
  auto cached = netd.NewCache(batch);
  netd.Forward(ind.params.data(), batch, ind.obs.data(), ind.h.data(), ind.c.data(), vd.data(),
               lpd.data(), hd.data(), cd.data(), cached.get());
  netd.Backward(ind.params.data(), *cached, dv.data(), dz.data(), dho.data(), dco.data(), gd.data(),
                dhd.data(), dcd.data());
  std::vector<float> vf(batch), lpf(batch * na), hf(batch * hid), cf(batch * hid);
  std::vector<float> gf(netf.num_params(), 0.0f), dhf(batch * hid), dcf(batch * hid);
  std::vector<float> dvf(dv.begin(), dv.end()), dzf(dz.begin(), dz.end()),
      dhof(dho.begin(), dho.end()), dcof(dco.begin(), dco.end());
  auto cachef = netf.NewCache(batch);
  netf.Forward(inf.params.data(), batch, inf.obs.data(), inf.h.data(), inf.c.data(), vf.data(),
               lpf.data(), hf.data(), cf.data(), cachef.get());
  netf.Backward(inf.params.data(), *cachef, dvf.data(), dzf.data(), dhof.data(), dcof.data(),
                gf.data(), dhf.data(), dcf.data());
  for (int b = 0; b < batch; ++b) EXPECT_NEAR(vf[b], vd[b], 1e-5);
  for (size_t i = 0; i < lpd.size(); ++i) EXPECT_NEAR(lpf[i], lpd[i], 1e-5);
  for (const auto& spec : netd.layout().params()) {
    double num = 0.0, den = 0.0;
    for (size_t i = spec.offset; i < spec.offset + spec.size; ++i) {
      num += (gf[i] - gd[i]) * (gf[i] - gd[i]);
      den += gd[i] * gd[i];
    }
    EXPECT_LT(std::sqrt(num / den), 1e-5) << spec.name;
  }
  for (size_t i = 0; i < dhd.size(); ++i) EXPECT_NEAR(dhf[i], dhd[i], 1e-5);
}

// BackwardRollout (one product over all steps for the LSTM's gradients) against Backward
// called step by step with the state gradient carried between calls.
template <typename T>
void CheckRolloutBackward(const ActorCriticConfig& config, int steps, int batch, double tol) {
  ActorCritic<T> net(config);
  const int hid = net.hidden(), na = net.actions();
  auto in = RandomInputs(net, batch, 41);
  Rng rng(42);
  const size_t plane = static_cast<size_t>(config.in_height) * config.in_width;
  std::vector<T> obs(static_cast<size_t>(steps) * batch * plane);
  for (auto& v : obs) v = static_cast<T>(rng.Uniform(0.0, 1.0));
  std::vector<std::unique_ptr<ActorCriticCache<T>>> caches;
  std::vector<const ActorCriticCache<T>*> ptrs;
  std::vector<T> h = in.h, c = in.c, v(batch), lp(static_cast<size_t>(batch) * na);
  for (int t = 0; t < steps; ++t) {
    caches.push_back(net.NewCache(batch));
    ptrs.push_back(caches.back().get());
    net.Forward(in.params.data(), batch, obs.data() + t * batch * plane, h.data(), c.data(),
                v.data(), lp.data(), h.data(), c.data(), caches.back().get());
  }
  auto rnd = [&](size_t n) {
    std::vector<T> x(n);
    for (auto& e : x) e = static_cast<T>(rng.Uniform(-1.0, 1.0));
    return x;
  };
  const auto dvalue = rnd(static_cast<size_t>(steps) * batch);
  const auto dlogits = rnd(static_cast<size_t>(steps) * batch * na);
  const auto dh_out = rnd(static_cast<size_t>(batch) * hid);
  const auto dc_out = rnd(static_cast<size_t>(batch) * hid);

  std::vector<T> g_steps(net.num_params(), T(0)), dh = dh_out, dc = dc_out;
  for (int t = steps - 1; t >= 0; --t) {
    net.Backward(in.params.data(), *caches[static_cast<size_t>(t)], dvalue.data() + t * batch,
                 dlogits.data() + t * batch * na, dh.data(), dc.data(), g_steps.data(), dh.data(),
                 dc.data());
  }
  std::vector<T> g_roll(net.num_params(), T(0)), dh_r(dh.size()), dc_r(dc.size());
  PackedWeights<T> pack;
  net.Pack(in.params.data(), &pack);
  net.BackwardRollout(in.params.data(), ptrs.data(), steps, dvalue.data(), dlogits.data(),
                      dh_out.data(), dc_out.data(), g_roll.data(), dh_r.data(), dc_r.data(), &pack);
  for (const auto& spec : net.layout().params()) {
    double scale = 1e-12;
    for (size_t i = 0; i < spec.size; ++i) {
      scale = std::max(scale, std::abs(static_cast<double>(g_steps[spec.offset + i])));
    }
    for (size_t i = 0; i < spec.size; ++i) {
      ASSERT_NEAR(static_cast<double>(g_roll[spec.offset + i]),
                  static_cast<double>(g_steps[spec.offset + i]), tol * scale)
          << spec.name << " " << i;
    }
  }
  for (size_t i = 0; i < dh.size(); ++i) {
    ASSERT_NEAR(static_cast<double>(dh_r[i]), static_cast<double>(dh[i]), tol) << i;
    ASSERT_NEAR(static_cast<double>(dc_r[i]), static_cast<double>(dc[i]), tol) << i;
  }
  // Accumulating adds into what grads holds; overwriting (the trainer's use) ignores it,
  // even NaN, and gives the same bits as accumulating into zeros.
  std::vector<T> g_plus(net.num_params(), T(0.5)), g_over(net.num_params(), std::nan(""));
  net.BackwardRollout(in.params.data(), ptrs.data(), steps, dvalue.data(), dlogits.data(),
                      dh_out.data(), dc_out.data(), g_plus.data(), nullptr, nullptr, &pack);
  double sq = -1.0;
  net.BackwardRollout(in.params.data(), ptrs.data(), steps, dvalue.data(), dlogits.data(),
                      dh_out.data(), dc_out.data(), g_over.data(), nullptr, nullptr, &pack,
                      /*accumulate=*/false, &sq);
  double want_sq = 0.0;
  for (T x : g_roll) want_sq += static_cast<double>(x) * static_cast<double>(x);
  EXPECT_NEAR(sq, want_sq, 1e-5 * want_sq);  // the squared norm of the whole gradient
  double sq_plus = -1.0, want_plus = 0.0;
  std::vector<T> g_plus2(net.num_params(), T(0.5));
  net.BackwardRollout(in.params.data(), ptrs.data(), steps, dvalue.data(), dlogits.data(),
                      dh_out.data(), dc_out.data(), g_plus2.data(), nullptr, nullptr, &pack,
                      /*accumulate=*/true, &sq_plus);
  for (T x : g_plus2) want_plus += static_cast<double>(x) * static_cast<double>(x);
  EXPECT_NEAR(sq_plus, want_plus, 1e-5 * want_plus);  // of what grads holds after the call
  for (size_t i = 0; i < g_roll.size(); ++i) {
    ASSERT_EQ(g_over[i], g_roll[i]) << i;
    ASSERT_NEAR(static_cast<double>(g_plus[i]), static_cast<double>(g_roll[i]) + 0.5,
                1e-6 * (1.0 + std::abs(static_cast<double>(g_roll[i]))))
        << i;
  }
  // Without state outputs and with zero state inputs it runs too (the trainer's use).
  std::vector<T> g0(net.num_params(), T(0));
  net.BackwardRollout(in.params.data(), ptrs.data(), steps, dvalue.data(), dlogits.data(), nullptr,
                      nullptr, g0.data(), nullptr, nullptr);
  // A mixed-batch rollout is refused.
  auto other = net.NewCache(batch + 1);
  std::vector<T> h1(static_cast<size_t>(batch + 1) * hid, T(0)),
      c1 = h1, v1(batch + 1), lp1(static_cast<size_t>(batch + 1) * na),
      o1(static_cast<size_t>(batch + 1) * plane, T(0));
  net.Forward(in.params.data(), batch + 1, o1.data(), h1.data(), c1.data(), v1.data(), lp1.data(),
              h1.data(), c1.data(), other.get());
  ptrs.push_back(other.get());
  std::vector<T> dv2(static_cast<size_t>(steps + 1) * (batch + 1)),
      dl2(static_cast<size_t>(steps + 1) * (batch + 1) * na);
  EXPECT_THROW(net.BackwardRollout(in.params.data(), ptrs.data(), steps + 1, dv2.data(), dl2.data(),
                                   nullptr, nullptr, g0.data(), nullptr, nullptr),
               std::invalid_argument);
}

TEST(ActorCriticRolloutTest, BackwardRolloutEqualsStepByStepBackward) {
  CheckRolloutBackward<double>(SmallConfig(), 5, 3, 1e-12);
  CheckRolloutBackward<double>(ActorCriticConfig{}, 3, 2, 1e-12);
  // Float: the network's shapes, on the register-tile kernels (simd.h).
  CheckRolloutBackward<float>(ActorCriticConfig{}, 6, 8, 2e-4);
}

}  // namespace
}  // namespace deepig::nn
