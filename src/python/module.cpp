// The _ginnet extension module: the engine's grasp models from Python (the package is python/ginnet).
#include <pybind11/pybind11.h>

#include "common/paths.h"
#include "python/bindings.h"

namespace py = pybind11;

PYBIND11_MODULE(_ginnet, m) {
  m.doc() =
      "ginnet.cpp's engine from Python: load a grasp model, predict grasps on numpy images, run the network.\n"
      "The same C++ code as the `grasp` command line (no copy of its logic in Python).";
  m.attr("__version__") = GRASP_VERSION;
  m.def("shared_dir", [] { return grasp::shared_dir().string(); },
        "The shared data folder the engine reads: $GRASP_SHARED_DIR, else ../shared beside the working directory "
        "or the source tree.");
  grasp::python::bind_errors(m);
  grasp::python::bind_grasp(m);
  grasp::python::bind_images(m);
  grasp::python::bind_robot(m);  // before the model: predict_and_plan's signature names Robot and Camera
  grasp::python::bind_model(m);
  grasp::python::bind_dataset(m);
  grasp::python::bind_train(m);
}
