// ginnet.Grasp: one detected grasp in full-image pixels (common/grasp.h), as `grasp predict --json` writes it.
#include <cmath>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "common/check.h"
#include "common/grasp.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace grasp::python {

void bind_grasp(py::module_& m) {
  py::class_<Grasp>(m, "Grasp",
                    "A grasp in full-image pixels: centre (x = column, y = row), angle in radians (counter-clockwise "
                    "on screen; angle_deg in degrees), length = the gripper opening (px), width = the jaw size (px), "
                    "quality = the network's grasp quality at the centre.")
      .def(py::init([](double x, double y, double angle, double length, double width, double quality) {
             Grasp g;
             g.center = {y, x};
             g.angle = angle;
             g.length = length;
             g.width = width;
             g.quality = quality;
             return g;
           }),
           py::arg("x"), py::arg("y"), py::arg("angle"), py::arg("length"), py::arg("width") = 0.0,
           py::arg("quality") = 0.0, "A grasp at column x, row y; angle in radians; length (opening) and width in px.")
      .def_property_readonly("center", [](const Grasp& g) { return py::make_tuple(g.center.c, g.center.r); },
                             "(x, y): column, row in full-image pixels")
      .def_property("x", [](const Grasp& g) { return g.center.c; }, [](Grasp& g, double v) { g.center.c = v; },
                    "Centre column (px)")
      .def_property("y", [](const Grasp& g) { return g.center.r; }, [](Grasp& g, double v) { g.center.r = v; },
                    "Centre row (px)")
      .def_readwrite("angle", &Grasp::angle, "Angle in radians, counter-clockwise on screen, in [-pi/2, pi/2)")
      .def_property_readonly("angle_deg", [](const Grasp& g) { return g.angle * 180.0 / M_PI; }, "Angle in degrees")
      .def_readwrite("length", &Grasp::length, "Gripper opening (px): `opening_px` of grasp predict --json")
      .def_readwrite("width", &Grasp::width, "Jaw size (px): `jaw_px` of grasp predict --json")
      .def_readwrite("quality", &Grasp::quality, "Grasp quality at the centre (0..1 for GI-NNet)")
      .def(
          "corners",
          [](const Grasp& g) {
            py::array_t<double> out({4, 2});
            auto r = out.mutable_unchecked<2>();
            const GraspRect rect = g.to_rect();
            for (int i = 0; i < 4; ++i) {
              r(i, 0) = rect.pts[size_t(i)].c;
              r(i, 1) = rect.pts[size_t(i)].r;
            }
            return out;
          },
          "The rectangle's 4 corners as a 4 x 2 float64 array of (x, y) = (column, row); corners 0-1 span the "
          "opening, 1-2 the jaws (grasp predict --json's corners_rc, columns swapped)")
      .def("__repr__", [](const Grasp& g) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "Grasp(x=%.1f, y=%.1f, angle_deg=%.1f, length=%.1f, width=%.1f, quality=%.3f)",
                      g.center.c, g.center.r, g.angle * 180.0 / M_PI, g.length, g.width, g.quality);
        return std::string(buf);
      });
}

}  // namespace grasp::python
