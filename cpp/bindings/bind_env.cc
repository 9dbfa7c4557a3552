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

std::string ShapeString(const std::vector<py::ssize_t>& shape) {
  std::ostringstream os;
  os << "(";
  for (size_t i = 0; i < shape.size(); ++i) os << (i ? ", " : "") << shape[i];
  os << (shape.size() == 1 ? ",)" : ")");
  return os.str();
}

namespace {

std::string IndexString(py::ssize_t flat, const std::vector<py::ssize_t>& shape) {
  std::vector<py::ssize_t> idx(shape.size());
  for (size_t d = shape.size(); d-- > 0;) {
    idx[d] = flat % shape[d];
    flat /= shape[d];
  }
  std::ostringstream os;
  os << "[";
  for (size_t i = 0; i < idx.size(); ++i) os << (i ? ", " : "") << idx[i];
  os << "]";
  return os.str();
}

std::vector<py::ssize_t> ArrayShape(const py::array& a) {
  return std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim());
}

template <typename T>
void ConvertActions(const py::array& arr, const std::vector<py::ssize_t>& shape, const char* name,
                    std::vector<int>* out) {
  auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(arr);
  const T* p = c.data();
  const py::ssize_t n = c.size();
  out->resize(static_cast<size_t>(n));
  for (py::ssize_t k = 0; k < n; ++k) {
    const T v = p[k];
    if constexpr (std::is_floating_point_v<T>) {
      if (std::isnan(v)) {
        throw py::value_error(std::string(name) + IndexString(k, shape) + " is NaN");
      }
      if (v != std::floor(v)) {
        throw py::value_error(std::string(name) + IndexString(k, shape) + " = " +
                              std::to_string(v) + " is not a whole number");
      }
    }
    if (!(v >= 0 && v <= 3)) {
      std::ostringstream os;
      os << name << IndexString(k, shape) << " = " << +v
         << " is not a valid action (expected 0 up, 1 left, 2 down, 3 right)";
      throw py::value_error(os.str());
    }
    (*out)[static_cast<size_t>(k)] = static_cast<int>(v);
  }
}

}  // namespace

std::vector<int> ActionsFromArray(const py::handle& obj, const std::vector<py::ssize_t>& shape,
                                  const char* name) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (py::error_already_set&) {
  }
  if (!arr) throw py::type_error(std::string(name) + " must be an array of integers");
  const char dkind = arr.dtype().kind();
  if (dkind != 'i' && dkind != 'u' && dkind != 'f') {
    throw py::type_error(std::string(name) + " must hold integers (or whole floats), got dtype " +
                         py::str(arr.dtype()).cast<std::string>());
  }
  if (ArrayShape(arr) != shape) {
    throw py::value_error(std::string(name) + " must have shape " + ShapeString(shape) + ", got " +
                          ShapeString(ArrayShape(arr)));
  }
  std::vector<int> out;
  const char kind = arr.dtype().kind();
  const py::ssize_t size = arr.dtype().itemsize();
  if (kind == 'i') {
    if (size == 1) ConvertActions<int8_t>(arr, shape, name, &out);
    if (size == 2) ConvertActions<int16_t>(arr, shape, name, &out);
    if (size == 4) ConvertActions<int32_t>(arr, shape, name, &out);
    if (size == 8) ConvertActions<int64_t>(arr, shape, name, &out);
  } else if (kind == 'u') {
    if (size == 1) ConvertActions<uint8_t>(arr, shape, name, &out);
    if (size == 2) ConvertActions<uint16_t>(arr, shape, name, &out);
    if (size == 4) ConvertActions<uint32_t>(arr, shape, name, &out);
    if (size == 8) ConvertActions<uint64_t>(arr, shape, name, &out);
  } else if (kind == 'f') {
    if (size == 4) {
      ConvertActions<float>(arr, shape, name, &out);
    } else if (size == 8) {
      ConvertActions<double>(arr, shape, name, &out);
    } else {  // float16, longdouble: whole values are exact in float64
      py::array wide = arr.attr("astype")("float64");
      ConvertActions<double>(wide, shape, name, &out);
    }
  } else {
    throw py::type_error(std::string(name) + " must hold integers (or whole floats), got dtype " +
                         py::str(arr.dtype()).cast<std::string>());
  }
  if (static_cast<py::ssize_t>(out.size()) != arr.size()) {
    throw py::type_error(std::string(name) + ": unsupported dtype " +
                         py::str(arr.dtype()).cast<std::string>());
  }
  return out;
}

float* CheckedOutputBuffer(const py::handle& obj, const std::vector<py::ssize_t>& shape,
                           const char* name) {
  if (!py::isinstance<py::array>(obj))
    throw py::type_error(std::string(name) + " must be a numpy array");
  py::array a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<float>())) {
    throw py::type_error(std::string(name) + " must have dtype float32, got " +
                         py::str(a.dtype()).cast<std::string>());
  }
  if (ArrayShape(a) != shape) {
    throw py::value_error(std::string(name) + " must have shape " + ShapeString(shape) + ", got " +
                          ShapeString(ArrayShape(a)));
  }
  if (!(a.flags() & py::array::c_style)) {
    throw py::value_error(std::string(name) + " must be C-contiguous");
  }
  if (!a.writeable()) throw py::value_error(std::string(name) + " is read-only");
  return static_cast<float*>(a.mutable_data());
}

namespace {

std::shared_ptr<const std::vector<Grid>> DatasetFromPython(const py::object& obj) {
  if (obj.is_none()) return nullptr;
  std::vector<py::array_t<double, py::array::c_style | py::array::forcecast>> rasters;
  auto as_array = [](const py::handle& h) {
    try {
      return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
    } catch (py::error_already_set&) {
      return py::array_t<double, py::array::c_style | py::array::forcecast>();
    }
  };
  auto whole = as_array(obj);
  if (whole && (whole.ndim() == 2 || whole.ndim() == 3)) {
    if (whole.ndim() == 2) {
      rasters.push_back(whole);
    } else {
      for (py::ssize_t i = 0; i < whole.shape(0); ++i) {
        rasters.push_back(as_array(obj.attr("__getitem__")(i)));
      }
    }
  } else if (py::isinstance<py::sequence>(obj) && !py::isinstance<py::str>(obj)) {
    for (const auto& item : obj) {
      auto a = as_array(item);
      if (!a || a.ndim() != 2) {
        throw py::value_error(
            "invalid config field 'dataset': every raster must be a 2-D array of numbers");
      }
      rasters.push_back(a);
    }
  } else {
    throw py::value_error(
        "invalid config field 'dataset': expected a 2-D array, a 3-D stack, or a list of 2-D "
        "arrays");
  }
  auto out = std::make_shared<std::vector<Grid>>();
  for (size_t i = 0; i < rasters.size(); ++i) {
    const auto& a = rasters[i];
    Grid g = Eigen::Map<const Grid>(a.data(), a.shape(0), a.shape(1));
    if (!g.allFinite()) {
      throw py::value_error("invalid config field 'dataset': raster " + std::to_string(i) +
                            " contains NaN or inf");
    }
    out->push_back(std::move(g));
  }
  if (out->empty()) throw py::value_error("invalid config field 'dataset': no rasters given");
  return out;
}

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

}  // namespace

int64_t IntArg(const py::handle& h, const char* name, int64_t lo, int64_t hi) {
  const bool is_bool =
      py::isinstance<py::bool_>(h) || py::isinstance(h, py::module_::import("numpy").attr("bool_"));
  if (is_bool || !(py::isinstance<py::int_>(h) || py::hasattr(h, "__index__"))) {
    throw py::type_error(std::string(name) + " must be an int in [" + std::to_string(lo) + ", " +
                         std::to_string(hi) + "], got " +
                         py::str(py::type::handle_of(h).attr("__name__")).cast<std::string>());
  }
  const py::int_ v(py::reinterpret_borrow<py::object>(h).attr("__index__")());
  if (v < py::int_(lo) || v > py::int_(hi)) {
    throw py::value_error(std::string(name) + " must be in [" + std::to_string(lo) + ", " +
                          std::to_string(hi) + "], got " + py::str(v).cast<std::string>());
  }
  return v.cast<int64_t>();
}

double RealArg(const py::handle& h, const char* name, double lo, double hi) {
  const bool is_bool =
      py::isinstance<py::bool_>(h) || py::isinstance(h, py::module_::import("numpy").attr("bool_"));
  const bool real = py::isinstance<py::int_>(h) || py::isinstance<py::float_>(h) ||
                    py::isinstance(h, py::module_::import("numbers").attr("Real"));
  if (is_bool || !real) {
    throw py::type_error(std::string(name) + " must be a real number, got " +
                         py::str(py::type::handle_of(h).attr("__name__")).cast<std::string>());
  }
  const double v = py::float_(py::reinterpret_borrow<py::object>(h)).cast<double>();
  if (!std::isfinite(v) || v < lo || v > hi) {
    std::ostringstream os;
    os << name << " must be finite and in [" << lo << ", " << hi << "], got " << v;
    throw py::value_error(os.str());
  }
  return v;
}

bool BoolArg(const py::handle& h, const char* name) {
  if (!py::isinstance<py::bool_>(h) &&
      !py::isinstance(h, py::module_::import("numpy").attr("bool_"))) {
    throw py::type_error(std::string(name) + " must be a bool, got " +
                         py::str(py::type::handle_of(h).attr("__name__")).cast<std::string>());
  }
  return py::reinterpret_borrow<py::object>(h).cast<bool>();
}

uint64_t SeedFrom(const py::handle& h) {
  if (!py::isinstance<py::int_>(h) || py::isinstance<py::bool_>(h)) {
    throw py::type_error("seed must be an int, got " +
                         py::str(py::type::of(h)).cast<std::string>());
  }
  const py::int_ v = py::reinterpret_borrow<py::int_>(h);
  if (v < py::int_(0) || v >= py::int_(py::module_::import("builtins").attr("pow")(2, 64))) {
    throw py::value_error("seed must be in [0, 2**64), got " + py::str(h).cast<std::string>());
  }
  return v.cast<uint64_t>();
}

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
          [](Config& c, const py::object& obj) { c.dataset = DatasetFromPython(obj); },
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

  py::class_<VecEnv>(mod, "VecEnv", "B environments x N robots stepped in parallel in C++.")
      .def(py::init<const Config&, int, int, bool>(), py::arg("config"), py::arg("num_envs"),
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
      .def_property_readonly("config", [](const VecEnv& v) { return v.config(); })
#define DEEPIG_OBS_SHAPE \
  {v.num_envs(), v.num_robots(), 1, v.config().obs_height, v.config().obs_width}
      .def_property_readonly("observations",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return View(v.observations().data(), DEEPIG_OBS_SHAPE, self);
                             })
      .def_property_readonly("final_observations",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return View(v.final_observations().data(), DEEPIG_OBS_SHAPE, self);
                             })
#undef DEEPIG_OBS_SHAPE
      .def_property_readonly(
          "rewards",
          [](py::object self) {
            auto& v = self.cast<VecEnv&>();
            return View(v.rewards().data(), {v.num_envs(), v.num_robots()}, self);
          })
      .def_property_readonly("collided",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return BoolView(v.collided(), {v.num_envs(), v.num_robots()}, self);
                             })
      .def_property_readonly(
          "measurements",
          [](py::object self) {
            auto& v = self.cast<VecEnv&>();
            return View(v.measurements().data(), {v.num_envs(), v.num_robots()}, self);
          })
      .def_property_readonly(
          "positions",
          [](py::object self) {
            auto& v = self.cast<VecEnv&>();
            return View(v.positions().data(), {v.num_envs(), v.num_robots(), 2}, self);
          })
      .def_property_readonly("nrmse",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return View(v.nrmse().data(), {v.num_envs()}, self);
                             })
      .def_property_readonly("steps",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return View(v.steps().data(), {v.num_envs()}, self);
                             })
      .def_property_readonly("truncated",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return BoolView(v.truncated(), {v.num_envs()}, self);
                             })
      .def_property_readonly("episode_auc",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return View(v.episode_auc().data(), {v.num_envs()}, self);
                             })
      .def_property_readonly("episode_collisions",
                             [](py::object self) {
                               auto& v = self.cast<VecEnv&>();
                               return View(v.episode_collisions().data(), {v.num_envs()}, self);
                             })
      .def_property_readonly("coverage", [](py::object self) {
        auto& v = self.cast<VecEnv&>();
        return View(v.coverage().data(), {v.num_envs()}, self);
      });

  mod.attr("NUM_ACTIONS") = World::kNumActions;
}

}  // namespace deepig::bindings
