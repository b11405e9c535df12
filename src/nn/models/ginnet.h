// GI-NNet: generative inception network (REFERENCE.md §1): 592,300 parameters for RGB-D at cs=32.
#pragma once
#include "nn/models/grasp_model.h"

namespace grasp::nn {

// Four branches on x [N, C, H, W]: 1x1; 1x1 -> 3x3; 1x1 -> 5x5; maxpool 3x3 -> 1x1 (all ReLU),
// concatenated to C channels, then ReLU(concat + x).
class InceptionBlock : public Layer {
 public:
  explicit InceptionBlock(int channels);  // branch widths 36/68/16/8 (reduce 32/8) at 128, scaled otherwise
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  std::shared_ptr<Conv2d> conv_cat1, conv_cat2pre, conv_cat2, conv_cat3pre, conv_cat3, conv_cat4;
  std::shared_ptr<MaxPool2d> pool;
};

class GINNet : public EncoderDecoderNet {
 public:
  explicit GINNet(ModelConfig c);  // Kaiming-normal (fan_in, ReLU) on every conv weight

 protected:
  Tensor middle(const Tensor& x) override;

 public:
  std::shared_ptr<Dropout> drop1, drop2, drop3;  // p = 0.3, 0.3, 0.5 (fixed, as the reference)
  std::vector<std::shared_ptr<InceptionBlock>> inception;  // inception1..5
  std::vector<std::shared_ptr<BatchNorm2d>> bni;           // bni1..5
};

}  // namespace grasp::nn
