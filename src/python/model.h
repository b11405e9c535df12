// The Python-side grasp model: the engine's model, its file, and the lock that makes calls on it run one at a time.
#pragma once
#include <memory>
#include <mutex>
#include <string>

#include "autograd/kernels/conv.h"
#include "nn/models/grasp_model.h"

namespace grasp::python {

// A loaded model (ginnet.Model). Calls on one Model run one at a time (predict switches it to eval mode
// and back); different Models run in parallel. Take `mu` with the GIL released, and run the engine under
// a kernels::ThreadConvPrecision of `precision` (this model's, not the process's).
struct Model {
  std::shared_ptr<nn::GraspModel> net;
  std::string path;
  kernels::ConvPrecision precision = kernels::ConvPrecision::fp32;
  std::mutex mu;
};

}  // namespace grasp::python
