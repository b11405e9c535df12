// Shared encoder/decoder of GI-NNet and GR-ConvNet (REFERENCE.md §1.1, §2).
#include "nn/models/grasp_model.h"

#include <algorithm>
#include <iterator>
#include <vector>

#include "autograd/kernels/conv.h"
#include "common/check.h"

namespace grasp::nn {

EncoderDecoderNet::EncoderDecoderNet(std::string type, ModelConfig c, bool bounded)
    : GraspModel(std::move(type), std::move(c)), bounded_heads_(bounded) {
  const int in = config.input_channels, cs = config.channel_size;
  GRASP_CHECK(in > 0 && cs > 0, type_name(), ": input_channels and channel_size must be positive, got ", in, " and ", cs);
  conv1 = register_module("conv1", std::make_shared<Conv2d>(Conv2dConfig{in, cs, 9, 1, 4}));
  bn1 = register_module("bn1", std::make_shared<BatchNorm2d>(cs));
  conv2 = register_module("conv2", std::make_shared<Conv2d>(Conv2dConfig{cs, 2 * cs, 4, 2, 1}));
  bn2 = register_module("bn2", std::make_shared<BatchNorm2d>(2 * cs));
  conv3 = register_module("conv3", std::make_shared<Conv2d>(Conv2dConfig{2 * cs, 4 * cs, 4, 2, 1}));
  bn3 = register_module("bn3", std::make_shared<BatchNorm2d>(4 * cs));
  conv4 = register_module("conv4", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{4 * cs, 2 * cs, 4, 2, 1, 1}));
  bn4 = register_module("bn4", std::make_shared<BatchNorm2d>(2 * cs));
  conv5 = register_module("conv5", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{2 * cs, cs, 4, 2, 2, 1}));
  bn5 = register_module("bn5", std::make_shared<BatchNorm2d>(cs));
  conv6 = register_module("conv6", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{cs, cs, 9, 1, 4, 0}));
  for (auto* bn : {&bn1, &bn2, &bn3, &bn4, &bn5}) (*bn)->relu = true;  // each feeds a ReLU: one op, one pass
  pos_output = register_module("pos_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  cos_output = register_module("cos_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  sin_output = register_module("sin_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  width_output = register_module("width_output", std::make_shared<Conv2d>(Conv2dConfig{cs, 1, 2}));
  const float p = config.dropout ? config.dropout_prob : 0.f;
  dropout_pos = register_module("dropout_pos", std::make_shared<Dropout>(p));
  dropout_cos = register_module("dropout_cos", std::make_shared<Dropout>(p));
  dropout_sin = register_module("dropout_sin", std::make_shared<Dropout>(p));
  dropout_wid = register_module("dropout_wid", std::make_shared<Dropout>(p));
}

GraspOutput EncoderDecoderNet::forward(const Tensor& x) {
  GRASP_CHECK(x.dim() == 4 && x.size(1) == config.input_channels, type_name(), ": input should be [N, ",
              config.input_channels, ", H, W], got ", x.shape());
  // bn1..bn5 end in their ReLU (BatchNorm2d::relu)
  Tensor h = (*bn1)((*conv1)(x));  // [N, cs, H, W]
  h = (*bn2)((*conv2)(h));         // [N, 2cs, H/2, W/2]
  h = (*bn3)((*conv3)(h));         // [N, 4cs, H/4, W/4]
  h = middle(h);
  h = (*bn4)((*conv4)(h));  // [N, 2cs, H/2+1, W/2+1]
  h = (*bn5)((*conv5)(h));  // [N, cs, H+1, W+1]
  h = (*conv6)(h);                    // [N, cs, H+1, W+1]
  // Each head: its own dropout, then a 2x2 conv. In training the four run as one 4-channel
  // dropout_conv2d with a mask per channel (the same values and generator draws as four heads):
  // h is read through the masks' bits, never copied, and once instead of four times.
  // The four convs are alike by construction (2x2, stride 1, with bias); their dropouts must agree.
  Dropout* drops[] = {dropout_pos.get(), dropout_cos.get(), dropout_sin.get(), dropout_wid.get()};
  Conv2d* convs[] = {pos_output.get(), cos_output.get(), sin_output.get(), width_output.get()};
  const bool fused = std::all_of(std::begin(drops), std::end(drops), [&](const Dropout* d) {
    return d->is_training() && d->p > 0.f && d->p == drops[0]->p;
  });
  Tensor heads[4];
  if (fused) {
    std::vector<Tensor> ws, bs;
    for (Conv2d* c : convs) ws.push_back(c->weight), bs.push_back(c->bias);
    const kernels::ConvProfileTag tag(pos_output->weight.data());  // `grasp bench --layers`: the heads' row
    const Tensor y = ag::dropout_conv2d(h, drops[0]->p, true, generator(), ag::concat(ws, 0), ag::concat(bs, 0),
                                        {pos_output->config.stride, pos_output->config.padding}, 4);  // [N, 4, H, W]
    for (int i = 0; i < 4; ++i) heads[i] = ag::slice(y, 1, i, i + 1);
  } else {
    for (int i = 0; i < 4; ++i) heads[i] = (*convs[i])((*drops[i])(h));
  }
  GraspOutput out;
  out.pos = heads[0];  // [N, 1, H, W]
  out.cos = heads[1];
  out.sin = heads[2];
  out.width = heads[3];
  if (bounded_heads_) {
    out.pos = ag::sigmoid(out.pos);
    out.cos = ag::tanh(out.cos);
    out.sin = ag::tanh(out.sin);
  }
  return out;
}

}  // namespace grasp::nn
