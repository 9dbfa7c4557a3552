// Bindings of the baseline planners: Planner (one per World, or a batch for a VecEnv)
// and batched evaluation over seeds. The Python front end is python/deepig/planners.py.
#include <pybind11/stl.h>

#include <algorithm>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>

#include "bindings/bindings.h"
#include "deepig/env/vec_env.h"
#include "deepig/env/world.h"
#include "deepig/plan/evaluate.h"
#include "deepig/plan/planner.h"

namespace deepig::bindings {

namespace {

// A planner bound to one grid: acts on a World, or on a VecEnv with one planner per
// environment (created on first use).
class PyPlanner {
 public:
  PyPlanner(std::string name, const Config& config, const plan::PlannerOptions& options)
      : name_(std::move(name)),
        config_(config),
        proto_(plan::MakePlanner(name_, config, options)),
        single_(proto_->Clone()) {}
  // A planner with the same options and its own state (sharing precomputed data).
  PyPlanner(const PyPlanner& other)
      : name_(other.name_),
        config_(other.config_),
        proto_(other.proto_->Clone()),
        single_(other.proto_->Clone()) {}

  plan::Planner& single() { return *single_; }
  plan::Planner& proto() { return *proto_; }
  const Config& config() const { return config_; }
  const std::string& name() const { return name_; }
  plan::PlannerBatch& batch(int num_envs, int num_threads) {
    if (!batch_ || batch_->num_envs() != num_envs || batch_threads_ != num_threads) {
      batch_ = std::make_unique<plan::PlannerBatch>(*proto_, num_envs, num_threads);
      batch_threads_ = num_threads;
    }
    return *batch_;
  }

 private:
  std::string name_;
  Config config_;
  std::unique_ptr<plan::Planner> proto_;
  std::unique_ptr<plan::Planner> single_;
  std::unique_ptr<plan::PlannerBatch> batch_;
  int batch_threads_ = 0;
};

plan::PlannerOptions OptionsFromKwargs(const std::string& name, const py::kwargs& kwargs) {
  plan::PlannerOptions o;
  const bool is_gp = name == "gp_entropy" || name == "gp_mi";
  const bool looks_ahead = name == "oracle" || name == "posterior";
  const bool is_posterior = name == "posterior";
  std::set<std::string> gp_keys;
  for (const auto& item : kwargs) {
    const std::string key = py::str(item.first);
    const py::handle v = item.second;
    auto number = [&]() {
      if (py::isinstance<py::bool_>(v) ||
          !(py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v) ||
            py::hasattr(v, "__float__"))) {
        throw py::type_error("planner option '" + key + "' must be a number");
      }
      return v.cast<double>();
    };
    if (key == "seed") {
      if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v) ||
          v.cast<py::int_>() < py::int_(0)) {
        throw py::type_error("planner option 'seed' must be a non-negative int");
      }
      o.seed = v.cast<uint64_t>();
    } else if (key == "lengthscale" || key == "sigma_f" || key == "sigma_n") {
      if (!is_gp) {
        throw py::value_error("planner '" + name + "' takes no option '" + key +
                              "' (only gp_entropy and gp_mi use GP hyperparameters)");
      }
      const double x = number();
      if (key == "lengthscale") o.gp.lengthscale = x;
      if (key == "sigma_f") o.gp.sigma_f = x;
      if (key == "sigma_n") o.gp.sigma_n = x;
      gp_keys.insert(key);
    } else if (key == "depth" || key == "discount") {
      if (!looks_ahead) {
        throw py::value_error("planner '" + name + "' takes no option '" + key +
                              "' (only oracle and posterior look ahead)");
      }
      if (key == "depth") {
        if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) {
          throw py::type_error("planner option 'depth' must be an int");
        }
        o.depth = v.cast<int>();
      } else {
        o.discount = number();
      }
    } else if (key == "samples" || key == "tail_discount") {
      if (!is_posterior) {
        throw py::value_error("planner '" + name + "' takes no option '" + key +
                              "' (only posterior samples fields)");
      }
      if (key == "samples") {
        if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) {
          throw py::type_error("planner option 'samples' must be an int");
        }
        o.samples = v.cast<int>();
      } else {
        o.tail_discount = number();
      }
    } else {
      throw py::value_error("unknown planner option '" + key +
                            "'; options: seed, lengthscale, sigma_f, sigma_n (gp_entropy, "
                            "gp_mi), depth, discount (oracle, posterior), samples, "
                            "tail_discount (posterior)");
    }
  }
  if (is_gp) {
    if (gp_keys.size() != 3) {
      throw py::value_error("planner '" + name +
                            "' needs lengthscale, sigma_f and sigma_n (learn them with "
                            "deepig.gp.fit on sample fields of the task)");
    }
    o.has_gp = true;
  }
  return o;
}

py::dict OptionsDict(const PyPlanner& p, const plan::PlannerOptions& o) {
  py::dict d;
  d["seed"] = o.seed;
  if (o.has_gp) {
    d["lengthscale"] = o.gp.lengthscale;
    d["sigma_f"] = o.gp.sigma_f;
    d["sigma_n"] = o.gp.sigma_n;
  }
  if (p.name() == "oracle" || p.name() == "posterior") {
    d["depth"] = o.depth;
    d["discount"] = o.discount;
  }
  if (p.name() == "posterior") {
    d["samples"] = o.samples;
    d["tail_discount"] = o.tail_discount;
  }
  return d;
}

void CheckGrid(const PyPlanner& p, const Config& c) {
  if (c.rows != p.config().rows || c.cols != p.config().cols ||
      c.num_robots != p.config().num_robots) {
    throw py::value_error("planner was built for " + std::to_string(p.config().rows) + "x" +
                          std::to_string(p.config().cols) + " with " +
                          std::to_string(p.config().num_robots) + " robots, the environment is " +
                          std::to_string(c.rows) + "x" + std::to_string(c.cols) + " with " +
                          std::to_string(c.num_robots));
  }
}

}  // namespace

void InitPlan(py::module_& mod) {
  mod.attr("PLANNER_NAMES") = py::cast(plan::PlannerNames());

  py::class_<PyPlanner>(mod, "Planner", "A baseline planner (see deepig.planners).")
      .def(py::init([](const std::string& name, const Config& config, const py::kwargs& kwargs) {
             return std::make_unique<PyPlanner>(name, config, OptionsFromKwargs(name, kwargs));
           }),
           py::arg("name"), py::arg("config"))
      .def(
          "clone", [](const PyPlanner& p) { return std::make_unique<PyPlanner>(p); },
          "A planner with the same options and fresh state (precomputed data is shared).")
      .def_property_readonly("name", &PyPlanner::name)
      .def_property_readonly("config", [](const PyPlanner& p) { return p.config(); })
      .def_property_readonly("options",
                             [](PyPlanner& p) { return OptionsDict(p, p.proto().options()); })
      .def(
          "seed", [](PyPlanner& p, uint64_t seed) { p.single().Seed(seed); }, py::arg("seed"),
          "Reseeds the single-world planner's random stream.")
      .def(
          "reset",
          [](PyPlanner& p, const World& w) {
            CheckGrid(p, w.config());
            p.single().Reset(w);
          },
          py::arg("world"))
      .def(
          "act",
          [](PyPlanner& p, const World& w) {
            CheckGrid(p, w.config());
            py::array_t<int32_t> out(w.num_robots());
            std::vector<int> a(static_cast<size_t>(w.num_robots()));
            p.single().Act(w, a.data());
            std::copy(a.begin(), a.end(), out.mutable_data());
            return out;
          },
          py::arg("world"), "One action per robot of `world`, shape (N,) int32.")
      .def(
          "act_batch",
          [](PyPlanner& p, const VecEnv& env, int num_threads) {
            CheckGrid(p, env.config());
            if (num_threads < 1) throw py::value_error("num_threads must be >= 1");
            plan::PlannerBatch& b = p.batch(env.num_envs(), num_threads);
            std::vector<int> a(static_cast<size_t>(env.num_envs()) * env.num_robots());
            b.Act(env, a.data());
            py::array_t<int32_t> out({env.num_envs(), env.num_robots()});
            std::copy(a.begin(), a.end(), out.mutable_data());
            return out;
          },
          py::arg("env"), py::arg("num_threads") = 1,
          "Actions for every environment of a VecEnv, shape (B, N) int32; one planner per "
          "environment, each following its own world across autoresets.")
      .def(
          "evaluate",
          [](PyPlanner& p, const std::vector<uint64_t>& seeds, int num_threads,
             const py::object& entropy_gp) {
            if (seeds.empty()) throw py::value_error("evaluate needs at least one seed");
            if (num_threads < 1) throw py::value_error("num_threads must be >= 1");
            gp::Hyper h;
            const gp::Hyper* hp = HyperFrom(entropy_gp, "entropy_gp", &h);
            plan::Evaluation e;
            {
              py::gil_scoped_release release;
              e = plan::Evaluate(p.config(), p.proto(), seeds, num_threads, hp);
            }
            py::dict d = EpisodeBatchToDict(e);
            return d;
          },
          py::arg("seeds"), py::arg("num_threads") = 1, py::arg("entropy_gp") = py::none(),
          "Runs one episode per seed in C++ (in parallel); returns nrmse (B, nt+1), auc (B,), "
          "collisions (B,), coverage (B,), cover_step (B,: first step with every cell measured, "
          "-1 if never) and, with entropy_gp=(l, sf, sn), entropy (B, nt+1).");
}

}  // namespace deepig::bindings
