// Bindings of distributed MR-A3C's two halves (python/deepig/distributed.py runs them in
// Ray actors): GradientWorker (basic units + local network: a rollout's clipped gradient
// for given parameters) and ParameterServer (global network + shared Adam + counters +
// the trainer's checkpoints). The GIL is released in rollout, apply, save and resume.
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bindings/bindings.h"
#include "deepig/a3c/gradient_worker.h"
#include "deepig/a3c/parameter_server.h"

namespace deepig::bindings {

namespace {

int64_t NonNegative(int64_t v, const char* name) {
  if (v < 0) throw py::value_error(std::string(name) + " must be >= 0, got " + std::to_string(v));
  return v;
}

py::array_t<float> ToArray(const std::vector<float>& v) {
  py::array_t<float> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// One Python object drives one C++ worker; calls from several Python threads are
// serialised (the C++ worker is single-threaded).
class PyGradientWorker {
 public:
  PyGradientWorker(const Config& env, int index, const py::handle& seed,
                   const py::kwargs& options) {
    if (index < 0) throw py::value_error("index must be >= 0, got " + std::to_string(index));
    a3c::TrainerConfig c;
    c.env = env;
    c.seed = SeedFrom(seed);
    ApplyTrainerOptions(&c, options, "GradientWorker", a3c::TrainerConfig::RolloutOptionNames());
    worker_ = std::make_unique<a3c::GradientWorker>(c, index);
  }

  void SetParams(const py::handle& params) {
    const FloatArray a = FlatParams(params, worker_->num_params(), "params");
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mu_);
    worker_->SetParams(a.data());
    has_params_ = true;
  }

  py::tuple Rollout() {
    py::array_t<float> grad(static_cast<py::ssize_t>(worker_->num_params()));
    float* out = grad.mutable_data();
    a3c::RolloutResult r;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mu_);
      if (!has_params_) throw std::invalid_argument("call set_params(params) before rollout()");
      r = worker_->Rollout();
      std::copy(worker_->grads().begin(), worker_->grads().end(), out);
      last_grad_norm_ = r.grad_norm;
    }
    return py::make_tuple(grad, r.agent_steps, r.episodes, r.loss);
  }

  py::array_t<float> Params() {
    std::lock_guard<std::mutex> lock(mu_);
    return ToArray(worker_->params());
  }
  size_t num_params() const { return worker_->num_params(); }
  int units() const { return worker_->units(); }
  int robots() const { return worker_->robots(); }
  double last_grad_norm() {
    std::lock_guard<std::mutex> lock(mu_);
    return last_grad_norm_;
  }

 private:
  std::unique_ptr<a3c::GradientWorker> worker_;
  std::mutex mu_;
  bool has_params_ = false;
  double last_grad_norm_ = 0.0;
};

}  // namespace

void InitDistributed(py::module_& mod) {
  py::class_<PyGradientWorker>(
      mod, "GradientWorker",
      "MR-A3C basic units and a local network: one rollout's clipped gradient for given "
      "parameters (the same loss, BPTT and clipping as the trainer's threads).")
      .def(py::init(
               [](const Config& env, int index, const py::handle& seed, const py::kwargs& options) {
                 return std::make_unique<PyGradientWorker>(env, index, seed, options);
               }),
           py::arg("config"), py::kw_only(), py::arg("index") = 0, py::arg("seed") = 0,
           "index and seed pick the random streams (index i = the trainer's thread i); the "
           "other keywords are the rollout's trainer options (units_per_thread, tmax, gamma, "
           "gae_lambda, value_coef, entropy_coef, max_grad_norm, reward_scale), defaults "
           "the trainer's (deepig.TABLE_I).")
      .def("set_params", &PyGradientWorker::SetParams, py::arg("params"),
           "Copies flat float32 parameters into the local network.")
      .def("rollout", &PyGradientWorker::Rollout,
           "(grad float32 (num_params,), agent_steps, episodes finished, loss) of one rollout.")
      .def_property_readonly("params", &PyGradientWorker::Params)
      .def_property_readonly("num_params", &PyGradientWorker::num_params)
      .def_property_readonly("units", &PyGradientWorker::units)
      .def_property_readonly("robots", &PyGradientWorker::robots)
      .def_property_readonly("last_grad_norm", &PyGradientWorker::last_grad_norm,
                             "The last rollout's gradient norm before clipping.");

  py::class_<a3c::LearningCurve>(
      mod, "LearningCurve",
      "The trainers' learning curve: held-out evaluations appended to a CSV (one definition "
      "of the seeds and columns for the local and the Ray trainer).")
      .def(py::init([](const Config& env, const py::handle& eval_episodes, const std::string& path,
                       const py::handle& training_stats, const py::handle& eval_greedy) {
             env.Validate();
             a3c::CurveOptions o;
             o.eval_episodes = static_cast<int>(IntArg(eval_episodes, "eval_episodes", 0, 100000));
             o.path = path;
             o.training_stats = BoolArg(training_stats, "training_stats");
             o.eval_greedy = BoolArg(eval_greedy, "eval_greedy");
             // The Ray trainer trains the paper's LSTM size only (docs/training.md).
             return std::make_unique<a3c::LearningCurve>(
                 env, NetConfigFrom(env.obs_height, env.obs_width, a3c::TrainerConfig{}.hidden), o);
           }),
           py::arg("config"), py::arg("eval_episodes"), py::arg("path") = "", py::kw_only(),
           py::arg("training_stats") = true, py::arg("eval_greedy") = true)
      .def(
          "start",
          [](a3c::LearningCurve& c, double wall_seconds, int64_t env_steps) {
            c.Start(wall_seconds, NonNegative(env_steps, "env_steps"));
          },
          py::arg("wall_seconds"), py::arg("env_steps"),
          "A run starts here: the next row's steps_per_second counts from it.")
      .def(
          "record",
          [](a3c::LearningCurve& c, const py::handle& params, double wall_seconds,
             int64_t env_steps, int64_t updates) {
            const FloatArray p = FlatParams(params, c.num_params(), "params");
            if (!std::isfinite(wall_seconds) || wall_seconds < 0) {
              throw py::value_error("wall_seconds must be finite and >= 0");
            }
            NonNegative(env_steps, "env_steps");
            NonNegative(updates, "updates");
            std::vector<float> v(p.data(), p.data() + p.size());
            a3c::CurveRow row;
            {
              py::gil_scoped_release release;
              row = c.Record(std::move(v), wall_seconds, env_steps, updates);
            }
            return CurveRowToDict(row);
          },
          py::arg("params"), py::arg("wall_seconds"), py::arg("env_steps"), py::arg("updates"),
          "Evaluates params on the held-out seeds, appends the row; returns it as a dict.")
      .def_property_readonly("header", [](const a3c::LearningCurve& c) {
        return a3c::LearningCurve::Header(c.options().training_stats);
      });

  py::class_<a3c::ParameterServer>(
      mod, "ParameterServer",
      "MR-A3C's global network, shared Adam and counters; checkpoints in the trainer's format.")
      .def(py::init([](py::ssize_t in_height, py::ssize_t in_width, const py::handle& seed,
                       const std::string& metadata, const py::kwargs& options) {
             a3c::TrainerConfig c;
             ApplyTrainerOptions(&c, options, "ParameterServer",
                                 a3c::TrainerConfig::AdamOptionNames());
             return std::make_unique<a3c::ParameterServer>(
                 NetConfigFrom(in_height, in_width, a3c::TrainerConfig{}.hidden), c.adam,
                 SeedFrom(seed), metadata);
           }),
           py::arg("in_height") = 42, py::arg("in_width") = 42, py::kw_only(), py::arg("seed") = 0,
           py::arg("metadata") = "",
           "The keywords lr, beta1, beta2, eps are the trainer's Adam options, defaults the "
           "trainer's (deepig.TABLE_I).")
      .def(
          "apply",
          [](a3c::ParameterServer& s, const py::handle& grad, int64_t agent_steps,
             int64_t episodes) {
            const FloatArray g = FlatParams(grad, s.num_params(), "grad");
            NonNegative(agent_steps, "agent_steps");
            NonNegative(episodes, "episodes");
            py::gil_scoped_release release;
            return s.Apply(g.data(), agent_steps, episodes);
          },
          py::arg("grad"), py::arg("agent_steps") = 0, py::arg("episodes") = 0,
          "One shared-Adam step; returns the update count.")
      .def("params", [](const a3c::ParameterServer& s) { return ToArray(s.Params()); })
      .def("save", &a3c::ParameterServer::Save, py::arg("path"),
           py::call_guard<py::gil_scoped_release>(), "Atomic, checksummed checkpoint.")
      .def("resume", &a3c::ParameterServer::Resume, py::arg("path"),
           py::call_guard<py::gil_scoped_release>(),
           "Network, Adam state, counters and wall time from a checkpoint.")
      .def_property_readonly("num_params", &a3c::ParameterServer::num_params)
      .def_property_readonly("in_height",
                             [](const a3c::ParameterServer& s) { return s.net().in_height; })
      .def_property_readonly("in_width",
                             [](const a3c::ParameterServer& s) { return s.net().in_width; })
      .def_property_readonly("updates", &a3c::ParameterServer::updates)
      .def_property_readonly("env_steps", &a3c::ParameterServer::env_steps)
      .def_property_readonly("episodes", &a3c::ParameterServer::episodes)
      .def_property_readonly("metadata", &a3c::ParameterServer::metadata)
      .def_property(
          "wall_seconds", &a3c::ParameterServer::wall_seconds,
          [](a3c::ParameterServer& s, double v) {
            if (!std::isfinite(v) || v < 0) throw py::value_error("wall_seconds must be >= 0");
            s.set_wall_seconds(v);
          },
          "Training wall time over every run (stored in checkpoints).");
}

}  // namespace deepig::bindings
