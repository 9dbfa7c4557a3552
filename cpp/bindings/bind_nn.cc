// Bindings of the MR-A3C network (deepig/nn): plain functions on flat float32 parameter
// vectors, for the golden tests against PyTorch and for Python-side tools. Inputs are
// validated here; the kernels then run with the GIL released.
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bindings/bindings.h"
#include "deepig/env/config.h"
#include "deepig/nn/a3c_loss.h"
#include "deepig/nn/actor_critic.h"
#include "deepig/nn/adam.h"

namespace deepig::bindings {

namespace {

FloatArray CopyOf(const float* data, const std::vector<py::ssize_t>& shape) {
  FloatArray a(shape);
  std::copy(data, data + a.size(), a.mutable_data());
  return a;
}

double CheckedHyper(double v, const char* name, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    std::ostringstream os;
    os << name << " must be in [" << lo << ", " << hi << "], got " << v;
    throw py::value_error(os.str());
  }
  return v;
}

// The LSTM size an (B, hidden) state array selects (ValueError for another shape or a
// size outside [1, a3c::kMaxHidden]).
py::ssize_t StateWidth(const FloatArray& state, py::ssize_t batch, const char* name) {
  if (state.ndim() != 2 || state.shape(0) != batch || state.shape(1) < 1 ||
      state.shape(1) > a3c::kMaxHidden) {
    throw py::value_error(std::string(name) + " must have shape (B, hidden) = (" +
                          std::to_string(batch) + ", hidden) with hidden in [1, " +
                          std::to_string(a3c::kMaxHidden) + "], got " +
                          ShapeString(ShapeOf(state)));
  }
  return state.shape(1);
}

}  // namespace

void InitNn(py::module_& mod) {
  mod.def(
      "nn_param_specs",
      [](const py::object& h, const py::object& w, const py::object& hidden,
         const py::object& channels) {
        const nn::ActorCriticLayout layout(
            NetConfigFrom(IntArg(h, "in_height", 1, 4096), IntArg(w, "in_width", 1, 4096),
                          IntArg(hidden, "hidden", 1, a3c::kMaxHidden),
                          IntArg(channels, "channels", 1, a3c::kMaxChannels)));
        py::list out;
        for (const auto& p : layout.params()) {
          py::tuple shape(p.shape.size());
          for (size_t i = 0; i < p.shape.size(); ++i) shape[i] = p.shape[i];
          out.append(py::make_tuple(p.name, shape));
        }
        return out;
      },
      py::arg("in_height") = 42, py::arg("in_width") = 42,
      py::arg("hidden") = a3c::TrainerConfig{}.hidden,
      py::arg("channels") = a3c::TrainerConfig{}.channels,
      "The network's parameter tensors in order, as (name, shape) pairs: the names, shapes "
      "and order of the PyTorch ActorCritic's named_parameters(). The flat parameter vector "
      "is their concatenation (each tensor row-major).");

  mod.def(
      "nn_init",
      [](const py::object& seed, const py::object& h, const py::object& w, const py::object& hidden,
         const py::object& channels) {
        const nn::ActorCritic<float> net(
            NetConfigFrom(IntArg(h, "in_height", 1, 4096), IntArg(w, "in_width", 1, 4096),
                          IntArg(hidden, "hidden", 1, a3c::kMaxHidden),
                          IntArg(channels, "channels", 1, a3c::kMaxChannels)));
        FloatArray out({static_cast<py::ssize_t>(net.num_params())});
        const uint64_t s = SeedFrom(seed);
        float* p = out.mutable_data();
        {
          py::gil_scoped_release release;
          net.Initialize(s, p);
        }
        return out;
      },
      py::arg("seed"), py::arg("in_height") = 42, py::arg("in_width") = 42,
      py::arg("hidden") = a3c::TrainerConfig{}.hidden,
      py::arg("channels") = a3c::TrainerConfig{}.channels,
      "The reference initialisation (ikostrikov/pytorch-a3c) as flat float32 parameters, "
      "deterministic in seed.");

  mod.def(
      "nn_forward",
      [](const py::object& params_obj, const py::object& obs_obj, const py::object& h_obj,
         const py::object& c_obj, const py::object& channels) {
        FloatArray obs = AsFloat(obs_obj, "obs");
        if (obs.ndim() != 4 || obs.shape(0) < 1 || obs.shape(1) != 1 || obs.shape(2) < 1 ||
            obs.shape(3) < 1) {
          throw py::value_error("obs must have shape (B, 1, H, W) with B, H, W >= 1, got " +
                                ShapeString(ShapeOf(obs)));
        }
        const py::ssize_t batch = obs.shape(0);
        FloatArray h = AsFloat(h_obj, "h"), c = AsFloat(c_obj, "c");
        const nn::ActorCritic<float> net(
            NetConfigFrom(obs.shape(2), obs.shape(3), StateWidth(h, batch, "h"),
                          IntArg(channels, "channels", 1, a3c::kMaxChannels)));
        FloatArray params = FlatParams(params_obj, net.layout().num_params(), "params");
        const py::ssize_t hid = net.hidden(), na = net.actions();
        RequireShape(h, {batch, hid}, "h", "B x hidden");
        RequireShape(c, {batch, hid}, "c", "B x hidden");
        FloatArray value({batch}), log_probs({batch, na}), h_out({batch, hid}), c_out({batch, hid});
        const int b = static_cast<int>(batch);
        float* v = value.mutable_data();
        float* lp = log_probs.mutable_data();
        float* ho = h_out.mutable_data();
        float* co = c_out.mutable_data();
        {
          py::gil_scoped_release release;
          auto cache = net.NewCache(b);
          net.Forward(params.data(), b, obs.data(), h.data(), c.data(), v, lp, ho, co, cache.get());
        }
        return py::make_tuple(value, log_probs, h_out, c_out);
      },
      py::arg("params"), py::arg("obs"), py::arg("h"), py::arg("c"),
      py::arg("channels") = a3c::TrainerConfig{}.channels,
      "One step of the network for B robots: obs (B, 1, H, W) (H, W select the layout), "
      "h, c (B, hidden) (their width selects the LSTM's size; the paper's is 256). Returns (value "
      "(B,), log_probs (B, 4), h_out, c_out), float32.");

  mod.def(
      "nn_rollout_loss_and_grad",
      [](const py::object& params_obj, const py::object& obs_obj, const py::object& h0_obj,
         const py::object& c0_obj, const py::object& actions_obj, const py::object& rewards_obj,
         bool done, double gamma, double gae_lambda, double value_coef, double entropy_coef,
         double collision_penalty, const py::object& channels) {
        // Shapes: T and B from actions.
        py::array actions_arr;
        try {
          actions_arr = py::array::ensure(actions_obj);
        } catch (py::error_already_set&) {
        }
        if (!actions_arr || actions_arr.ndim() != 2 || actions_arr.shape(0) < 1 ||
            actions_arr.shape(1) < 1) {
          throw py::value_error(
              "actions must be an array of shape (T, B) with T, B >= 1" +
              (actions_arr ? ", got " + ShapeString(ShapeOf(actions_arr)) : std::string()));
        }
        const py::ssize_t steps = actions_arr.shape(0), batch = actions_arr.shape(1);
        const std::vector<int> actions = ActionsFromArray(actions_arr, {steps, batch}, "actions");

        FloatArray obs = AsFloat(obs_obj, "obs");
        if (obs.ndim() != 5 || obs.shape(1) != batch || obs.shape(2) != 1 || obs.shape(3) < 1 ||
            obs.shape(4) < 1 || !(obs.shape(0) == steps + 1 || (done && obs.shape(0) == steps))) {
          throw py::value_error(
              "obs must have shape (T + 1, B, 1, H, W) = (" + std::to_string(steps + 1) + ", " +
              std::to_string(batch) + ", 1, H, W): the T observations of the rollout and the " +
              "one after it, for the bootstrap value" +
              (done ? " (or (T, B, 1, H, W) when done, as the bootstrap is then 0)" : "") +
              "; got " + ShapeString(ShapeOf(obs)));
        }
        FloatArray h0 = AsFloat(h0_obj, "h0"), c0 = AsFloat(c0_obj, "c0");
        const nn::ActorCritic<float> net(
            NetConfigFrom(obs.shape(3), obs.shape(4), StateWidth(h0, batch, "h0"),
                          IntArg(channels, "channels", 1, a3c::kMaxChannels)));
        FloatArray params = FlatParams(params_obj, net.layout().num_params(), "params");
        const py::ssize_t hid = net.hidden(), na = net.actions();
        RequireShape(h0, {batch, hid}, "h0", "B x hidden");
        RequireShape(c0, {batch, hid}, "c0", "B x hidden");
        FloatArray rewards = AsFloat(rewards_obj, "rewards");
        RequireShape(rewards, {steps, batch}, "rewards", "T x B");
        RequireFinite(rewards, "rewards");
        nn::A3cHyper hyper;
        hyper.gamma = CheckedHyper(gamma, "gamma", 0.0, 1.0);
        hyper.gae_lambda = CheckedHyper(gae_lambda, "gae_lambda", 0.0, 1.0);
        hyper.value_coef = CheckedHyper(value_coef, "value_coef", 0.0, 1e6);
        hyper.entropy_coef = CheckedHyper(entropy_coef, "entropy_coef", 0.0, 1e6);
        hyper.reward_min = nn::RewardMinFor(
            CheckedHyper(collision_penalty, "collision_penalty", 0.0, kMaxCollisionPenalty));

        FloatArray grads({static_cast<py::ssize_t>(net.num_params())});
        FloatArray values({steps, batch}), log_probs({steps, batch, na});
        float* g = grads.mutable_data();
        float* v = values.mutable_data();
        float* lp = log_probs.mutable_data();
        const int t_max = static_cast<int>(steps), b = static_cast<int>(batch);
        const int a_n = static_cast<int>(na);
        const size_t obs_step = static_cast<size_t>(batch) * obs.shape(3) * obs.shape(4);
        const size_t state = static_cast<size_t>(batch) * hid;
        float loss = 0.0f;
        {
          py::gil_scoped_release release;
          std::vector<std::unique_ptr<nn::ActorCriticCache<float>>> caches;
          for (int t = 0; t < t_max; ++t) caches.push_back(net.NewCache(b));
          std::vector<float> h(h0.data(), h0.data() + state), c(c0.data(), c0.data() + state);
          for (int t = 0; t < t_max; ++t) {
            net.Forward(params.data(), b, obs.data() + t * obs_step, h.data(), c.data(),
                        v + static_cast<size_t>(t) * b, lp + static_cast<size_t>(t) * b * a_n,
                        h.data(), c.data(), caches[static_cast<size_t>(t)].get());
          }
          std::vector<float> bootstrap(static_cast<size_t>(b), 0.0f);
          if (!done) {
            std::vector<float> lp_next(static_cast<size_t>(b) * a_n);
            net.Forward(params.data(), b, obs.data() + t_max * obs_step, h.data(), c.data(),
                        bootstrap.data(), lp_next.data(), h.data(), c.data(), nullptr);
          }
          std::vector<float> dvalues(static_cast<size_t>(t_max) * b),
              dlogits(static_cast<size_t>(t_max) * b * a_n);
          loss = nn::A3cLoss<float>(t_max, b, a_n, v, lp, actions.data(), rewards.data(),
                                    bootstrap.data(), hyper, dvalues.data(), dlogits.data());
          std::fill(g, g + net.num_params(), 0.0f);
          std::vector<const nn::ActorCriticCache<float>*> ptrs;
          for (const auto& cache : caches) ptrs.push_back(cache.get());
          net.BackwardRollout(params.data(), ptrs.data(), t_max, dvalues.data(), dlogits.data(),
                              nullptr, nullptr, g, nullptr, nullptr);
        }
        return py::make_tuple(static_cast<double>(loss), grads, values, log_probs);
      },
      py::arg("params"), py::arg("obs"), py::arg("h0"), py::arg("c0"), py::arg("actions"),
      py::arg("rewards"), py::arg("done"), py::arg("gamma") = nn::A3cHyper{}.gamma,
      py::arg("gae_lambda") = nn::A3cHyper{}.gae_lambda,
      py::arg("value_coef") = nn::A3cHyper{}.value_coef,
      py::arg("entropy_coef") = nn::A3cHyper{}.entropy_coef, py::arg("collision_penalty") = 1.0,
      py::arg("channels") = a3c::TrainerConfig{}.channels,
      "The A3C loss of one rollout of T steps for B robots and its gradient by BPTT (the "
      "classic pytorch-a3c train.py loss, rewards clipped to [-max(1, collision_penalty), 1] "
      "as the trainer clips them, summed over robots). "
      "obs (T + 1, B, 1, H, W): the T observations and the one after the rollout, whose value "
      "(from the state after step T) is the bootstrap R when done is False; when done is "
      "True the bootstrap is 0 and obs may also be (T, B, 1, H, W). h0, c0 (B, hidden): the "
      "LSTM state before step 0 (treated as constants; their width selects the LSTM's size). "
      "actions (T, B) in 0..3, rewards (T, B). "
      "Returns (loss, grads (P,) float32, values (T, B), log_probs (T, B, 4)).");

  mod.def(
      "nn_adam_step",
      [](const py::object& params_obj, const py::object& grads_obj, const py::object& m_obj,
         const py::object& v_obj, int64_t step, double lr, double beta1, double beta2, double eps) {
        FloatArray params = AsFloat(params_obj, "params");
        if (params.ndim() != 1) {
          throw py::value_error("params must be 1-D, got shape " + ShapeString(ShapeOf(params)));
        }
        const std::vector<py::ssize_t> shape = ShapeOf(params);
        FloatArray grads = AsFloat(grads_obj, "grads");
        FloatArray m = AsFloat(m_obj, "m"), v = AsFloat(v_obj, "v");
        RequireShape(grads, shape, "grads", "like params");
        RequireShape(m, shape, "m", "like params");
        RequireShape(v, shape, "v", "like params");
        if (step < 0) throw py::value_error("step must be >= 0, got " + std::to_string(step));
        nn::AdamConfig cfg;
        cfg.lr = CheckedHyper(lr, "lr", 0.0, 1e6);
        cfg.beta1 = CheckedHyper(beta1, "beta1", 0.0, 1.0 - 1e-12);
        cfg.beta2 = CheckedHyper(beta2, "beta2", 0.0, 1.0 - 1e-12);
        cfg.eps = CheckedHyper(eps, "eps", 0.0, 1e6);
        const size_t n = static_cast<size_t>(params.size());
        FloatArray p_out = CopyOf(params.data(), shape);
        FloatArray m_out(shape), v_out(shape);
        float* p = p_out.mutable_data();
        float* mo = m_out.mutable_data();
        float* vo = v_out.mutable_data();
        int64_t new_step = 0;
        {
          py::gil_scoped_release release;
          nn::AdamState state(n);
          std::copy(m.data(), m.data() + n, state.m().begin());
          std::copy(v.data(), v.data() + n, state.v().begin());
          state.set_step(step);
          state.Step(cfg, p, grads.data());
          std::copy(state.m().begin(), state.m().end(), mo);
          std::copy(state.v().begin(), state.v().end(), vo);
          new_step = state.step();
        }
        return py::make_tuple(p_out, m_out, v_out, new_step);
      },
      py::arg("params"), py::arg("grads"), py::arg("m"), py::arg("v"), py::arg("step"),
      py::arg("lr") = nn::AdamConfig{}.lr, py::arg("beta1") = nn::AdamConfig{}.beta1,
      py::arg("beta2") = nn::AdamConfig{}.beta2, py::arg("eps") = nn::AdamConfig{}.eps,
      "One Adam step (torch.optim.Adam's update) on copies: step is the number of steps "
      "taken so far (0 for fresh moments). Returns (params, m, v, step + 1).");

  mod.def(
      "nn_clip_grad_norm",
      [](const py::object& grads_obj, double max_norm) {
        FloatArray grads = AsFloat(grads_obj, "grads");
        if (!(max_norm > 0.0) || !std::isfinite(max_norm)) {
          throw py::value_error("max_norm must be a positive finite number");
        }
        FloatArray out = CopyOf(grads.data(), ShapeOf(grads));
        float* p = out.mutable_data();
        const size_t n = static_cast<size_t>(out.size());
        float norm = 0.0f;
        {
          py::gil_scoped_release release;
          norm = nn::ClipGradNorm<float>(p, n, static_cast<float>(max_norm));
        }
        return py::make_tuple(out, static_cast<double>(norm));
      },
      py::arg("grads"), py::arg("max_norm"),
      "Like torch.nn.utils.clip_grad_norm_ on one flat gradient: returns (a copy scaled by "
      "max_norm / (norm + 1e-6) when that is below 1, the norm before clipping).");
}

}  // namespace deepig::bindings
