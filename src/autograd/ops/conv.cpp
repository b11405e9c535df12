// conv2d and conv_transpose2d ops; both run on the shared kernels in kernels/conv.h.
#include "autograd/kernels/conv.h"

#include <memory>
#include <optional>
#include <vector>

#include "autograd/kernels/chunked_sum.h"
#include "autograd/node.h"
#include "autograd/ops/dropout_mask.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
void check_bias(const char* op, const Tensor& bias, int64_t channels) {
  if (!bias.defined()) return;
  GRASP_CHECK(bias.dim() == 1 && bias.size(0) == channels, op, ": bias ", bias.shape(), " should be [", channels, "]");
}

// Adds bias[c] to every pixel of channel c of y [N, C, H, W].
void add_channel_bias(float* y, const float* bias, int64_t n, int64_t c, int64_t hw) {
#pragma omp parallel for collapse(2) schedule(static)
  for (int64_t i = 0; i < n; ++i)
    for (int64_t ch = 0; ch < c; ++ch) {
      float* p = y + (i * c + ch) * hw;
      const float b = bias[ch];
      for (int64_t k = 0; k < hw; ++k) p[k] += b;
    }
}

// gb[c] = sum over n, h, w of g [N, C, H, W].
Tensor channel_sum(const Tensor& g) {
  const int64_t n = g.size(0), c = g.size(1), hw = g.size(2) * g.size(3);
  Tensor gb = Tensor::zeros({c});
  const float* pg = g.data();
#pragma omp parallel for schedule(static)
  for (int64_t ch = 0; ch < c; ++ch) {
    double s = 0;
    for (int64_t i = 0; i < n; ++i) s += kernels::chunked_sum(pg + (i * c + ch) * hw, hw);
    gb.data()[ch] = static_cast<float>(s);
  }
  return gb;
}

// Checks the operands of conv2d and returns its kernel geometry.
kernels::ConvGeom conv2d_geometry(const Tensor& x, const Tensor& weight, const Tensor& bias, Conv2dOptions o) {
  GRASP_CHECK(x.dim() == 4, "conv2d: input should be [N, C, H, W], got ", x.shape());
  GRASP_CHECK(weight.dim() == 4, "conv2d: weight should be [C_out, C_in, kH, kW], got ", weight.shape());
  GRASP_CHECK(x.size(1) == weight.size(1), "conv2d: input ", x.shape(), " has ", x.size(1), " channels, weight ",
              weight.shape(), " expects ", weight.size(1));
  GRASP_CHECK(o.stride >= 1 && o.padding >= 0, "conv2d: stride must be >= 1 and padding >= 0, got stride ", o.stride,
              ", padding ", o.padding);
  check_bias("conv2d", bias, weight.size(0));
  kernels::ConvGeom g;
  g.N = static_cast<int>(x.size(0));
  g.C_in = static_cast<int>(x.size(1));
  g.H = static_cast<int>(x.size(2));
  g.W = static_cast<int>(x.size(3));
  g.C_out = static_cast<int>(weight.size(0));
  g.kH = static_cast<int>(weight.size(2));
  g.kW = static_cast<int>(weight.size(3));
  g.stride_h = g.stride_w = o.stride;
  g.pad_h = g.pad_w = o.padding;
  GRASP_CHECK(g.H + 2 * g.pad_h >= g.kH && g.W + 2 * g.pad_w >= g.kW, "conv2d: kernel ", weight.shape(),
              " larger than the padded input ", x.shape(), " (padding ", o.padding, ")");
  return g;
}
}  // namespace

namespace {
// The keep masks of one dropout_conv2d call as kernels::InputDropout bit planes, one per mask group.
struct DropoutPlanes {
  std::vector<uint8_t> bytes;
  std::vector<const uint8_t*> planes;
  float scale = 1.f;
  DropoutPlanes(const std::vector<DropoutMask>& masks, int64_t numel) {
    const size_t per = kernels::dropout_plane_bytes(numel);
    bytes.assign(per * masks.size(), 0);
    for (size_t i = 0; i < masks.size(); ++i) {
      masks[i].write_bits(bytes.data() + i * per, numel);
      planes.push_back(bytes.data() + i * per);
    }
    scale = masks.front().scale;
  }
  kernels::InputDropout view() const { return {planes.data(), static_cast<int>(planes.size()), scale}; }
};

// conv2d of x, or, with masks (one per output channel group), of those dropouts of x, without
// storing a dropped-out copy. On the direct path the masks ride along as bit planes and x is read
// through them in all three passes; otherwise (one mask) the forward masks into a temporary and the
// backward masks the input gradient and re-masks x for the weight gradient. A caller's profile tag
// names the layer (heads whose weights were concatenated for this call), else the weight does.
Tensor conv2d_masked(const char* op, const Tensor& x, const Tensor& weight, const Tensor& bias, Conv2dOptions o,
                     const std::vector<DropoutMask>& masks) {
  const kernels::ConvGeom g = conv2d_geometry(x, weight, bias, o);
  const int64_t n = x.numel();
  std::shared_ptr<const DropoutPlanes> planes;  // G x numel / 8 bytes
  std::optional<DropoutMask> copy_mask;
  if (!masks.empty() && kernels::supports_input_dropout(g)) planes = std::make_shared<const DropoutPlanes>(masks, n);
  else if (!masks.empty()) copy_mask = masks.front();
  GRASP_CHECK(masks.size() <= 1 || planes, op, ": several mask groups need the direct path");
  const void* layer = kernels::conv_profile_tag() ? kernels::conv_profile_tag() : weight.data();
  Tensor y = Tensor::empty({g.N, g.C_out, g.H_out(), g.W_out()});
  {
    Tensor xd;  // [N, C_in, H, W] dropped-out copy, freed after the forward
    if (copy_mask) {
      xd = Tensor::empty(x.shape());
      copy_mask->apply(x.data(), xd.data(), n);
    }
    const kernels::ConvProfileTag tag(layer);
    const kernels::InputDropout d = planes ? planes->view() : kernels::InputDropout{};
    kernels::conv2d_forward(g, copy_mask ? xd.data() : x.data(), weight.data(), bias.defined() ? bias.data() : nullptr,
                            y.data(), planes ? &d : nullptr);
  }
  if (tracing())
    note_op(op, y, {x, weight, bias},
            {{"stride", int64_t{o.stride}}, {"padding", int64_t{o.padding}}, {"dropout", int64_t{!masks.empty()}}});
  if (!needs_grad({x, weight, bias})) return y;
  const bool gx = x.requires_grad(), gw = weight.requires_grad(), gb = bias.defined() && bias.requires_grad();
  return record(op, y, {x, weight, bias}, {x.detach(), weight.detach()},
                [g, gx, gw, gb, planes, copy_mask, n, layer](Node& node, const Tensor& gy) -> std::vector<Tensor> {
                  const Tensor& xs = node.saved[0];
                  const Tensor& ws = node.saved[1];
                  const kernels::ConvProfileTag tag(layer);
                  const kernels::InputDropout d = planes ? planes->view() : kernels::InputDropout{};
                  const kernels::InputDropout* through = planes ? &d : nullptr;
                  Tensor dx, dw, db;
                  if (gx) {
                    dx = Tensor::empty(xs.shape());
                    kernels::conv2d_backward_input(g, gy.data(), ws.data(), dx.data(), through);
                    if (copy_mask) copy_mask->apply(dx.data(), dx.data(), n);  // same mask and scale
                  }
                  if (gw || gb) {
                    Tensor xd = xs;
                    if (copy_mask) {
                      xd = Tensor::empty(xs.shape());
                      copy_mask->apply(xs.data(), xd.data(), n);
                    }
                    Tensor w_grad = Tensor::empty(ws.shape());
                    Tensor b_grad = Tensor::empty({g.C_out});
                    kernels::conv2d_backward_weight(g, xd.data(), gy.data(), w_grad.data(), b_grad.data(), through);
                    if (gw) dw = w_grad;
                    if (gb) db = b_grad;
                  }
                  return {dx, dw, db};
                });
}
}  // namespace

Tensor conv2d(const Tensor& x, const Tensor& weight, const Tensor& bias, Conv2dOptions o) {
  return conv2d_masked("conv2d", x, weight, bias, o, {});
}

Tensor dropout_conv2d(const Tensor& x, float p, bool training, std::mt19937_64& gen, const Tensor& weight,
                      const Tensor& bias, Conv2dOptions o, int mask_groups) {
  GRASP_CHECK(p >= 0.f && p < 1.f, "dropout_conv2d: probability must be in [0, 1), got ", p);
  const kernels::ConvGeom g = conv2d_geometry(x, weight, bias, o);  // check the operands before drawing
  GRASP_CHECK(mask_groups >= 1 && g.C_out % mask_groups == 0, "dropout_conv2d: ", mask_groups,
              " mask groups do not divide the ", g.C_out, " output channels of weight ", weight.shape());
  if (!training || p == 0.f) return conv2d(x, weight, bias, o);
  std::vector<DropoutMask> masks;
  for (int i = 0; i < mask_groups; ++i) masks.push_back(DropoutMask::draw(p, gen, x));  // group order
  if (mask_groups == 1 || kernels::supports_input_dropout(g)) return conv2d_masked("dropout_conv2d", x, weight, bias, o, masks);
  // Other algorithms: one dropped-out convolution per group, concatenated along the channels.
  const int64_t per = g.C_out / mask_groups;
  std::vector<Tensor> ys;
  for (int i = 0; i < mask_groups; ++i)
    ys.push_back(conv2d_masked("dropout_conv2d", x, slice(weight, 0, i * per, (i + 1) * per),
                               bias.defined() ? slice(bias, 0, i * per, (i + 1) * per) : Tensor(), o, {masks[i]}));
  return concat(ys, 1);
}

Tensor conv_transpose2d(const Tensor& x, const Tensor& weight, const Tensor& bias, ConvTranspose2dOptions o) {
  GRASP_CHECK(x.dim() == 4, "conv_transpose2d: input should be [N, C, H, W], got ", x.shape());
  GRASP_CHECK(weight.dim() == 4, "conv_transpose2d: weight should be [C_in, C_out, kH, kW], got ", weight.shape());
  GRASP_CHECK(x.size(1) == weight.size(0), "conv_transpose2d: input ", x.shape(), " has ", x.size(1),
              " channels, weight ", weight.shape(), " expects ", weight.size(0));
  GRASP_CHECK(o.stride >= 1 && o.padding >= 0 && o.output_padding >= 0 && o.output_padding < o.stride,
              "conv_transpose2d: need stride >= 1, padding >= 0 and 0 <= output_padding < stride, got stride ",
              o.stride, ", padding ", o.padding, ", output_padding ", o.output_padding);
  check_bias("conv_transpose2d", bias, weight.size(1));
  kernels::ConvGeom g;  // the conv whose input-gradient is this transposed conv
  g.N = static_cast<int>(x.size(0));
  g.C_out = static_cast<int>(x.size(1));
  g.C_in = static_cast<int>(weight.size(1));
  g.kH = static_cast<int>(weight.size(2));
  g.kW = static_cast<int>(weight.size(3));
  g.stride_h = g.stride_w = o.stride;
  g.pad_h = g.pad_w = o.padding;
  g.H = static_cast<int>((x.size(2) - 1) * o.stride - 2 * o.padding + g.kH + o.output_padding);
  g.W = static_cast<int>((x.size(3) - 1) * o.stride - 2 * o.padding + g.kW + o.output_padding);
  GRASP_CHECK(g.H > 0 && g.W > 0, "conv_transpose2d: output size ", g.H, "x", g.W, " is not positive for input ",
              x.shape(), " and weight ", weight.shape());
  GRASP_CHECK(g.H_out() == x.size(2) && g.W_out() == x.size(3), "conv_transpose2d: inconsistent geometry for input ",
              x.shape());
  Tensor y = Tensor::empty({g.N, g.C_in, g.H, g.W});
  {
    const kernels::ConvProfileTag tag(weight.data(), true);
    kernels::conv2d_backward_input(g, x.data(), weight.data(), y.data());
  }
  if (bias.defined()) add_channel_bias(y.data(), bias.data(), g.N, g.C_in, static_cast<int64_t>(g.H) * g.W);
  if (tracing())
    note_op("conv_transpose2d", y, {x, weight, bias},
            {{"stride", int64_t{o.stride}}, {"padding", int64_t{o.padding}}, {"output_padding", int64_t{o.output_padding}}});
  if (!needs_grad({x, weight, bias})) return y;
  const bool gx = x.requires_grad(), gw = weight.requires_grad(), gb = bias.defined() && bias.requires_grad();
  return record("conv_transpose2d", y, {x, weight, bias}, {x.detach(), weight.detach()},
                [g, gx, gw, gb](Node& node, const Tensor& gy) -> std::vector<Tensor> {
                  const Tensor& xs = node.saved[0];
                  const Tensor& ws = node.saved[1];
                  const kernels::ConvProfileTag tag(ws.data(), true);
                  Tensor dx, dw, db;
                  if (gx) dx = Tensor::empty(xs.shape());
                  if (gw) dw = Tensor::empty(ws.shape());
                  if (gx && gw)  // both read gy as the conv's input (FFT: its tiles transformed once)
                    kernels::conv2d_forward_and_backward_weight(g, gy.data(), ws.data(), dx.data(), xs.data(),
                                                                dw.data(), nullptr);
                  else if (gx)
                    kernels::conv2d_forward(g, gy.data(), ws.data(), nullptr, dx.data());
                  else if (gw)
                    kernels::conv2d_backward_weight(g, gy.data(), xs.data(), dw.data(), nullptr);
                  if (gb) db = channel_sum(gy);
                  return {dx, dw, db};
                });
}

}  // namespace grasp::ag
