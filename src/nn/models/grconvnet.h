// GR-ConvNet (grconvnet3, REFERENCE.md §2): five residual blocks, linear heads, Xavier init.
#pragma once
#include "nn/models/grasp_model.h"

namespace grasp::nn {

// conv3x3 -> BN -> ReLU -> conv3x3 -> BN, plus the input (no ReLU after the add).
class ResidualBlock : public Layer {
 public:
  explicit ResidualBlock(int channels);
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  std::shared_ptr<Conv2d> conv1, conv2;
  std::shared_ptr<BatchNorm2d> bn1, bn2;
};

class GRConvNet : public EncoderDecoderNet {
 public:
  explicit GRConvNet(ModelConfig c);

 protected:
  Tensor middle(const Tensor& x) override;

 public:
  std::vector<std::shared_ptr<ResidualBlock>> res;  // res1..5
};

}  // namespace grasp::nn
