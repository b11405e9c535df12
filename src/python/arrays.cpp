// numpy <-> cv::Mat / ag::Tensor conversions with checked dtypes and shapes.
#include "python/arrays.h"

#include <cstring>

#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "data/image_io.h"

namespace py = pybind11;

namespace grasp::python {

std::string describe(const py::array& a) {
  std::string shape = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += str_cat(i ? ", " : "", a.shape(i));
  shape += a.ndim() == 1 ? ",)" : ")";
  return str_cat(std::string(py::str(a.dtype())), " array of shape ", shape);
}

cv::Mat rgb_from_array(const py::array& a, bool bgr, const std::string& what) {
  GRASP_CHECK(py::isinstance<py::array_t<uint8_t>>(a) && a.ndim() == 3 && a.shape(2) == 3, what,
              ": expected an H x W x 3 uint8 array (", bgr ? "BGR, as bgr=True says" : "RGB order; bgr=True for cv2.imread's BGR",
              "), got a ", describe(a));
  const auto c = py::array_t<uint8_t, py::array::c_style>::ensure(a);  // a view when already C-contiguous
  GRASP_CHECK(c, what, ": could not read the array as C-contiguous uint8");
  const cv::Mat view(int(c.shape(0)), int(c.shape(1)), CV_8UC3, const_cast<uint8_t*>(c.data()));
  cv::Mat out;
  if (bgr) {
    cv::cvtColor(view, out, cv::COLOR_BGR2RGB);
  } else if (c.ptr() == a.ptr()) {
    out = view;  // the caller's buffer: read, never written (the frame path copies what it changes)
  } else {
    out = view.clone();  // `c` is a temporary copy of a strided array
  }
  return out;
}

cv::Mat raw_depth_from_array(const py::array& a, const std::string& what, const std::string& units) {
  int type = -1;
  if (py::isinstance<py::array_t<float>>(a)) type = CV_32FC1;
  if (py::isinstance<py::array_t<double>>(a)) type = CV_64FC1;
  if (py::isinstance<py::array_t<uint16_t>>(a)) type = CV_16UC1;
  GRASP_CHECK(type >= 0 && a.ndim() == 2, what, ": expected an H x W ", units, ", got a ", describe(a));
  const py::array c = py::array::ensure(a, py::array::c_style);
  GRASP_CHECK(c, what, ": could not read the array as C-contiguous");
  const cv::Mat view(int(c.shape(0)), int(c.shape(1)), type, const_cast<void*>(c.data()));
  return c.ptr() == a.ptr() ? view : view.clone();  // a copy of a strided array outlives its temporary
}

cv::Mat depth_from_array(const py::array& a, const std::string& what) {
  const cv::Mat raw =
      raw_depth_from_array(a, what, "float32 array (metres) or uint16 array (millimetres, 0 = no return)");
  return data::depth_to_metres(raw, what);  // a new CV_32FC1 buffer: depth repair never writes the caller's
}

ag::Tensor tensor_from_array(const py::array& a) {
  const auto c = py::array_t<float, py::array::c_style>::ensure(a);
  GRASP_CHECK(c, "could not read the array as C-contiguous float32");
  ag::Shape shape;
  for (py::ssize_t i = 0; i < c.ndim(); ++i) shape.push_back(c.shape(i));
  ag::Tensor t = ag::Tensor::empty(shape);
  std::memcpy(t.data(), c.data(), sizeof(float) * size_t(t.numel()));
  return t;
}

py::array array_view(const ag::Tensor& t, const std::vector<py::ssize_t>& shape) {
  auto* keep = new ag::Tensor(t);  // one more handle on the engine's buffer, dropped with the array
  py::capsule base(keep, [](void* p) { delete static_cast<ag::Tensor*>(p); });
  return py::array_t<float>(shape, keep->data(), base);
}

py::array array_copy(const cv::Mat& image) {
  GRASP_CHECK(image.depth() == CV_8U || image.depth() == CV_32F, "array_copy: unsupported pixel type");
  const cv::Mat m = image.isContinuous() ? image : image.clone();
  std::vector<py::ssize_t> shape{m.rows, m.cols};
  if (m.channels() > 1) shape.push_back(m.channels());
  py::array out = image.depth() == CV_8U ? py::array(py::array_t<uint8_t>(shape)) : py::array(py::array_t<float>(shape));
  std::memcpy(out.mutable_data(), m.data, m.total() * m.elemSize());
  return out;
}

}  // namespace grasp::python
