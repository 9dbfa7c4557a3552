// Conversions shared by the evaluation bindings (planners and policies).
#include <pybind11/stl.h>

#include <algorithm>
#include <string>
#include <tuple>

#include "bindings/bindings.h"

namespace deepig::bindings {

namespace {

template <typename T>
py::array_t<T> ToArray(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

}  // namespace

const gp::Hyper* HyperFrom(const py::object& obj, const char* name, gp::Hyper* storage) {
  if (obj.is_none()) return nullptr;
  std::tuple<double, double, double> t;
  try {
    t = obj.cast<std::tuple<double, double, double>>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(name) +
                         " must be None or a (lengthscale, sigma_f, sigma_n) tuple of floats");
  }
  *storage = gp::Hyper{std::get<0>(t), std::get<1>(t), std::get<2>(t)};
  try {
    storage->Validate();
  } catch (const std::invalid_argument& e) {
    throw py::value_error(std::string(name) + ": " + e.what());
  }
  return storage;
}

py::dict EpisodeBatchToDict(const EpisodeBatch& e) {
  const py::ssize_t b = e.num_episodes, w = e.nt + 1;
  py::dict d;
  d["nrmse"] = ToArray(e.nrmse, {b, w});
  d["auc"] = ToArray(e.auc, {b});
  d["collisions"] = ToArray(e.collisions, {b});
  d["coverage"] = ToArray(e.coverage, {b});
  d["cover_step"] = ToArray(e.cover_step, {b});
  if (!e.entropy.empty()) d["entropy"] = ToArray(e.entropy, {b, w});
  return d;
}

}  // namespace deepig::bindings
