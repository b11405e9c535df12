// Elementwise ops: broadcasting binary arithmetic and unary functions, each backward beside its forward.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "autograd/kernels/fixed_order_sum.h"
#include "autograd/grad_mode.h"
#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {

constexpr int64_t kParallelMin = 1 << 15;  // elements below which a loop stays single-threaded

// Strides of `shape` laid out inside the `out` dimensions (right-aligned), 0 where broadcast.
std::vector<int64_t> broadcast_strides(const Shape& shape, const Shape& out) {
  std::vector<int64_t> strides(out.size(), 0);
  int64_t stride = 1;
  for (int64_t i = static_cast<int64_t>(shape.size()) - 1, j = static_cast<int64_t>(out.size()) - 1; i >= 0; --i, --j) {
    strides[j] = shape[i] == 1 ? 0 : stride;
    stride *= shape[i];
  }
  return strides;
}

// o[idx] = f(a[idx_a], b[idx_b]) over the broadcast index space `out`.
template <typename F>
void broadcast_apply(const Shape& out, const Tensor& a, const Tensor& b, float* o, F f) {
  const float* pa = a.data();
  const float* pb = b.data();
  const int64_t n = numel_of(out);
  if (a.shape() == out && b.shape() == out) {
#pragma omp parallel for if (n > kParallelMin) schedule(static)
    for (int64_t i = 0; i < n; ++i) o[i] = f(pa[i], pb[i]);
    return;
  }
  if (b.numel() == 1 && a.shape() == out) {
    const float vb = pb[0];
#pragma omp parallel for if (n > kParallelMin) schedule(static)
    for (int64_t i = 0; i < n; ++i) o[i] = f(pa[i], vb);
    return;
  }
  if (out.empty()) {
    o[0] = f(pa[0], pb[0]);
    return;
  }
  const auto sa = broadcast_strides(a.shape(), out);
  const auto sb = broadcast_strides(b.shape(), out);
  const int64_t d = static_cast<int64_t>(out.size());
  const int64_t inner = out.back();
  const int64_t rows = n / std::max<int64_t>(inner, 1);
  const int64_t ia = sa.back(), ib = sb.back();
#pragma omp parallel for if (n > kParallelMin) schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    int64_t rem = r, offa = 0, offb = 0;
    for (int64_t k = d - 2; k >= 0; --k) {
      const int64_t idx = rem % out[k];
      rem /= out[k];
      offa += idx * sa[k];
      offb += idx * sb[k];
    }
    float* orow = o + r * inner;
    for (int64_t i = 0; i < inner; ++i) orow[i] = f(pa[offa + i * ia], pb[offb + i * ib]);
  }
}

template <typename F>
Tensor binary_forward(const char* op, const Tensor& a, const Tensor& b, F f) {
  const Shape out_shape = broadcast_shape(a.shape(), b.shape(), op);
  Tensor out = Tensor::empty(out_shape);
  broadcast_apply(out_shape, a, b, out.data(), f);
  if (tracing()) note_op(op, out, {a, b});
  return out;
}

// What a unary op's backward reads: its input x, or only its output y (then x can be freed as soon
// as the forward pass has no other use for it; relu after a conv or BN keeps one tensor instead of two).
enum class Keeps { Input, Output };

// y = f(x) elementwise; backward g * df(v), v = x or y as `keeps` says. With in_place, y takes
// x's storage (the caller has checked that nothing else reads it; keeps must be Output).
template <Keeps keeps, typename F, typename DF>
Tensor unary(const char* op, const Tensor& x, F f, DF df, OpAttrs attrs = {}, bool in_place = false) {
  Tensor y = in_place && keeps == Keeps::Output ? x.detach() : Tensor::empty(x.shape());
  const float* px = x.data();
  float* py = y.data();
  const int64_t n = x.numel();
  if constexpr (std::is_invocable_v<F, const float*, float*, int64_t>) {  // f(in, out, count) on blocks
    constexpr int64_t kBlock = 4096;
#pragma omp parallel for if (n > kParallelMin) schedule(static)
    for (int64_t i0 = 0; i0 < n; i0 += kBlock) f(px + i0, py + i0, std::min(kBlock, n - i0));
  } else {
#pragma omp parallel for if (n > kParallelMin) schedule(static)
    for (int64_t i = 0; i < n; ++i) py[i] = f(px[i]);
  }
  if (tracing()) note_op(op, y, {x}, std::move(attrs));
  if (!needs_grad({x})) return y;
  const Tensor kept = keeps == Keeps::Input ? x.detach() : y.detach();
  return record(op, y, {x}, {kept}, [df](Node& node, const Tensor& g) -> std::vector<Tensor> {
    const Tensor& v = node.saved[0];
    Tensor gx = Tensor::empty(v.shape());
    const float *pv = v.data(), *pg = g.data();
    float* pgx = gx.data();
    const int64_t m = v.numel();
#pragma omp parallel for if (m > kParallelMin) schedule(static)
    for (int64_t i = 0; i < m; ++i) pgx[i] = pg[i] * df(pv[i]);
    return {gx};
  });
}

}  // namespace

Shape broadcast_shape(const Shape& a, const Shape& b, const char* op) {
  const size_t d = std::max(a.size(), b.size());
  Shape out(d);
  for (size_t i = 0; i < d; ++i) {
    const int64_t da = i < d - a.size() ? 1 : a[i - (d - a.size())];
    const int64_t db = i < d - b.size() ? 1 : b[i - (d - b.size())];
    GRASP_CHECK(da == db || da == 1 || db == 1, op, ": shapes ", a, " and ", b, " cannot be broadcast together");
    out[i] = da == 1 ? db : da;
  }
  return out;
}

Tensor sum_to_shape(const Tensor& g, const Shape& shape) {
  if (g.shape() == shape) return g;
  Tensor out = Tensor::zeros(shape);
  const int64_t n = g.numel();
  const float* pg = g.data();
  if (out.numel() == 1) {
    const double s = kernels::fixed_order_sum(n, [pg](int64_t i) { return static_cast<double>(pg[i]); });
    out.data()[0] = static_cast<float>(s);
    return out;
  }
  const Shape& gs = g.shape();
  GRASP_CHECK(shape.size() <= gs.size(), "sum_to_shape: cannot reduce ", gs, " to ", shape);
  const auto st = broadcast_strides(shape, gs);
  std::vector<double> acc(static_cast<size_t>(out.numel()), 0.0);
  const int64_t d = static_cast<int64_t>(gs.size());
  const int64_t inner = gs.back();
  const int64_t rows = n / std::max<int64_t>(inner, 1);
  const int64_t it = st.back();
  for (int64_t r = 0; r < rows; ++r) {
    int64_t rem = r, off = 0;
    for (int64_t k = d - 2; k >= 0; --k) {
      off += (rem % gs[k]) * st[k];
      rem /= gs[k];
    }
    const float* grow = pg + r * inner;
    if (it == 0) {
      double s = 0;
      for (int64_t i = 0; i < inner; ++i) s += grow[i];
      acc[off] += s;
    } else {
      for (int64_t i = 0; i < inner; ++i) acc[off + i * it] += grow[i];
    }
  }
  float* po = out.data();
  for (size_t i = 0; i < acc.size(); ++i) po[i] = static_cast<float>(acc[i]);
  return out;
}

Tensor add(const Tensor& a, const Tensor& b) {
  Tensor out = binary_forward("add", a, b, [](float x, float y) { return x + y; });
  const Shape sa = a.shape(), sb = b.shape();
  return record("add", out, {a, b}, {}, [sa, sb](Node&, const Tensor& g) -> std::vector<Tensor> {
    return {sum_to_shape(g, sa), sum_to_shape(g, sb)};
  });
}

Tensor sub(const Tensor& a, const Tensor& b) {
  Tensor out = binary_forward("sub", a, b, [](float x, float y) { return x - y; });
  const Shape sa = a.shape(), sb = b.shape();
  return record("sub", out, {a, b}, {}, [sa, sb](Node&, const Tensor& g) -> std::vector<Tensor> {
    return {sum_to_shape(g, sa), neg(sum_to_shape(g, sb))};
  });
}

Tensor mul(const Tensor& a, const Tensor& b) {
  Tensor out = binary_forward("mul", a, b, [](float x, float y) { return x * y; });
  if (!needs_grad({a, b})) return out;
  const bool ga = a.requires_grad(), gb = b.requires_grad();
  return record("mul", out, {a, b}, {a.detach(), b.detach()}, [ga, gb](Node& node, const Tensor& g) -> std::vector<Tensor> {
    const Tensor& as = node.saved[0];
    const Tensor& bs = node.saved[1];
    return {ga ? sum_to_shape(mul(g, bs), as.shape()) : Tensor(), gb ? sum_to_shape(mul(g, as), bs.shape()) : Tensor()};
  });
}

Tensor div(const Tensor& a, const Tensor& b) {
  Tensor out = binary_forward("div", a, b, [](float x, float y) { return x / y; });
  if (!needs_grad({a, b})) return out;
  const bool ga = a.requires_grad(), gb = b.requires_grad();
  return record("div", out, {a, b}, {a.detach(), b.detach()}, [ga, gb](Node& node, const Tensor& g) -> std::vector<Tensor> {
    const Tensor& as = node.saved[0];
    const Tensor& bs = node.saved[1];
    Tensor gA, gB;
    if (ga) gA = sum_to_shape(div(g, bs), as.shape());
    if (gb) gB = sum_to_shape(neg(div(mul(g, as), mul(bs, bs))), bs.shape());
    return {gA, gB};
  });
}

Tensor add(const Tensor& a, float b) { return add(a, Tensor::scalar(b)); }
Tensor mul(const Tensor& a, float b) { return mul(a, Tensor::scalar(b)); }

Tensor neg(const Tensor& x) {
  return unary<Keeps::Output>("neg", x, [](float v) { return -v; }, [](float) { return -1.f; });
}
Tensor exp(const Tensor& x) {
  return unary<Keeps::Output>("exp", x, [](float v) { return std::exp(v); }, [](float y) { return y; });
}
Tensor log(const Tensor& x) {
  return unary<Keeps::Input>("log", x, [](float v) { return std::log(v); }, [](float v) { return 1.f / v; });
}
Tensor pow(const Tensor& x, float p) {
  return unary<Keeps::Input>("pow", x, [p](float v) { return std::pow(v, p); },
                             [p](float v) { return p * std::pow(v, p - 1.f); },
                             OpAttrs{{"exponent", static_cast<double>(p)}});
}
Tensor sqrt(const Tensor& x) {
  return unary<Keeps::Output>("sqrt", x, [](float v) { return std::sqrt(v); }, [](float y) { return 0.5f / y; });
}
// relu'(x) = [x > 0] = [y > 0] (0 at x = 0, as PyTorch's threshold_backward on the output).
namespace {
Tensor relu_of(const Tensor& x, bool in_place) {
  return unary<Keeps::Output>("relu", x, [](float v) { return v > 0.f ? v : 0.f; },
                              [](float y) { return y > 0.f ? 1.f : 0.f; }, {}, in_place);
}
}  // namespace
Tensor relu(const Tensor& x) { return relu_of(x, false); }
Tensor relu(Tensor&& x) {
  // Sole handle on a storage nobody saved (an op that keeps its output holds a second reference).
  const bool unseen = x.defined() && x.impl_ptr().use_count() == 1 && x.impl()->storage.use_count() == 1 &&
                      !(x.requires_grad() && !x.grad_fn()) && !tracing();
  return relu_of(x, unseen);
}
Tensor sigmoid(const Tensor& x) {
  return unary<Keeps::Output>("sigmoid", x, [](float v) { return 1.f / (1.f + std::exp(-v)); },
                              [](float y) { return y * (1.f - y); });
}
Tensor tanh(const Tensor& x) {
  // Eigen's vectorised tanh (a rational approximation within a few float ulps; std::tanh is a
  // scalar libm call, 15 ns a value: 3 ms for one 8 x 224 x 224 head).
  auto f = [](const float* in, float* out, int64_t count) {
    Eigen::Map<Eigen::ArrayXf>(out, count) = Eigen::Map<const Eigen::ArrayXf>(in, count).tanh();
  };
  return unary<Keeps::Output>("tanh", x, f, [](float y) { return 1.f - y * y; });
}

}  // namespace grasp::ag
