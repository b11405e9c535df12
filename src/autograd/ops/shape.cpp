// Shape ops: permute, concat and slice along an axis (reshape lives on Tensor).
#include <algorithm>
#include <cstring>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
int64_t norm_axis(int64_t axis, int64_t dim, const char* op) {
  const int64_t a = axis < 0 ? axis + dim : axis;
  GRASP_CHECK(a >= 0 && a < dim, op, ": axis ", axis, " out of range for a ", dim, "-d tensor");
  return a;
}

// out[a][c][b] = x[a][b][c] for x [A, B, C], in 32 x 32 tiles (both sides stay in cache lines).
void batched_transpose(const float* px, float* po, int64_t A, int64_t B, int64_t C) {
  constexpr int64_t T = 32;
  const int64_t tb = (B + T - 1) / T, tc = (C + T - 1) / T;
#pragma omp parallel for collapse(2) if (A * B * C > (1 << 15)) schedule(static)
  for (int64_t a = 0; a < A; ++a)
    for (int64_t t = 0; t < tb * tc; ++t) {
      const int64_t b0 = (t / tc) * T, c0 = (t % tc) * T;
      const int64_t b1 = std::min(B, b0 + T), c1 = std::min(C, c0 + T);
      const float* xa = px + a * B * C;
      float* oa = po + a * B * C;
      for (int64_t c = c0; c < c1; ++c)
        for (int64_t b = b0; b < b1; ++b) oa[c * B + b] = xa[b * C + c];
    }
}

// Copies x into out, permuting axes: out dim i = x dim order[i]. Axes that stay neighbours are
// merged first; what is left is a copy, a (batched) transpose of two groups, or the general loop.
Tensor permute_copy(const Tensor& x, const std::vector<int64_t>& order) {
  const Shape& s = x.shape();
  const int64_t d = x.dim();
  Shape os(d);
  for (int64_t i = 0; i < d; ++i) os[i] = s[order[i]];
  Tensor out = Tensor::empty(os);
  const float* px = x.data();
  float* po = out.data();
  const int64_t n = x.numel();
  // Runs of order that are consecutive input axes: each run is one merged axis.
  std::vector<std::pair<int64_t, int64_t>> runs;  // [first input axis, last input axis] in output order
  for (int64_t i = 0; i < d; ++i) {
    if (!runs.empty() && runs.back().second + 1 == order[i]) runs.back().second = order[i];
    else runs.push_back({order[i], order[i]});
  }
  auto extent = [&s](std::pair<int64_t, int64_t> r) {
    int64_t e = 1;
    for (int64_t i = r.first; i <= r.second; ++i) e *= s[i];
    return e;
  };
  if (runs.size() == 1) {
    std::copy(px, px + n, po);
    return out;
  }
  if (runs.size() == 2 && runs[1].first == 0) {  // [B, C] -> [C, B]
    batched_transpose(px, po, 1, extent(runs[1]), extent(runs[0]));
    return out;
  }
  if (runs.size() == 3 && runs[0].first == 0 && runs[2].second + 1 == runs[1].first) {  // [A, B, C] -> [A, C, B]
    batched_transpose(px, po, extent(runs[0]), extent(runs[2]), extent(runs[1]));
    return out;
  }
  std::vector<int64_t> xs(d);
  int64_t st = 1;
  for (int64_t i = d - 1; i >= 0; --i) {
    xs[i] = st;
    st *= s[i];
  }
  std::vector<int64_t> idx(d, 0);
  for (int64_t k = 0; k < n; ++k) {
    int64_t off = 0;
    for (int64_t i = 0; i < d; ++i) off += idx[i] * xs[order[i]];
    po[k] = px[off];
    for (int64_t i = d - 1; i >= 0; --i) {
      if (++idx[i] < os[i]) break;
      idx[i] = 0;
    }
  }
  return out;
}
}  // namespace

Tensor permute(const Tensor& x, const std::vector<int64_t>& order) {
  const int64_t d = x.dim();
  GRASP_CHECK(static_cast<int64_t>(order.size()) == d, "permute: order ", order, " does not match shape ", x.shape());
  std::vector<int64_t> inverse(d, -1);
  for (int64_t i = 0; i < d; ++i) {
    const int64_t a = norm_axis(order[i], d, "permute");
    GRASP_CHECK(inverse[a] < 0, "permute: axis ", a, " repeated in ", order);
    inverse[a] = i;
  }
  std::vector<int64_t> ord(d);
  for (int64_t i = 0; i < d; ++i) ord[i] = norm_axis(order[i], d, "permute");
  Tensor out = permute_copy(x, ord);
  if (tracing()) note_op("permute", out, {x}, {{"order", ord}});
  return record("permute", out, {x}, {}, [inverse](Node&, const Tensor& g) -> std::vector<Tensor> {
    return {permute_copy(g, inverse)};
  });
}

Tensor concat(const std::vector<Tensor>& xs, int64_t axis) {
  GRASP_CHECK(!xs.empty(), "concat: no tensors given");
  const int64_t d = xs[0].dim();
  const int64_t a = norm_axis(axis, d, "concat");
  Shape os = xs[0].shape();
  os[a] = 0;
  std::vector<int64_t> sizes;
  for (const auto& t : xs) {
    GRASP_CHECK(t.dim() == d, "concat: tensor of shape ", t.shape(), " does not match ", xs[0].shape());
    for (int64_t i = 0; i < d; ++i)
      GRASP_CHECK(i == a || t.shape()[i] == xs[0].shape()[i], "concat: along axis ", a, ", shape ", t.shape(),
                  " does not match ", xs[0].shape());
    os[a] += t.shape()[a];
    sizes.push_back(t.shape()[a]);
  }
  int64_t outer = 1, inner = 1;
  for (int64_t i = 0; i < a; ++i) outer *= os[i];
  for (int64_t i = a + 1; i < d; ++i) inner *= os[i];
  Tensor out = Tensor::empty(os);
  float* po = out.data();
  const int64_t row = os[a] * inner;
  int64_t offset = 0;
  for (const auto& t : xs) {
    const int64_t chunk = t.shape()[a] * inner;
    const float* pt = t.data();
#pragma omp parallel for if (outer * chunk > (1 << 16)) schedule(static)
    for (int64_t o = 0; o < outer; ++o) std::memcpy(po + o * row + offset, pt + o * chunk, sizeof(float) * chunk);
    offset += chunk;
  }
  if (tracing()) note_op("concat", out, xs, {{"axis", a}});
  return record("concat", out, xs, {}, [a, sizes](Node&, const Tensor& g) -> std::vector<Tensor> {
    std::vector<Tensor> grads;
    int64_t start = 0;
    for (int64_t s : sizes) {
      grads.push_back(slice(g, a, start, start + s));
      start += s;
    }
    return grads;
  });
}

Tensor concat_add_relu(const std::vector<Tensor>& parts, const Tensor& residual, bool relu_parts) {
  // Traced as the ops it stands for: the ONNX export writes (Relu,) Concat, Add and Relu.
  if (tracing()) {
    std::vector<Tensor> ps = parts;
    if (relu_parts)
      for (Tensor& p : ps) p = relu(p);
    return relu(add(concat(ps, 1), residual));
  }
  GRASP_CHECK(residual.dim() == 4, "concat_add_relu: residual should be [N, C, H, W], got ", residual.shape());
  GRASP_CHECK(!parts.empty(), "concat_add_relu: no parts given");
  const int64_t n = residual.size(0), c = residual.size(1), hw = residual.size(2) * residual.size(3);
  std::vector<int64_t> first{0};  // channel where each part starts
  for (const Tensor& t : parts) {
    GRASP_CHECK(t.dim() == 4 && t.size(0) == n && t.size(2) == residual.size(2) && t.size(3) == residual.size(3),
                "concat_add_relu: part of shape ", t.shape(), " does not match the residual ", residual.shape());
    first.push_back(first.back() + t.size(1));
  }
  GRASP_CHECK(first.back() == c, "concat_add_relu: parts have ", first.back(), " channels, the residual ",
              residual.shape(), " has ", c);
  const int64_t k = static_cast<int64_t>(parts.size());
  Tensor y = Tensor::empty(residual.shape());
  const float* pr = residual.data();
  float* py = y.data();
#pragma omp parallel for collapse(2) schedule(static)
  for (int64_t i = 0; i < n; ++i)
    for (int64_t j = 0; j < k; ++j) {
      const int64_t cj = first[static_cast<size_t>(j + 1)] - first[static_cast<size_t>(j)];
      const float* a = parts[static_cast<size_t>(j)].data() + i * cj * hw;
      const int64_t at = (i * c + first[static_cast<size_t>(j)]) * hw;
      for (int64_t e = 0; e < cj * hw; ++e) {
        const float p = relu_parts ? (a[e] > 0.f ? a[e] : 0.f) : a[e];
        const float v = p + pr[at + e];
        py[at + e] = v > 0.f ? v : 0.f;  // as relu(add(...)): NaN -> 0
      }
    }
  std::vector<Tensor> inputs = parts;
  inputs.push_back(residual);
  std::vector<Tensor> saved{y.detach()};
  if (relu_parts)
    for (const Tensor& t : parts) saved.push_back(t.detach());  // where the parts' ReLUs pass
  return record("concat_add_relu", y, inputs, std::move(saved), [n, c, hw, k, first, relu_parts](Node& node, const Tensor& g) {
    // The ReLU's gradient (g * [y > 0], as relu's backward) goes to the residual whole and to each
    // part as its channels (times [part > 0] through the part's ReLU): one pass over g and y.
    const float* pg = g.data();
    const float* pyv = node.saved[0].data();
    std::vector<Tensor> grads;
    for (int64_t j = 0; j < k; ++j)
      grads.push_back(Tensor::empty({n, first[static_cast<size_t>(j + 1)] - first[static_cast<size_t>(j)],
                                     node.saved[0].size(2), node.saved[0].size(3)}));
    Tensor gr = Tensor::empty(node.saved[0].shape());
    float* pgr = gr.data();
#pragma omp parallel for collapse(2) schedule(static)
    for (int64_t i = 0; i < n; ++i)
      for (int64_t j = 0; j < k; ++j) {
        const int64_t cj = first[static_cast<size_t>(j + 1)] - first[static_cast<size_t>(j)];
        float* d = grads[static_cast<size_t>(j)].data() + i * cj * hw;
        const int64_t at = (i * c + first[static_cast<size_t>(j)]) * hw;
        const float* part = relu_parts ? node.saved[static_cast<size_t>(j + 1)].data() + i * cj * hw : nullptr;
        for (int64_t e = 0; e < cj * hw; ++e) {
          const float v = pg[at + e] * (pyv[at + e] > 0.f ? 1.f : 0.f);
          d[e] = relu_parts ? v * (part[e] > 0.f ? 1.f : 0.f) : v;
          pgr[at + e] = v;
        }
      }
    grads.push_back(gr);
    return grads;
  });
}

Tensor slice(const Tensor& x, int64_t axis, int64_t start, int64_t end) {
  const int64_t d = x.dim();
  const int64_t a = norm_axis(axis, d, "slice");
  const int64_t n = x.shape()[a];
  GRASP_CHECK(0 <= start && start <= end && end <= n, "slice: range [", start, ", ", end, ") out of bounds for axis ",
              a, " of shape ", x.shape());
  Shape os = x.shape();
  os[a] = end - start;
  int64_t outer = 1, inner = 1;
  for (int64_t i = 0; i < a; ++i) outer *= os[i];
  for (int64_t i = a + 1; i < d; ++i) inner *= os[i];
  Tensor out = Tensor::empty(os);
  const float* px = x.data();
  float* po = out.data();
  const int64_t chunk = (end - start) * inner;
  for (int64_t o = 0; o < outer; ++o) std::memcpy(po + o * chunk, px + (o * n + start) * inner, sizeof(float) * chunk);
  const Shape in_shape = x.shape();
  if (tracing()) note_op("slice", out, {x}, {{"axis", a}, {"start", start}, {"end", end}});
  return record("slice", out, {x}, {}, [in_shape, a, start, end, outer, inner, n](Node&, const Tensor& g) -> std::vector<Tensor> {
    Tensor gx = Tensor::zeros(in_shape);
    const int64_t ch = (end - start) * inner;
    const float* pg = g.data();
    float* pgx = gx.data();
    for (int64_t o = 0; o < outer; ++o) std::memcpy(pgx + (o * n + start) * inner, pg + o * ch, sizeof(float) * ch);
    return {gx};
  });
}

}  // namespace grasp::ag
