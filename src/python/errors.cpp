// The engine's exceptions as Python's: grasp::Error (bad input) -> ValueError, RuntimeFailure -> RuntimeError.
#include <pybind11/pybind11.h>

#include <filesystem>

#include "common/check.h"
#include "common/suggest.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace grasp::python {

void require_file(const std::string& path, const std::string& what) {
  if (std::filesystem::is_regular_file(path)) return;
  const std::string message =
      str_cat(what, ": expected an existing file, got '", path, "'", did_you_mean_path(path));
  PyErr_SetString(PyExc_FileNotFoundError, message.c_str());
  throw py::error_already_set();
}

void bind_errors(py::module_& m) {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const RuntimeFailure& e) {  // first: a RuntimeFailure is also an Error
      PyErr_SetString(PyExc_RuntimeError, e.what());
    } catch (const Error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
}

}  // namespace grasp::python
