// deepig._core: the C++ core exposed to Python. One init_<area> per bind_<area>.cc.
#include <pybind11/pybind11.h>

#include <stdexcept>

#include "bindings/bindings.h"

PYBIND11_MODULE(_core, m) {
  m.doc() = "DeepIG C++ core: multi-robot information-gathering environment and tools.";
  // A call in the wrong state (step after truncation, before reset) is a ValueError,
  // like every other bad input.
  pybind11::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::logic_error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  deepig::bindings::InitEnv(m);
  deepig::bindings::InitRender(m);
  deepig::bindings::InitNn(m);
  deepig::bindings::InitGp(m);
  deepig::bindings::InitPlan(m);
  deepig::bindings::InitA3c(m);
  deepig::bindings::InitDistributed(m);
}
