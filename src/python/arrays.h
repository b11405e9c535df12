// numpy arrays <-> the engine's types: images as cv::Mat, tensors as ag::Tensor; dtype and shape checked
// with messages that name the expected ones.
#pragma once
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <pybind11/numpy.h>

#include "autograd/tensor.h"

namespace grasp::python {

// "float64 array of shape (480, 640)": an array in words, for error messages.
std::string describe(const pybind11::array& a);

// An H x W x 3 uint8 array as CV_8UC3 RGB: a view of a C-contiguous RGB array (any other strides are
// copied first), converted when `bgr` (cv2.imread's order). Throws grasp::Error naming `what` otherwise.
cv::Mat rgb_from_array(const pybind11::array& a, bool bgr, const std::string& what);
// An H x W float32, float64 or uint16 depth array as a cv::Mat of that type, values unchanged: a view of a
// C-contiguous array (others copied). Throws grasp::Error naming `what` for any other array.
cv::Mat raw_depth_from_array(const pybind11::array& a, const std::string& what, const std::string& units);
// An H x W depth array (float32 / float64 metres, uint16 millimetres with 0 = missing) as CV_32FC1 metres,
// a new buffer (data::depth_to_metres, the CLI's decoding of a depth file).
cv::Mat depth_from_array(const pybind11::array& a, const std::string& what);

// A float32 array copied into a new engine tensor of the same shape (any strides).
ag::Tensor tensor_from_array(const pybind11::array& a);
// A float32 numpy view of `t`'s buffer with `shape` (numel equal): no copy; the array keeps the tensor alive.
pybind11::array array_view(const ag::Tensor& t, const std::vector<pybind11::ssize_t>& shape);
// A copy of a cv::Mat (8-bit or float, 1 or 3 channels) as an H x W or H x W x C array.
pybind11::array array_copy(const cv::Mat& image);

}  // namespace grasp::python
