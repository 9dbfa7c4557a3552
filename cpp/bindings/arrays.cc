// Array arguments shared by every binding (bindings.h): shapes, float and action
// arrays, the network's flat parameters, rasters. TypeError for a value of the wrong
// kind, ValueError naming the parameter for a wrong shape or NaN / inf.
#include <pybind11/stl.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "bindings/bindings.h"

namespace deepig::bindings {

std::string ShapeString(const std::vector<py::ssize_t>& shape) {
  std::ostringstream os;
  os << "(";
  for (size_t i = 0; i < shape.size(); ++i) os << (i ? ", " : "") << shape[i];
  os << (shape.size() == 1 ? ",)" : ")");
  return os.str();
}

std::vector<py::ssize_t> ShapeOf(const py::array& a) {
  return std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim());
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
  if (ShapeOf(arr) != shape) {
    throw py::value_error(std::string(name) + " must have shape " + ShapeString(shape) + ", got " +
                          ShapeString(ShapeOf(arr)));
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
  if (ShapeOf(a) != shape) {
    throw py::value_error(std::string(name) + " must have shape " + ShapeString(shape) + ", got " +
                          ShapeString(ShapeOf(a)));
  }
  if (!(a.flags() & py::array::c_style)) {
    throw py::value_error(std::string(name) + " must be C-contiguous");
  }
  if (!a.writeable()) throw py::value_error(std::string(name) + " is read-only");
  return static_cast<float*>(a.mutable_data());
}

// Any array-like of real numbers as a C-contiguous float32 array (a copy when needed).
FloatArray AsFloat(const py::handle& obj, const char* name) {
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (py::error_already_set&) {
  }
  if (!arr) throw py::type_error(std::string(name) + " must be an array of numbers");
  const char kind = arr.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b') {
    throw py::type_error(std::string(name) + " must hold real numbers, got dtype " +
                         py::str(arr.dtype()).cast<std::string>());
  }
  return FloatArray::ensure(arr);
}

void RequireShape(const py::array& a, const std::vector<py::ssize_t>& shape, const char* name,
                  const std::string& what) {
  if (ShapeOf(a) != shape) {
    throw py::value_error(std::string(name) + " must have shape " + ShapeString(shape) +
                          (what.empty() ? "" : " (" + what + ")") + ", got " +
                          ShapeString(ShapeOf(a)));
  }
}

void RequireFinite(const FloatArray& a, const char* name) {
  const float* p = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(p[i])) {
      throw py::value_error(std::string(name) + " contains NaN or inf (flat index " +
                            std::to_string(i) + ")");
    }
  }
}

FloatArray FlatParams(const py::handle& obj, size_t expected, const char* name) {
  FloatArray a = AsFloat(obj, name);
  if (a.ndim() != 1) {
    throw py::value_error(std::string(name) + " must be 1-D, got shape " + ShapeString(ShapeOf(a)));
  }
  if (static_cast<size_t>(a.size()) != expected) {
    throw py::value_error(std::string(name) + " has " + std::to_string(a.size()) +
                          " values; the network has " + std::to_string(expected) + " parameters");
  }
  RequireFinite(a, name);
  return a;
}

std::vector<Grid> RastersFrom(const py::handle& obj, const std::string& name) {
  using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
  auto as_array = [](const py::handle& h) {
    try {
      return DoubleArray::ensure(h);
    } catch (py::error_already_set&) {
      return DoubleArray();
    }
  };
  std::vector<Grid> out;
  auto add = [&](const DoubleArray& a) {
    if (!a || a.ndim() != 2) {
      PyErr_Clear();
      throw py::value_error(name + ": every raster must be a 2-D array of numbers");
    }
    Grid g = Eigen::Map<const Grid>(a.data(), a.shape(0), a.shape(1));
    if (!g.allFinite()) {
      throw py::value_error(name + ": raster " + std::to_string(out.size()) +
                            " contains NaN or inf");
    }
    out.push_back(std::move(g));
  };
  const bool sequence = py::isinstance<py::sequence>(obj) && !py::isinstance<py::str>(obj) &&
                        !py::isinstance<py::bytes>(obj);
  DoubleArray whole = py::isinstance<py::array>(obj) || sequence ? as_array(obj) : DoubleArray();
  PyErr_Clear();
  if (whole && whole.ndim() == 2) {
    add(whole);
  } else if (whole && whole.ndim() == 3) {
    for (py::ssize_t i = 0; i < whole.shape(0); ++i) add(as_array(obj.attr("__getitem__")(i)));
  } else if (sequence) {
    for (const auto& item : obj) add(as_array(item));
  } else {
    throw py::type_error(name + " must be a 2-D array, a 3-D stack or a list of 2-D arrays, got " +
                         py::str(py::type::handle_of(obj).attr("__name__")).cast<std::string>());
  }
  if (out.empty()) throw py::value_error(name + ": needs at least one field (raster), got none");
  return out;
}

}  // namespace deepig::bindings
