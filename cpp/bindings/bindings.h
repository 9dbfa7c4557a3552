// Shared declarations of the Python bindings.
#ifndef DEEPIG_BINDINGS_BINDINGS_H_
#define DEEPIG_BINDINGS_BINDINGS_H_

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "deepig/a3c/learning_curve.h"
#include "deepig/a3c/trainer_config.h"
#include "deepig/common/fields.h"
#include "deepig/env/config.h"
#include "deepig/env/episode_recorder.h"
#include "deepig/gp/kernel.h"
#include "deepig/nn/actor_critic.h"

namespace deepig::bindings {

namespace py = pybind11;

void InitEnv(py::module_& mod);
void InitRender(py::module_& mod);
void InitNn(py::module_& mod);
void InitGp(py::module_& mod);
void InitPlan(py::module_& mod);
void InitA3c(py::module_& mod);
void InitDistributed(py::module_& mod);

// Converts an array-like of actions to int32 after checking its shape, dtype (integers,
// or floats that hold integers) and every value (0..3). Raises TypeError / ValueError
// naming `name` and the offending index; nothing is changed when it raises.
std::vector<int> ActionsFromArray(const py::handle& obj, const std::vector<py::ssize_t>& shape,
                                  const char* name);

// Checks a caller-owned output array: dtype float32, C-contiguous, writeable, shape.
float* CheckedOutputBuffer(const py::handle& obj, const std::vector<py::ssize_t>& shape,
                           const char* name);

// A read-only numpy view of `data` kept alive by `owner`.
template <typename T>
py::array View(const T* data, const std::vector<py::ssize_t>& shape, const py::handle& owner,
               py::dtype dtype = py::dtype::of<T>()) {
  py::array a(dtype, shape, {}, data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

std::string ShapeString(const std::vector<py::ssize_t>& shape);
std::vector<py::ssize_t> ShapeOf(const py::array& a);

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// Any array-like of real numbers as a C-contiguous float32 array (a copy when needed);
// TypeError naming `name` otherwise.
FloatArray AsFloat(const py::handle& obj, const char* name);
// ValueError naming `name` unless a has `shape` (`what` says what the shape means).
void RequireShape(const py::array& a, const std::vector<py::ssize_t>& shape, const char* name,
                  const std::string& what = "");
// ValueError naming `name` and the first flat index holding NaN or inf.
void RequireFinite(const FloatArray& a, const char* name);
// The network's flat parameters (or a gradient): a 1-D array of exactly `expected`
// finite numbers, the one check every binding taking parameters uses.
FloatArray FlatParams(const py::handle& obj, size_t expected, const char* name);
// Rasters (Config.dataset, gp_fit's fields): a 2-D array, a 3-D stack or a sequence of
// 2-D arrays of finite numbers; TypeError for another kind, ValueError naming `name`.
std::vector<Grid> RastersFrom(const py::handle& obj, const std::string& name);

// A seed: a Python int in [0, 2**64) (TypeError / ValueError otherwise).
uint64_t SeedFrom(const py::handle& h);

// The actor-critic for observations of in_height x in_width with an LSTM of `hidden`
// units and `channels` filters per convolution (ValueError outside [1, 4096],
// [1, a3c::kMaxHidden] and [1, a3c::kMaxChannels]).
nn::ActorCriticConfig NetConfigFrom(py::ssize_t in_height, py::ssize_t in_width, py::ssize_t hidden,
                                    py::ssize_t channels = 32);

// Optional GP hyperparameters: None gives nullptr; a (lengthscale, sigma_f, sigma_n)
// tuple is validated (ValueError naming `name`) into *storage, which is returned.
const gp::Hyper* HyperFrom(const py::object& obj, const char* name, gp::Hyper* storage);

// An EpisodeBatch as a dict of numpy arrays: nrmse (B, nt+1), auc, collisions,
// coverage, cover_step (B,), and entropy (B, nt+1) when recorded.
py::dict EpisodeBatchToDict(const EpisodeBatch& batch);

// A learning-curve row as the trainers' dict: the CSV's columns plus train_updates and
// train_robot_steps.
py::dict CurveRowToDict(const a3c::CurveRow& r);

// Arguments taken as py::object and checked here, so that a wrong kind is a TypeError
// and a bad value a ValueError naming the parameter and its range (pybind11's own
// conversions say "incompatible function arguments"; docs/semantics.md, "Valid ranges").
// IntArg accepts ints and objects with __index__ (numpy ints), not bools.
int64_t IntArg(const py::handle& h, const char* name, int64_t lo, int64_t hi);
// RealArg accepts ints and floats (numpy ones too), not bools; finite, in [lo, hi].
double RealArg(const py::handle& h, const char* name, double lo, double hi);
bool BoolArg(const py::handle& h, const char* name);

// Applies a dict of trainer options by the names of TrainerConfig::Fields() (the one way
// options reach the C++ trainer and the gradient worker): TypeError for a name that is
// not a field or not among `allowed` (empty: all), or a value of the wrong kind;
// ValueError for an int out of range or a bad seed. `owner` names the caller in errors.
void ApplyTrainerOptions(a3c::TrainerConfig* c, const py::dict& options, const char* owner,
                         const std::vector<std::string>& allowed);

// One read-write property per entry of S::Fields() (common/fields.h): a value of the
// wrong type is pybind11's TypeError, as def_readwrite's.
template <typename S, typename Class>
void DefFieldProperties(Class& cls) {
  for (const FieldSpec<S>& f : S::Fields()) {
    std::visit(
        [&](auto ref) {
          using T = std::decay_t<decltype(ref(std::declval<S&>()))>;
          cls.def_property(
              f.name, [ref](const S& s) -> T { return ref(const_cast<S&>(s)); },
              [ref](S& s, const T& v) { ref(s) = v; }, f.doc);
        },
        f.ref);
  }
}

}  // namespace deepig::bindings

#endif  // DEEPIG_BINDINGS_BINDINGS_H_
