// GG-CNN layers, Xavier initialisation and the pad-to-multiple-of-12 forward.
#include "nn/models/ggcnn.h"

#include "common/check.h"
#include "nn/init.h"

namespace grasp::nn {

namespace {
constexpr int64_t kSizeMultiple = 12;  // total stride 3*2*2, and the heads remove the extra pixel

// x [N, C, H, W] -> [N, C, H + bottom, W + right], zeros appended (differentiable).
Tensor pad_bottom_right(const Tensor& x, int64_t bottom, int64_t right) {
  Tensor y = x;
  if (bottom > 0) y = ag::concat({y, Tensor::zeros({y.size(0), y.size(1), bottom, y.size(3)})}, 2);
  if (right > 0) y = ag::concat({y, Tensor::zeros({y.size(0), y.size(1), y.size(2), right})}, 3);
  return y;
}

Tensor crop_top_left(const Tensor& y, int64_t h, int64_t w) {
  Tensor out = y;
  if (out.size(2) != h) out = ag::slice(out, 2, 0, h);
  if (out.size(3) != w) out = ag::slice(out, 3, 0, w);
  return out;
}
}  // namespace

GGCNN::GGCNN(ModelConfig c) : GraspModel("GGCNN", std::move(c)) {
  const int in = config.input_channels, cs = config.channel_size;
  GRASP_CHECK(in > 0 && cs >= 4 && cs % 4 == 0, "GGCNN: expected input_channels > 0 and channel_size a positive multiple of 4, got ",
              in, " and ", cs);
  const int f0 = cs, f1 = cs / 2, f2 = cs / 4;  // [32, 16, 8, 8, 16, 32] at cs = 32
  conv1 = register_module("conv1", std::make_shared<Conv2d>(Conv2dConfig{in, f0, 9, 3, 3}));
  conv2 = register_module("conv2", std::make_shared<Conv2d>(Conv2dConfig{f0, f1, 5, 2, 2}));
  conv3 = register_module("conv3", std::make_shared<Conv2d>(Conv2dConfig{f1, f2, 3, 2, 1}));
  convt1 = register_module("convt1", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{f2, f2, 3, 2, 1, 1}));
  convt2 = register_module("convt2", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{f2, f1, 5, 2, 2, 1}));
  convt3 = register_module("convt3", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{f1, f0, 9, 3, 3, 1}));
  pos_output = register_module("pos_output", std::make_shared<Conv2d>(Conv2dConfig{f0, 1, 2}));
  cos_output = register_module("cos_output", std::make_shared<Conv2d>(Conv2dConfig{f0, 1, 2}));
  sin_output = register_module("sin_output", std::make_shared<Conv2d>(Conv2dConfig{f0, 1, 2}));
  width_output = register_module("width_output", std::make_shared<Conv2d>(Conv2dConfig{f0, 1, 2}));
  apply([](Module& m) {
    if (auto* conv = dynamic_cast<Conv2d*>(&m)) init::xavier_uniform(conv->weight, init::FanLayout::Conv);
    if (auto* convt = dynamic_cast<ConvTranspose2d*>(&m)) init::xavier_uniform(convt->weight, init::FanLayout::ConvTranspose);
  });
}

ModelConfig GGCNN::default_config() {
  ModelConfig c;
  c.arch = "ggcnn";
  c.input_channels = 1;
  c.channel_size = 32;
  c.dropout = false;
  return c;
}

int64_t GGCNN::bare_output_size(int64_t s) {
  const int64_t s3 = (s / 3 + 3) / 4;  // conv1 -> floor(S/3), conv2 and conv3 halve rounding up
  return kSizeMultiple * s3;            // convt1-3 -> 12 * s3 + 1, the 2x2 heads remove one pixel
}

GraspOutput GGCNN::forward(const Tensor& x) {
  GRASP_CHECK(x.dim() == 4 && x.size(1) == config.input_channels, "GGCNN: input should be [N, ", config.input_channels,
              ", H, W], got ", x.shape());
  const int64_t h = x.size(2), w = x.size(3);
  GRASP_CHECK(h > 0 && w > 0, "GGCNN: input should have positive height and width, got ", x.shape());
  auto round_up = [](int64_t v) { return (v + kSizeMultiple - 1) / kSizeMultiple * kSizeMultiple; };
  Tensor y = pad_bottom_right(x, round_up(h) - h, round_up(w) - w);  // [N, C, H', W'], multiples of 12
  y = ag::relu((*conv1)(y));   // [N, cs, H'/3, W'/3]
  y = ag::relu((*conv2)(y));   // [N, cs/2, H'/6, W'/6]
  y = ag::relu((*conv3)(y));   // [N, cs/4, H'/12, W'/12]
  y = ag::relu((*convt1)(y));  // [N, cs/4, H'/6, W'/6]
  y = ag::relu((*convt2)(y));  // [N, cs/2, H'/3, W'/3]
  y = ag::relu((*convt3)(y));  // [N, cs, H'+1, W'+1]
  GraspOutput out;
  out.pos = crop_top_left((*pos_output)(y), h, w);  // [N, 1, H, W]
  out.cos = crop_top_left((*cos_output)(y), h, w);
  out.sin = crop_top_left((*sin_output)(y), h, w);
  out.width = crop_top_left((*width_output)(y), h, w);
  return out;
}

}  // namespace grasp::nn
