// Bindings of the environment: Config, World (one environment), VecEnv (a batch).
// Validation happens here, once, at the boundary; the core then runs without checks
// on the hot path, with the GIL released.
#include <pybind11/stl.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "bindings/bindings.h"
#include "deepig/env/config.h"
#include "deepig/env/vec_env.h"
#include "deepig/env/world.h"

namespace deepig::bindings {

namespace {}  // namespace

namespace {

py::array GridToArray(const Grid& g) {
  py::array_t<double> a({g.rows(), g.cols()});
  std::copy(g.data(), g.data() + g.size(), a.mutable_data());
  return a;
}

template <typename T, typename U = T>
py::array VectorToArray(const std::vector<T>& v, const std::vector<py::ssize_t>& shape) {
  py::array_t<U> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::array CellsToArray(const std::vector<Cell>& cells, py::ssize_t groups, py::ssize_t per_group) {
  std::vector<py::ssize_t> shape = {groups, per_group, 2};
  if (groups < 0) shape = {per_group, 2};
  py::array_t<int32_t> a(shape);
  int32_t* p = a.mutable_data();
  for (size_t i = 0; i < cells.size(); ++i) {
    p[2 * i] = cells[i].row;
    p[2 * i + 1] = cells[i].col;
  }
  return a;
}

py::array BoolView(const std::vector<uint8_t>& v, const std::vector<py::ssize_t>& shape,
                   const py::handle& owner) {
  return View(v.data(), shape, owner, py::dtype("bool"));
}

// What one environment holds of a VecEnv buffer: one value, one per robot, a (row, col)
// cell per robot, or an observation per robot.
enum class PerEnv { kScalar, kRobot, kCell, kImage };

// A read-only property `name` viewing (VecEnv::*buffer)() as a numpy array of shape
// (B, ...) kept alive by the VecEnv; uint8_t buffers are flags, viewed as bool.
template <typename T>
void DefBufferView(py::class_<VecEnv>& cls, const char* name, std::vector<T>& (VecEnv::*buffer)(),
                   PerEnv per) {
  cls.def_property_readonly(name, [buffer, per](py::object self) {
    auto& v = self.cast<VecEnv&>();
    std::vector<py::ssize_t> shape = {v.num_envs()};
    if (per != PerEnv::kScalar) shape.push_back(v.num_robots());
    if (per == PerEnv::kCell) shape.push_back(2);
    if (per == PerEnv::kImage)
      shape.insert(shape.end(), {1, v.config().obs_height, v.config().obs_width});
    const std::vector<T>& data = (v.*buffer)();
    if constexpr (std::is_same_v<T, uint8_t>)
      return BoolView(data, shape, self);
    else
      return View(data.data(), shape, self);
  });
}

}  // namespace

void InitEnv(py::module_& mod) {
  mod.def(
      "config_fields",
      [] {
        py::list out;
        for (const FieldSpec<Config>& f : Config::Fields())
          out.append(py::make_tuple(f.name, f.doc));
        return out;
      },
      "(name, doc) of every Config field but dataset, in declaration order.");
  py::class_<Config> config(mod, "Config", "Environment configuration; see docs/semantics.md.");
  DefFieldProperties<Config>(config);
  config.def(py::init<>())
      .def_property(
          "dataset",
          [](const Config& c) -> py::object {
            if (!c.dataset) return py::none();
            py::list out;
            for (const Grid& g : *c.dataset) out.append(GridToArray(g));
            return std::move(out);
          },
          [](Config& c, const py::object& obj) {
            c.dataset = obj.is_none() ? nullptr
                                      : std::make_shared<const std::vector<Grid>>(
                                            RastersFrom(obj, "invalid config field 'dataset'"));
          },
          "Rasters for generator='dataset': a 2-D array, a 3-D stack or a list of 2-D arrays.")
      .def("validate", &Config::Validate, "Raises ValueError naming the first invalid field.")
      .def("__copy__", [](const Config& c) { return Config(c); })
      .def("__deepcopy__", [](const Config& c, const py::dict&) { return Config(c); });

  py::class_<World>(mod, "World", "One environment: N robots on a grid measuring a field.")
      .def(py::init([](const py::object& given) {
             if (!py::isinstance<Config>(given)) {
               throw py::type_error(
                   "World(config): config must be a deepig.Config (deepig.make_config(...)), "
                   "got " +
                   py::str(py::type::handle_of(given).attr("__name__")).cast<std::string>());
             }
             return std::make_unique<World>(given.cast<const Config&>());
           }),
           py::arg("config"))
      .def(
          "reset",
          [](World& w, const py::object& seed) {
            if (seed.is_none()) {
              w.Reset();
            } else {
              w.Reset(SeedFrom(seed));
            }
          },
          py::arg("seed") = py::none())
      .def(
          "reset_to",
          [](World& w, const py::object& field_in, const py::object& starts_in) {
            using F64 = py::array_t<double, py::array::c_style | py::array::forcecast>;
            using I64 = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;
            F64 field;
            I64 starts;
            try {
              field = F64::ensure(field_in);
              starts = I64::ensure(starts_in);
            } catch (py::error_already_set&) {
            }
            if (!field) throw py::type_error("field must be a (rows, cols) array of numbers");
            if (!starts) throw py::type_error("starts must be a (num_robots, 2) int array");
            if (field.ndim() != 2) throw py::value_error("field must be a 2-D array");
            if (starts.ndim() != 2 || starts.shape(1) != 2) {
              throw py::value_error("starts must have shape (num_robots, 2)");
            }
            Grid g = Eigen::Map<const Grid>(field.data(), field.shape(0), field.shape(1));
            std::vector<Cell> cells(static_cast<size_t>(starts.shape(0)));
            for (size_t m = 0; m < cells.size(); ++m) {
              const int64_t r = starts.data()[2 * m], c = starts.data()[2 * m + 1];
              if (r < 0 || c < 0 || r > 1 << 20 || c > 1 << 20) {
                throw py::value_error("start of robot " + std::to_string(m) + " is off the grid");
              }
              cells[m] = {static_cast<int>(r), static_cast<int>(c)};
            }
            w.ResetTo(g, cells);
          },
          py::arg("field"), py::arg("starts"))

      .def(
          "step",
          [](World& w, const py::handle& actions) {
            const auto a = ActionsFromArray(actions, {w.num_robots()}, "actions");
            w.Step(a.data());
          },
          py::arg("actions"))
      .def(
          "observations",
          [](const World& w, const py::object& out) -> py::object {
            if (!w.started()) throw py::value_error("observations() called before reset()");
            const Config& c = w.config();
            const std::vector<py::ssize_t> shape = {w.num_robots(), 1, c.obs_height, c.obs_width};
            py::array result =
                out.is_none() ? py::array(py::array_t<float>(shape)) : py::array(out);
            float* dst = CheckedOutputBuffer(result, shape, "out");
            // The GIL stays held: a World is one small environment, and holding it keeps
            // another Python thread from stepping the world while it is drawn.
            w.RenderObservations(dst);
            return std::move(result);
          },
          py::arg("out") = py::none(),
          "Every robot's observation, shape (N, 1, H, W), into `out` when given.")
      .def_property_readonly("config", [](const World& w) { return w.config(); })
      .def_property_readonly("num_robots", &World::num_robots)
      .def_property_readonly("started", &World::started)
      .def_property_readonly("t", &World::t)
      .def_property_readonly("truncated", &World::truncated)
      .def_property_readonly("nrmse", &World::nrmse)
      .def_property_readonly("auc", &World::auc)
      .def_property_readonly("collisions", &World::collisions)
      .def_property_readonly("coverage", &World::coverage)
      .def_property_readonly("field", [](const World& w) { return GridToArray(w.field()); })
      .def_property_readonly("field_index", &World::field_index)
      .def_property_readonly(
          "estimate",
          [](const World& w) {
            return VectorToArray(w.estimate_values(), {w.config().rows, w.config().cols});
          })
      .def_property_readonly(
          "measured_means",
          [](const World& w) {
            return VectorToArray(w.estimate().values(), {w.config().rows, w.config().cols});
          })
      .def_property_readonly("gp_entropy",
                             [](const World& w) -> py::object {
                               if (!w.gp()) return py::none();
                               return py::float_(w.gp()->Entropy());
                             })
      .def_property_readonly("counts",
                             [](const World& w) {
                               return VectorToArray<int, int32_t>(
                                   w.estimate().counts(), {w.config().rows, w.config().cols});
                             })
      .def_property_readonly(
          "positions",
          [](const World& w) { return CellsToArray(w.positions(), -1, w.num_robots()); })
      .def_property_readonly("position_history",
                             [](const World& w) {
                               return CellsToArray(w.position_history(), w.t() + 1, w.num_robots());
                             })
      .def_property_readonly("nrmse_history",
                             [](const World& w) {
                               return VectorToArray(
                                   w.nrmse_history(),
                                   {static_cast<py::ssize_t>(w.nrmse_history().size())});
                             })
      .def_property_readonly(
          "rewards", [](const World& w) { return VectorToArray(w.rewards(), {w.num_robots()}); })
      .def_property_readonly("collided",
                             [](const World& w) {
                               return VectorToArray<uint8_t, bool>(w.collided(), {w.num_robots()});
                             })
      .def_property_readonly("measurements", [](const World& w) {
        return VectorToArray(w.measurements(), {w.num_robots()});
      });

  py::class_<VecEnv> vec(mod, "VecEnv", "B environments x N robots stepped in parallel in C++.");
  vec.def(py::init<const Config&, int, int, bool>(), py::arg("config"), py::arg("num_envs"),
          py::arg("num_threads") = 1, py::arg("autoreset") = true)
      .def(
          "reset",
          [](VecEnv& v, const py::object& seed) {
            if (seed.is_none()) {
              py::gil_scoped_release release;
              v.Reset();
            } else if (py::isinstance<py::int_>(seed) && !py::isinstance<py::bool_>(seed)) {
              const uint64_t s = SeedFrom(seed);
              if (s > UINT64_MAX - static_cast<uint64_t>(v.num_envs())) {
                throw py::value_error("seed + num_envs must be < 2**64");
              }
              py::gil_scoped_release release;
              v.Reset(s);
            } else if (py::isinstance<py::sequence>(seed) || py::isinstance<py::array>(seed)) {
              std::vector<uint64_t> seeds;
              for (const auto& item : py::iter(seed)) {
                py::object o = py::reinterpret_borrow<py::object>(item);
                if (py::hasattr(o, "__index__")) o = py::int_(o);
                seeds.push_back(SeedFrom(o));
              }
              if (static_cast<int>(seeds.size()) != v.num_envs()) {
                throw py::value_error("seed must hold one seed per environment (" +
                                      std::to_string(v.num_envs()) + "), got " +
                                      std::to_string(seeds.size()));
              }
              py::gil_scoped_release release;
              v.Reset(seeds);
            } else {
              throw py::type_error("seed must be None, an int or a sequence of ints");
            }
          },
          py::arg("seed") = py::none())
      .def(
          "step",
          [](VecEnv& v, const py::handle& actions, const py::object& out) {
            const auto a = ActionsFromArray(actions, {v.num_envs(), v.num_robots()}, "actions");
            float* dst = nullptr;
            if (!out.is_none()) {
              dst = CheckedOutputBuffer(
                  out,
                  {v.num_envs(), v.num_robots(), 1, v.config().obs_height, v.config().obs_width},
                  "out");
            }
            py::gil_scoped_release release;
            v.Step(a.data(), dst);
          },
          py::arg("actions"), py::arg("out") = py::none())
      .def(
          "field",
          [](const VecEnv& v, int i) {
            if (i < 0 || i >= v.num_envs()) throw py::index_error("environment index out of range");
            return GridToArray(v.world(i).field());
          },
          py::arg("index"), "A copy of environment `index`'s ground-truth field.")
      .def(
          "world_estimate",
          [](VecEnv& v, int i) {
            if (i < 0 || i >= v.num_envs()) throw py::index_error("environment index out of range");
            return GridToArray(v.EstimateCopy(i));
          },
          py::arg("index"),
          "A copy of environment `index`'s estimate P~ (the GP mean with estimator 'gp'), "
          "as World.estimate.")
      .def(
          "world_measured_means",
          [](const VecEnv& v, int i) {
            if (i < 0 || i >= v.num_envs()) throw py::index_error("environment index out of range");
            return VectorToArray(v.world(i).estimate().values(),
                                 {v.config().rows, v.config().cols});
          },
          py::arg("index"),
          "A copy of environment `index`'s per-cell measurement means, as "
          "World.measured_means.")
      .def_property_readonly("num_envs", &VecEnv::num_envs)
      .def_property_readonly("num_robots", &VecEnv::num_robots)
      .def_property_readonly("num_threads", &VecEnv::num_threads)
      .def_property_readonly("autoreset", &VecEnv::autoreset)
      .def_property_readonly("config", [](const VecEnv& v) { return v.config(); });
  // Read-only views of the step buffers (docs/semantics.md, "VecEnv").
  DefBufferView(vec, "observations", &VecEnv::observations, PerEnv::kImage);
  DefBufferView(vec, "final_observations", &VecEnv::final_observations, PerEnv::kImage);
  DefBufferView(vec, "rewards", &VecEnv::rewards, PerEnv::kRobot);
  DefBufferView(vec, "collided", &VecEnv::collided, PerEnv::kRobot);
  DefBufferView(vec, "measurements", &VecEnv::measurements, PerEnv::kRobot);
  DefBufferView(vec, "positions", &VecEnv::positions, PerEnv::kCell);
  DefBufferView(vec, "nrmse", &VecEnv::nrmse, PerEnv::kScalar);
  DefBufferView(vec, "steps", &VecEnv::steps, PerEnv::kScalar);
  DefBufferView(vec, "truncated", &VecEnv::truncated, PerEnv::kScalar);
  DefBufferView(vec, "episode_auc", &VecEnv::episode_auc, PerEnv::kScalar);
  DefBufferView(vec, "episode_collisions", &VecEnv::episode_collisions, PerEnv::kScalar);
  DefBufferView(vec, "coverage", &VecEnv::coverage, PerEnv::kScalar);

  mod.attr("NUM_ACTIONS") = World::kNumActions;
}

}  // namespace deepig::bindings
