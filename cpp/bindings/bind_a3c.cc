// Bindings of the MR-A3C trainer, policies, checkpoints and evaluation.
// The GIL is released while C++ trains, acts or evaluates.
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <variant>

#include "bindings/bindings.h"
#include "deepig/a3c/avoidance.h"
#include "deepig/a3c/checkpoint.h"
#include "deepig/a3c/evaluator.h"
#include "deepig/a3c/imitation.h"
#include "deepig/a3c/lr_schedule.h"
#include "deepig/a3c/policy.h"
#include "deepig/a3c/shield.h"
#include "deepig/a3c/trainer.h"
#include "deepig/env/world.h"

namespace deepig::bindings {

namespace {

using a3c::TrainerConfig;

py::dict CheckpointToDict(const a3c::Checkpoint& ck) {
  py::dict d;
  d["in_height"] = ck.net.in_height;
  d["in_width"] = ck.net.in_width;
  d["hidden"] = ck.net.hidden;
  d["channels"] = ck.net.channels;
  py::array_t<float> p(static_cast<py::ssize_t>(ck.params.size()));
  std::copy(ck.params.begin(), ck.params.end(), p.mutable_data());
  d["params"] = p;
  d["has_optimizer"] = ck.has_optimizer;
  d["updates"] = ck.updates;
  d["env_steps"] = ck.env_steps;
  d["episodes"] = ck.episodes;
  d["wall_seconds"] = ck.wall_seconds;
  // str when the metadata is UTF-8 (it always is when DeepIG wrote it), else bytes:
  // Policy.load then says what is wrong instead of a UnicodeDecodeError.
  PyObject* text = PyUnicode_DecodeUTF8(ck.metadata.data(),
                                        static_cast<Py_ssize_t>(ck.metadata.size()), "strict");
  if (text != nullptr) {
    d["metadata"] = py::reinterpret_steal<py::str>(text);
  } else {
    PyErr_Clear();
    d["metadata"] = py::bytes(ck.metadata);
  }
  return d;
}

// ValueError naming `name` unless every value is finite (and |v| <= limit when > 0).
void RequireFiniteArray(const float* v, size_t n, const char* name, double limit) {
  size_t bad = 0;
  for (size_t i = 0; i < n; ++i) {
    const float x = v[i];
    bad += (!std::isfinite(x) || (limit > 0.0 && std::abs(x) > limit)) ? 1 : 0;
  }
  if (bad > 0) {
    throw py::value_error(std::string(name) + " holds " + std::to_string(bad) + " value(s) that " +
                          (limit > 0.0 ? "are NaN, inf or beyond +-1e6" : "are NaN or inf"));
  }
}

class PyPolicy {
 public:
  PyPolicy(const py::handle& params, int in_height, int in_width, uint64_t seed, int hidden,
           int channels)
      : rng_(seed) {
    const nn::ActorCriticConfig net = NetConfigFrom(in_height, in_width, hidden, channels);
    const nn::ActorCriticLayout layout(net);
    const FloatArray p = FlatParams(params, layout.num_params(), "params");
    policy_ = std::make_unique<a3c::Policy>(net, std::vector<float>(p.data(), p.data() + p.size()));
  }
  const a3c::Policy& policy() const { return *policy_; }

  py::tuple Act(const py::handle& obs_in, const py::handle& h_in, const py::handle& c_in,
                const py::handle& greedy_in) {
    if (!py::isinstance<py::bool_>(greedy_in) &&
        !py::isinstance(greedy_in, py::module_::import("numpy").attr("bool_"))) {
      throw py::type_error("greedy must be a bool, got " +
                           std::string(py::str(py::type::handle_of(greedy_in).attr("__name__"))));
    }
    const bool greedy = greedy_in.cast<bool>();
    const auto& net = policy_->net();
    auto obs = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(obs_in);
    if (!obs) throw py::type_error("observations must be a float array");
    const std::vector<py::ssize_t> shape(obs.shape(), obs.shape() + obs.ndim());
    if (obs.ndim() < 3 || shape[obs.ndim() - 1] != net.in_width ||
        shape[obs.ndim() - 2] != net.in_height || shape[obs.ndim() - 3] != 1) {
      throw py::value_error("observations must have shape (..., 1, " +
                            std::to_string(net.in_height) + ", " + std::to_string(net.in_width) +
                            "), got " + ShapeString(shape));
    }
    const std::vector<py::ssize_t> lead(shape.begin(), shape.end() - 3);
    py::ssize_t batch = 1;
    for (py::ssize_t d : lead) batch *= d;
    std::vector<py::ssize_t> state_shape = lead;
    state_shape.push_back(policy_->hidden());
    auto h = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(h_in);
    auto c = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(c_in);
    for (const auto* s : {&h, &c}) {
      if (!*s || std::vector<py::ssize_t>(s->shape(), s->shape() + s->ndim()) != state_shape) {
        throw py::value_error("state arrays must have shape " + ShapeString(state_shape));
      }
    }
    // Inputs outside [-1e6, 1e6] (or NaN) would give NaN values and log-probabilities.
    RequireFiniteArray(obs.data(), static_cast<size_t>(obs.size()), "observations", 1e6);
    RequireFiniteArray(h.data(), static_cast<size_t>(h.size()), "h", 1e6);
    RequireFiniteArray(c.data(), static_cast<size_t>(c.size()), "c", 1e6);
    py::array_t<float> h_out(state_shape), c_out(state_shape);
    std::memcpy(h_out.mutable_data(), h.data(), sizeof(float) * h.size());
    std::memcpy(c_out.mutable_data(), c.data(), sizeof(float) * c.size());
    py::array_t<int64_t> actions(lead);
    py::array_t<float> value(lead);
    std::vector<py::ssize_t> lp_shape = lead;
    lp_shape.push_back(policy_->net().actions);
    py::array_t<float> log_probs(lp_shape);
    std::vector<int> acts(static_cast<size_t>(batch));
    {
      py::gil_scoped_release release;
      policy_->Act(static_cast<int>(batch), obs.data(), h_out.mutable_data(), c_out.mutable_data(),
                   greedy, &rng_, acts.data(), value.mutable_data(), log_probs.mutable_data());
    }
    std::copy(acts.begin(), acts.end(), actions.mutable_data());
    return py::make_tuple(actions, h_out, c_out, value, log_probs);
  }

 private:
  std::unique_ptr<a3c::Policy> policy_;
  Rng rng_;
};

}  // namespace

// Applies a dict of trainer options (the names of TrainerConfig::Fields()): a TypeError
// for an unknown name or a value of the wrong kind, a ValueError for an int beyond
// +-(2**31 - 1) (+-2**62 for max_agent_steps) or a bad seed; the ranges are
// TrainerConfig::Validate's.
void ApplyTrainerOptions(a3c::TrainerConfig* c, const py::dict& options, const char* owner,
                         const std::vector<std::string>& allowed) {
  for (const auto& item : options) {
    const std::string key = py::str(item.first);
    const py::handle v = item.second;
    const FieldSpec<a3c::TrainerConfig>* field = FindField(a3c::TrainerConfig::Fields(), key);
    const bool taken =
        allowed.empty() || std::find(allowed.begin(), allowed.end(), key) != allowed.end();
    if (field == nullptr || !taken) {
      throw py::type_error("unknown " + std::string(owner) + " option '" + key + "'");
    }
    auto wrong = [&](const char* what) {
      return py::type_error("trainer option '" + key + "' must be " + what);
    };
    auto as_int = [&](long long lo, long long hi) -> long long {
      if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) throw wrong("an int");
      const py::int_ i = py::reinterpret_borrow<py::int_>(v);
      if (i < py::int_(lo) || i > py::int_(hi)) {
        throw py::value_error("trainer option '" + key + "' is out of range, got " +
                              py::str(v).cast<std::string>());
      }
      return v.cast<long long>();
    };
    std::visit(
        [&](auto ref) {
          using T = std::decay_t<decltype(ref(*c))>;
          if constexpr (std::is_same_v<T, double>) {
            if (!py::isinstance<py::float_>(v) && !py::isinstance<py::int_>(v)) {
              throw wrong("a number");
            }
            ref(*c) = v.cast<double>();
          } else if constexpr (std::is_same_v<T, bool>) {
            if (!py::isinstance<py::bool_>(v)) throw wrong("a bool");
            ref(*c) = v.cast<bool>();
          } else if constexpr (std::is_same_v<T, std::string>) {
            if (!py::isinstance<py::str>(v)) throw wrong("a str");
            ref(*c) = v.cast<std::string>();
          } else if constexpr (std::is_same_v<T, uint64_t>) {
            ref(*c) = SeedFrom(v);  // [0, 2**64 - 1], a ValueError naming the seed otherwise
          } else {
            constexpr long long kHi = std::is_same_v<T, int> ? (1LL << 31) - 1 : 1LL << 62;
            ref(*c) = static_cast<T>(as_int(-kHi, kHi));  // Validate checks the range
          }
        },
        field->ref);
  }
}

py::dict CurveRowToDict(const a3c::CurveRow& r) {
  py::dict d;
  d["wall_seconds"] = r.wall_seconds;
  d["env_steps"] = r.env_steps;
  d["updates"] = r.updates;
  d["mean_auc"] = r.mean_auc;
  d["std_auc"] = r.std_auc;
  d["collision_rate"] = r.collision_rate;
  d["steps_per_second"] = r.steps_per_second;
  const a3c::StatsSummary& t = r.train;
  d["train_updates"] = t.updates;
  d["train_robot_steps"] = t.robot_steps;
  d["entropy"] = t.entropy;
  d["policy_loss"] = t.policy_loss;
  d["value_loss"] = t.value_loss;
  d["value_error"] = t.value_error;
  d["grad_norm"] = t.grad_norm;
  d["mean_reward"] = t.mean_reward;
  d["train_collision_rate"] = t.collision_rate;
  d["unsafe_mass"] = t.unsafe_mass;
  d["teacher_prob"] = t.teacher_prob;
  d["lr"] = r.lr;
  return d;
}

void InitA3c(py::module_& mod) {
  mod.def(
      "trainer_defaults",
      [] {
        TrainerConfig defaults;
        py::dict d;
        for (const FieldSpec<TrainerConfig>& f : TrainerConfig::Fields()) {
          std::visit([&](auto ref) { d[f.name] = ref(defaults); }, f.ref);
        }
        return d;
      },
      "Every trainer option's C++ default (TrainerConfig::Fields(), docs/training.md).");
  mod.def(
      "adam_option_names",
      [] {
        const std::vector<std::string>& names = TrainerConfig::AdamOptionNames();
        return py::tuple(py::cast(names));
      },
      "The trainer options that belong to Adam (the parameter server's), not to a rollout.");
  mod.attr("MAX_HIDDEN") = a3c::kMaxHidden;
  mod.attr("MAX_CHANNELS") = a3c::kMaxChannels;
  mod.attr("MAX_TEACHER_SAMPLES") = a3c::kMaxTeacherSamples;
  mod.attr("IMITATION_TEACHERS") = py::cast(a3c::TeacherNames());
  mod.attr("LR_SCHEDULES") = py::cast(a3c::LrScheduleNames());
  mod.attr("SHIELD_RULES") = py::cast(a3c::ShieldRuleNames());
  mod.attr("AVOIDANCE_RULES") = py::cast(a3c::AvoidanceRuleNames());
  py::class_<PyPolicy>(mod, "Policy", "A trained actor-critic for batched acting.")
      .def(py::init<const py::handle&, int, int, uint64_t, int, int>(), py::arg("params"),
           py::arg("in_height") = 42, py::arg("in_width") = 42, py::arg("seed") = 0,
           py::arg("hidden") = a3c::TrainerConfig{}.hidden,
           py::arg("channels") = a3c::TrainerConfig{}.channels)
      .def("act", &PyPolicy::Act, py::arg("observations"), py::arg("h"), py::arg("c"),
           py::arg("greedy") = true,
           "(actions, h, c, value, log_probs) for observations (..., 1, H, W).")
      .def_property_readonly("params",
                             [](const PyPolicy& p) {
                               const auto& v = p.policy().params();
                               py::array_t<float> a(static_cast<py::ssize_t>(v.size()));
                               std::copy(v.begin(), v.end(), a.mutable_data());
                               return a;
                             })
      .def_property_readonly("hidden", [](const PyPolicy& p) { return p.policy().hidden(); })
      .def_property_readonly("channels",
                             [](const PyPolicy& p) { return p.policy().net().channels; })
      .def_property_readonly("in_height",
                             [](const PyPolicy& p) { return p.policy().net().in_height; })
      .def_property_readonly("in_width",
                             [](const PyPolicy& p) { return p.policy().net().in_width; });

  mod.def(
      "shield_actions",
      [](const World& world, const py::handle& log_probs, const py::handle& actions, bool greedy,
         uint64_t seed, const std::string& shield_rule) {
        const a3c::ShieldRule rule = a3c::ParseShieldRule(shield_rule);
        if (!world.started()) throw py::value_error("world: reset it before shielding actions");
        const int n = world.num_robots();
        const py::ssize_t na = World::kNumActions;
        std::vector<int> acts = ActionsFromArray(actions, {n}, "actions");
        const FloatArray lp = AsFloat(log_probs, "log_probs");
        if (ShapeOf(lp) != std::vector<py::ssize_t>{n, na}) {
          throw py::value_error("log_probs must have shape " + ShapeString({n, na}) + ", got " +
                                ShapeString(ShapeOf(lp)));
        }
        for (py::ssize_t k = 0; k < lp.size(); ++k) {
          const float v = lp.data()[k];
          if (std::isnan(v) || v > 1e-3f) {
            throw py::value_error("log_probs must be log-probabilities (<= 0, not NaN)");
          }
        }
        Rng rng(seed);
        a3c::ShieldActions(world.config(), world.positions(), lp.data(), static_cast<int>(na),
                           greedy, &rng, acts.data(), rule);
        py::array_t<int32_t> out(n);
        std::copy(acts.begin(), acts.end(), out.mutable_data());
        return out;
      },
      py::arg("world"), py::arg("log_probs"), py::arg("actions"), py::arg("greedy") = true,
      py::arg("seed") = 0, py::arg("shield_rule") = "intent",
      "The actions after the rank-order collision shield (docs/semantics.md): robots decide "
      "in index order, and one whose move would collide with a cell a lower-ranked robot "
      "claims takes its most probable clear move (greedy) or a sample of pi over them. "
      "shield_rule: 'intent' (a robot claims the cell it moves to) or 'positions' (every "
      "cell it can reach: needs only the robots' positions). "
      "seed: the stream of the sampled replacements (greedy=False); pass a new one on "
      "every call, or the draws repeat.");
  mod.def(
      "evaluate_policy",
      [](const PyPolicy& policy, const Config& config, const std::vector<uint64_t>& seeds,
         bool greedy, uint64_t action_seed, bool shield, const std::string& shield_rule) {
        const a3c::ShieldRule rule = a3c::ParseShieldRule(shield_rule);
        config.Validate();
        a3c::EvalResult r;
        {
          py::gil_scoped_release release;
          r = a3c::Evaluate(policy.policy(), config, seeds, greedy, action_seed, shield, rule);
        }
        py::dict d;
        d["auc"] = py::array_t<double>(static_cast<py::ssize_t>(r.auc.size()), r.auc.data());
        d["collisions"] =
            py::array_t<int>(static_cast<py::ssize_t>(r.collisions.size()), r.collisions.data());
        d["mean_auc"] = r.mean_auc;
        d["std_auc"] = r.std_auc;
        d["collision_rate"] = r.collision_rate;
        d["collisions_per_episode"] = r.collisions_per_episode;
        return d;
      },
      py::arg("policy"), py::arg("config"), py::arg("seeds"), py::arg("greedy") = true,
      py::arg("action_seed") = 0, py::arg("shield") = false, py::arg("shield_rule") = "intent",
      "Runs one episode per seed; AUCs and collisions. shield: the rank-order collision "
      "shield (docs/semantics.md) with shield_rule 'intent' or 'positions'.");
  mod.def(
      "evaluate_policy_episodes",
      [](const PyPolicy& policy, const Config& config, const std::vector<uint64_t>& seeds,
         bool greedy, uint64_t action_seed, int num_threads, const py::object& entropy_gp,
         bool shield, const std::string& shield_rule) {
        const a3c::ShieldRule rule = a3c::ParseShieldRule(shield_rule);
        config.Validate();
        if (seeds.empty()) throw py::value_error("seeds: give at least one seed");
        if (num_threads < 1) throw py::value_error("num_threads must be >= 1");
        gp::Hyper h;
        const gp::Hyper* hp = HyperFrom(entropy_gp, "entropy_gp", &h);
        EpisodeBatch e;
        {
          py::gil_scoped_release release;
          e = a3c::EvaluateEpisodes(policy.policy(), config, seeds, greedy, action_seed,
                                    num_threads, hp, shield, rule);
        }
        return EpisodeBatchToDict(e);
      },
      py::arg("policy"), py::arg("config"), py::arg("seeds"), py::arg("greedy") = true,
      py::arg("action_seed") = 0, py::arg("num_threads") = 1, py::arg("entropy_gp") = py::none(),
      py::arg("shield") = false, py::arg("shield_rule") = "intent",
      "Runs one episode per seed in C++ (batched forwards, num_threads threads); the same "
      "arrays as Planner.evaluate: nrmse, auc, collisions, coverage, cover_step[, entropy]. "
      "shield: the rank-order collision shield (docs/semantics.md) with shield_rule "
      "'intent' or 'positions'.");

  mod.def(
      "load_checkpoint",
      [](const std::string& path) {
        a3c::Checkpoint ck;
        {
          py::gil_scoped_release release;
          ck = a3c::LoadCheckpoint(path);
        }
        return CheckpointToDict(ck);
      },
      py::arg("path"), "Reads and verifies a checkpoint (ValueError if truncated or corrupted).");
  mod.def(
      "save_policy_checkpoint",
      [](const std::string& path, const py::handle& params, int in_height, int in_width,
         const std::string& metadata, int hidden, int channels) {
        a3c::Checkpoint ck;
        ck.net = NetConfigFrom(in_height, in_width, hidden, channels);
        const FloatArray p =
            FlatParams(params, nn::ActorCriticLayout(ck.net).num_params(), "params");
        ck.params.assign(p.data(), p.data() + p.size());
        ck.metadata = metadata;
        py::gil_scoped_release release;
        a3c::SaveCheckpoint(path, ck);
      },
      py::arg("path"), py::arg("params"), py::arg("in_height") = 42, py::arg("in_width") = 42,
      py::arg("metadata") = "", py::arg("hidden") = a3c::TrainerConfig{}.hidden,
      py::arg("channels") = a3c::TrainerConfig{}.channels,
      "Writes a policy-only checkpoint atomically.");

  py::class_<a3c::Trainer>(mod, "Trainer", "The C++ MR-A3C trainer.")
      .def(py::init([](const Config& env, const py::dict& options) {
             TrainerConfig c;
             c.env = env;
             ApplyTrainerOptions(&c, options, "trainer", {});
             return std::make_unique<a3c::Trainer>(c);
           }),
           py::arg("config"), py::arg("options"))
      .def("resume", &a3c::Trainer::Resume, py::arg("path"),
           py::call_guard<py::gil_scoped_release>())
      .def(
          "train",
          [](a3c::Trainer& t, const py::object& progress) {
            // Ctrl-C: the tick (on the calling thread, GIL re-acquired) checks signals;
            // a pending KeyboardInterrupt stops training cleanly (final checkpoint) and
            // is re-raised afterwards.
            std::unique_ptr<py::error_already_set> pending;
            auto tick = [&](const a3c::Progress& p) {
              py::gil_scoped_acquire acquire;
              if (PyErr_CheckSignals() != 0) {
                pending = std::make_unique<py::error_already_set>();
                return false;
              }
              if (!progress.is_none()) {
                py::dict d;
                d["elapsed_seconds"] = p.elapsed_seconds;
                d["budget_fraction"] = p.budget_fraction;
                d["env_steps"] = p.env_steps;
                d["updates"] = p.updates;
                d["episodes"] = p.episodes;
                d["steps_per_second"] = p.steps_per_second;
                d["lr"] = p.lr;
                d["last_eval"] = CurveRowToDict(p.last_eval);
                try {
                  const py::object keep = progress(d);
                  if (!keep.is_none() && !keep.cast<bool>()) return false;
                } catch (py::error_already_set& e) {
                  // The caught object holds the Python error (the indicator is clear).
                  pending = std::make_unique<py::error_already_set>(std::move(e));
                  return false;
                }
              }
              return true;
            };
            std::vector<a3c::CurveRow> rows;
            {
              py::gil_scoped_release release;
              rows = t.Train(tick);
            }
            if (pending) {
              pending->restore();
              throw py::error_already_set();
            }
            py::list out;
            for (const auto& r : rows) out.append(CurveRowToDict(r));
            return out;
          },
          py::arg("progress") = py::none(),
          "Trains for the budget; progress(dict) is called about every 0.2 s.")
      .def("params",
           [](const a3c::Trainer& t) {
             const auto v = t.params();
             py::array_t<float> a(static_cast<py::ssize_t>(v.size()));
             std::copy(v.begin(), v.end(), a.mutable_data());
             return a;
           })
      .def("save", &a3c::Trainer::Save, py::arg("path"), py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("updates", &a3c::Trainer::updates)
      .def_property_readonly("env_steps", &a3c::Trainer::env_steps)
      .def_property_readonly("wall_seconds", &a3c::Trainer::wall_seconds)
      .def_property_readonly(
          "hidden", [](const a3c::Trainer& t) { return t.config().hidden; }, "LSTM size")
      .def_property_readonly(
          "channels", [](const a3c::Trainer& t) { return t.config().channels; },
          "convolution filters per layer");
}

}  // namespace deepig::bindings
