// ginnet.read_rgb / ginnet.read_depth: image files decoded exactly as `grasp predict` decodes them.
#include <filesystem>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>

#include "data/image_io.h"
#include "python/arrays.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace grasp::python {

void bind_images(py::module_& m) {
  m.def(
      "read_rgb",
      [](const std::filesystem::path& file) {
        const std::string path = file.string();
        require_file(path, "read_rgb");
        std::string note;
        const cv::Mat rgb = data::read_rgb_image(path, &note);
        if (!note.empty() && PyErr_WarnEx(PyExc_UserWarning, note.c_str(), 1) < 0) throw py::error_already_set();
        return array_copy(rgb);
      },
      py::arg("path"),
      "An 8-bit colour image file (PNG, JPEG...) as an H x W x 3 uint8 array in RGB order (grey and BGRA "
      "images converted, with a warning). FileNotFoundError for a missing file, ValueError for an unreadable one.");
  m.def(
      "read_depth", [](const std::filesystem::path& file) {
        const std::string path = file.string();
        require_file(path, "read_depth");
        return array_copy(data::read_depth_image(path));
      }, py::arg("path"),
      "A depth image file (float32 TIFF in metres, 16-bit PNG in millimetres) as an H x W float32 array in metres "
      "(missing pixels NaN), as grasp predict --depth reads it.");
}

}  // namespace grasp::python
