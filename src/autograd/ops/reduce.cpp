// Reductions: sum and mean over all elements or over axes (double accumulation).
#include <algorithm>
#include <optional>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {

std::vector<int64_t> normalize_axes(const std::vector<int64_t>& axes, int64_t dim, const char* op) {
  std::vector<int64_t> out;
  for (int64_t a : axes) {
    const int64_t n = a < 0 ? a + dim : a;
    GRASP_CHECK(n >= 0 && n < dim, op, ": axis ", a, " out of range for a ", dim, "-d tensor");
    GRASP_CHECK(std::find(out.begin(), out.end(), n) == out.end(), op, ": axis ", a, " given twice");
    out.push_back(n);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Sum over `axes` with keepdim shape; scale multiplies the result (1/count for mean).
Tensor reduce_axes(const char* op, const Tensor& x, const std::vector<int64_t>& axes_in, bool keepdim, bool is_mean) {
  const auto axes = normalize_axes(axes_in, x.dim(), op);
  std::optional<TracePause> pause;  // the detach and reshape below are this op's inside
  if (tracing()) pause.emplace();
  Shape kept = x.shape();
  int64_t count = 1;
  for (int64_t a : axes) {
    count *= kept[a];
    kept[a] = 1;
  }
  Tensor out = sum_to_shape(x.detach(), kept);  // double accumulation inside
  if (out.impl()->storage == x.impl()->storage) out = out.clone();
  const float scale = is_mean ? 1.f / static_cast<float>(std::max<int64_t>(count, 1)) : 1.f;
  if (is_mean) {
    float* p = out.data();
    for (int64_t i = 0; i < out.numel(); ++i) p[i] *= scale;
  }
  Shape final_shape;
  for (int64_t i = 0; i < x.dim(); ++i)
    if (keepdim || std::find(axes.begin(), axes.end(), i) == axes.end()) final_shape.push_back(kept[i]);
  out = out.reshape(final_shape);
  pause.reset();
  if (tracing()) note_op(op, out, {x}, {{"axes", axes}, {"keepdim", int64_t{keepdim}}});
  const Shape in_shape = x.shape();
  return record(op, out, {x}, {}, [in_shape, kept, scale](Node&, const Tensor& g) -> std::vector<Tensor> {
    // Broadcast g (kept shape) back to the input shape, times scale.
    const Tensor gk = mul(g.detach().reshape(kept), scale);
    return {add(Tensor::zeros(in_shape), gk)};
  });
}

}  // namespace

Tensor sum(const Tensor& x) {
  std::vector<int64_t> all(x.dim());
  for (int64_t i = 0; i < x.dim(); ++i) all[i] = i;
  return reduce_axes("sum", x, all, false, false);
}

Tensor mean(const Tensor& x) {
  std::vector<int64_t> all(x.dim());
  for (int64_t i = 0; i < x.dim(); ++i) all[i] = i;
  return reduce_axes("mean", x, all, false, true);
}

Tensor sum(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim) {
  return reduce_axes("sum", x, axes, keepdim, false);
}

Tensor mean(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim) {
  return reduce_axes("mean", x, axes, keepdim, true);
}

}  // namespace grasp::ag
