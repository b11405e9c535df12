// GG-CNN (REFERENCE.md §2, [GG] models/ggcnn.py): a 62,420-parameter fully convolutional grasp network.
#pragma once
#include "nn/models/grasp_model.h"

namespace grasp::nn {

// conv1-3 (k9 s3, k5 s2, k3 s2) and convt1-3 (k3 s2, k5 s2, k9 s3, all output_padding 1), ReLU after
// each, no batch norm, four linear 2x2 heads. Key names as [GG]: conv1..conv3, convt1..convt3,
// pos_output, cos_output, sin_output, width_output. Xavier-uniform (gain 1) weights, PyTorch default biases.
// Filters are [cs, cs/2, cs/4, cs/4, cs/2, cs] with cs = channel_size (32 = the original).
//
// Sizes: the bare network maps S to 12 * ceil(floor(S/3) / 4), which equals S exactly when S is a
// multiple of 12 (300 -> 300). For other sizes forward() pads the input with zeros at the bottom and
// right up to the next multiple of 12 and crops the top-left S x S of the output, so outputs always
// match the input (224 -> padded 228 -> cropped 224; without padding 224 would give 228).
class GGCNN : public GraspModel {
 public:
  explicit GGCNN(ModelConfig c);
  static ModelConfig default_config();  // arch "ggcnn", depth only (input_channels 1), cs 32
  GraspOutput forward(const Tensor& x) override;  // x [N, C_in, H, W] -> each head [N, 1, H, W]

  static int64_t bare_output_size(int64_t input_size);  // without the padding described above

  std::shared_ptr<Conv2d> conv1, conv2, conv3;
  std::shared_ptr<ConvTranspose2d> convt1, convt2, convt3;
  std::shared_ptr<Conv2d> pos_output, cos_output, sin_output, width_output;
};

}  // namespace grasp::nn
