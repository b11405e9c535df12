// Differentiable ops of the engine, grouped by family (one source file per family in ops/).
#pragma once
#include <cstdint>
#include <random>
#include <vector>

#include "autograd/tensor.h"

namespace grasp::ag {

// ---- elementwise.cpp: binary ops broadcast like NumPy/PyTorch (trailing dimensions aligned;
// per-channel operands are [1, C, 1, 1] against [N, C, H, W]); unary ops.
Tensor add(const Tensor& a, const Tensor& b);
Tensor sub(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor div(const Tensor& a, const Tensor& b);
Tensor add(const Tensor& a, float b);
Tensor mul(const Tensor& a, float b);
Tensor neg(const Tensor& x);
Tensor exp(const Tensor& x);
Tensor log(const Tensor& x);
Tensor pow(const Tensor& x, float exponent);
Tensor sqrt(const Tensor& x);
Tensor relu(const Tensor& x);
// The same, in x's storage when nothing else can see it (x is the only handle on its storage, not a
// leaf that requires grad, no trace running): one activation buffer less at every conv/BN + ReLU.
Tensor relu(Tensor&& x);
Tensor sigmoid(const Tensor& x);
Tensor tanh(const Tensor& x);
// Broadcast result shape of a and b; throws naming both shapes when incompatible.
Shape broadcast_shape(const Shape& a, const Shape& b, const char* op);
// Sums g over the broadcast dimensions so that it has `shape` (no graph).
Tensor sum_to_shape(const Tensor& g, const Shape& shape);

inline Tensor operator+(const Tensor& a, const Tensor& b) { return add(a, b); }
inline Tensor operator-(const Tensor& a, const Tensor& b) { return sub(a, b); }
inline Tensor operator*(const Tensor& a, const Tensor& b) { return mul(a, b); }
inline Tensor operator/(const Tensor& a, const Tensor& b) { return div(a, b); }
inline Tensor operator-(const Tensor& x) { return neg(x); }
inline Tensor operator*(const Tensor& a, float b) { return mul(a, b); }
inline Tensor operator+(const Tensor& a, float b) { return add(a, b); }

// ---- reduce.cpp
Tensor sum(const Tensor& x);  // all elements -> []
Tensor mean(const Tensor& x);
Tensor sum(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim = false);
Tensor mean(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim = false);

// ---- shape.cpp (reshape is Tensor::reshape)
Tensor permute(const Tensor& x, const std::vector<int64_t>& order);
Tensor concat(const std::vector<Tensor>& xs, int64_t axis);
Tensor slice(const Tensor& x, int64_t axis, int64_t start, int64_t end);  // [start, end)
// relu(concat(parts, 1) + residual) in one pass and one op (GI-NNet's inception output), with
// relu_parts relu(concat(relu(parts), 1) + residual): parts [N, C_i, H, W] with sum C_i = C of
// residual [N, C, H, W]. The same values and gradients as the separate ops, which a trace records
// instead (the ONNX export writes them).
Tensor concat_add_relu(const std::vector<Tensor>& parts, const Tensor& residual, bool relu_parts = false);

// ---- linalg.cpp
Tensor matmul(const Tensor& a, const Tensor& b);  // [M, K] x [K, N] -> [M, N]

// ---- conv.cpp: x [N, C_in, H, W]; conv2d weight [C_out, C_in, kH, kW];
// conv_transpose2d weight [C_in, C_out, kH, kW] (PyTorch layout); bias [C_out] or undefined.
struct Conv2dOptions {
  int stride = 1;
  int padding = 0;
};
struct ConvTranspose2dOptions {
  int stride = 1;
  int padding = 0;
  int output_padding = 0;
};
Tensor conv2d(const Tensor& x, const Tensor& weight, const Tensor& bias, Conv2dOptions options = {});
Tensor conv_transpose2d(const Tensor& x, const Tensor& weight, const Tensor& bias, ConvTranspose2dOptions options = {});
// conv2d(dropout(x, p, training, gen), weight, bias): the same values, gradients and generator
// draws as the two ops in sequence, but the dropped-out copy of x is never stored (the direct
// kernels read x through the keep mask's bits; other algorithms regenerate the copy from the mask
// seed in backward). With mask_groups G (dividing C_out), output channel group i sees its own
// dropout of x, drawn from gen in group order: several heads on one feature map (GI-NNet's four)
// run as one convolution, equal to concatenating G calls with weight and bias sliced per group.
Tensor dropout_conv2d(const Tensor& x, float p, bool training, std::mt19937_64& gen, const Tensor& weight,
                      const Tensor& bias, Conv2dOptions options = {}, int mask_groups = 1);

// ---- pool.cpp: x [N, C, H, W]; padding is -inf, as PyTorch.
Tensor max_pool2d(const Tensor& x, int kernel, int stride, int padding);

// ---- norm.cpp: batch norm over [N, C, H, W] with per-channel weight/bias [C].
// Training: batch statistics (biased variance for normalising), and the running statistics are
// updated in place with momentum and the unbiased variance (as PyTorch). Eval: running statistics.
struct BatchNormOptions {
  bool training = true;
  float momentum = 0.1f;
  float eps = 1e-5f;
  bool relu = false;  // y = max(0, BN(x)) in the same pass; the ReLU's backward folds into BN's
};
Tensor batch_norm2d(const Tensor& x, const Tensor& weight, const Tensor& bias, Tensor running_mean,
                    Tensor running_var, BatchNormOptions options = {});

// ---- dropout.cpp: inverted dropout (kept values scaled by 1/(1-p)); identity when not training.
Tensor dropout(const Tensor& x, float p, bool training, std::mt19937_64& gen);

// ---- loss.cpp: mean reductions -> []. With a weight (a constant of pred's shape), the weighted
// mean sum(w * loss) / sum(w); undefined weight = the plain mean.
Tensor smooth_l1_loss(const Tensor& pred, const Tensor& target, float beta = 1.f, const Tensor& weight = Tensor());
Tensor mse_loss(const Tensor& pred, const Tensor& target, const Tensor& weight = Tensor());

// ---- quantize.cpp: vector quantisation helpers.
// Index of the nearest codebook row (squared L2, ties -> lowest index) for each row of z.
// z [M, D], codebook [K, D] -> M indices. Not differentiable.
std::vector<int64_t> nearest_codes(const Tensor& z, const Tensor& codebook);
// rows [K, D] gathered at idx -> [M, D]; differentiable w.r.t. rows (scatter-add).
Tensor index_select_rows(const Tensor& rows, const std::vector<int64_t>& idx);
// The nearest codebook row of each row of z (nearest_codes then the gather): q [M, D], no gradient;
// the indices go to *indices when given.
Tensor quantize_rows(const Tensor& z, const Tensor& codebook, std::vector<int64_t>* indices = nullptr);
// Straight-through estimator: forward value q, gradient passed to x unchanged: x + detach(q - x).
Tensor straight_through(const Tensor& x, const Tensor& q);

}  // namespace grasp::ag
