// Scalar arguments shared by every binding (bindings.h): ints, reals, bools, seeds and
// the network's input size, checked so that a wrong kind is a TypeError and a bad value
// a ValueError naming the parameter and its range (docs/semantics.md, "Valid ranges").
#include <cmath>
#include <sstream>
#include <string>

#include "bindings/bindings.h"

namespace deepig::bindings {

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

nn::ActorCriticConfig NetConfigFrom(py::ssize_t in_height, py::ssize_t in_width, py::ssize_t hidden,
                                    py::ssize_t channels) {
  if (in_height < 1 || in_width < 1 || in_height > 4096 || in_width > 4096) {
    throw py::value_error("in_height and in_width must be in [1, 4096], got " +
                          std::to_string(in_height) + " x " + std::to_string(in_width));
  }
  if (hidden < 1 || hidden > a3c::kMaxHidden) {
    throw py::value_error("hidden must be in [1, " + std::to_string(a3c::kMaxHidden) + "], got " +
                          std::to_string(hidden));
  }
  if (channels < 1 || channels > a3c::kMaxChannels) {
    throw py::value_error("channels must be in [1, " + std::to_string(a3c::kMaxChannels) +
                          "], got " + std::to_string(channels));
  }
  nn::ActorCriticConfig cfg;
  cfg.in_height = static_cast<int>(in_height);
  cfg.in_width = static_cast<int>(in_width);
  cfg.hidden = static_cast<int>(hidden);
  cfg.channels = static_cast<int>(channels);
  return cfg;
}

}  // namespace deepig::bindings
