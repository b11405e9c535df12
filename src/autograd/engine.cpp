// The reverse-mode engine: graph recording, iterative backward with dependency counts, grad mode.
#include <algorithm>
#include <chrono>
#include <unordered_map>
#include <vector>

#include "autograd/grad_mode.h"
#include "autograd/node.h"
#include "autograd/profile.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
thread_local bool grad_mode_enabled = true;

// The sink node of a leaf that requires grad: adds the incoming gradient into leaf.grad.
std::shared_ptr<Node> accumulator_of(const Tensor& leaf) {
  TensorImpl* impl = leaf.impl();
  if (auto existing = impl->grad_accumulator.lock()) return existing;
  auto node = std::make_shared<Node>();
  node->name = "AccumulateGrad";
  node->leaf = leaf.impl_ptr();
  node->output_shape = leaf.shape();
  impl->grad_accumulator = node;
  return node;
}

// d[k] += s[k], k < n, OpenMP-parallel for long runs.
void add_into(float* d, const float* s, int64_t n) {
  constexpr int64_t kParallelMin = 1 << 15;
#pragma omp parallel for if (n > kParallelMin) schedule(static)
  for (int64_t k = 0; k < n; ++k) d[k] += s[k];
}

void accumulate_into_leaf(Node& node, const Tensor& g) {
  auto impl = node.leaf.lock();
  if (!impl) return;  // the leaf is gone: nothing to accumulate into
  if (!impl->grad.defined()) {
    impl->grad = g.clone();
    return;
  }
  add_into(impl->grad.data(), g.data(), g.numel());
}
// The gradients a node's consumers delivered, summed once: one pass over k inputs instead of k - 1
// pairwise adds that each read and rewrite the running sum (GI-NNet's inception input has five
// consumers). In delivery order, so the same bits as the pairwise sums. The first buffer is written
// when nothing else holds it (a backward that returned its incoming gradient, as add's does, shares
// it: then the sum goes to a new tensor).
Tensor sum_of_gradients(std::vector<Tensor>& gs) {
  if (gs.empty()) return Tensor();
  if (gs.size() == 1) return std::move(gs[0]);
  const Tensor& first = gs[0];
  const bool reuse = first.impl_ptr().use_count() == 1 && first.impl()->storage.use_count() == 1;
  Tensor out = reuse ? first : Tensor::empty(first.shape());
  std::vector<const float*> src;
  for (const Tensor& g : gs) src.push_back(g.data());
  float* d = out.data();
  const int64_t n = out.numel(), k = static_cast<int64_t>(src.size());
  constexpr int64_t kBlock = 2048, kParallelMin = 1 << 15;  // a block of the sum stays in L1 across the inputs
#pragma omp parallel for if (n > kParallelMin) schedule(static)
  for (int64_t b0 = 0; b0 < n; b0 += kBlock) {
    const int64_t b1 = std::min(n, b0 + kBlock);
    const float *s0 = src[0], *s1 = src[1];
    for (int64_t i = b0; i < b1; ++i) d[i] = s0[i] + s1[i];
    for (int64_t j = 2; j < k; ++j) {
      const float* sj = src[static_cast<size_t>(j)];
      for (int64_t i = b0; i < b1; ++i) d[i] += sj[i];
    }
  }
  return out;
}
}  // namespace

bool GradMode::is_enabled() { return grad_mode_enabled; }
void GradMode::set_enabled(bool enabled) { grad_mode_enabled = enabled; }

bool needs_grad(const std::vector<Tensor>& inputs) {
  if (!GradMode::is_enabled()) return false;
  for (const auto& t : inputs)
    if (t.defined() && t.requires_grad()) return true;
  return false;
}

Tensor record(const char* name, Tensor out, const std::vector<Tensor>& inputs, std::vector<Tensor> saved,
              BackwardFn backward) {
  // Forward ops only: backward functions that call ops run with grad mode off.
  if (detail::op_profiling() && GradMode::is_enabled()) detail::note_forward(name);
  if (!needs_grad(inputs)) return out;
  auto node = std::make_shared<Node>();
  node->name = name;
  node->saved = std::move(saved);
  node->backward = std::move(backward);
  node->output_shape = out.shape();
  node->next.reserve(inputs.size());
  for (const auto& t : inputs) {
    if (!t.defined() || !t.requires_grad()) node->next.push_back(nullptr);
    else if (t.grad_fn()) node->next.push_back(t.grad_fn());
    else node->next.push_back(accumulator_of(t));
  }
  out.impl()->requires_grad = true;
  out.impl()->grad_fn = std::move(node);
  return out;
}

void Node::release() {
  saved.clear();
  backward = nullptr;
  released = true;
}

Node::~Node() {
  // Unlink the chain iteratively: any node (or saved tensor's producer) that only we hold is
  // emptied here, so its destructor has nothing left to recurse into.
  std::vector<std::shared_ptr<Node>> stack;
  auto steal = [&stack](Node& n) {
    for (auto& e : n.next)
      if (e) stack.push_back(std::move(e));
    n.next.clear();
    for (auto& t : n.saved)
      if (t.defined() && t.impl_ptr().use_count() == 1 && t.impl()->grad_fn) stack.push_back(std::move(t.impl()->grad_fn));
    n.saved.clear();
    n.backward = nullptr;
  };
  steal(*this);
  while (!stack.empty()) {
    std::shared_ptr<Node> n = std::move(stack.back());
    stack.pop_back();
    if (n && n.use_count() == 1) steal(*n);
  }
}

void Tensor::backward(Tensor grad_output, bool retain_graph) const {
  GRASP_CHECK(defined(), "backward: called on an undefined tensor");
  GRASP_CHECK(requires_grad(), "backward: tensor of shape ", shape(),
              " does not require grad (no parameter or input with requires_grad reaches it)");
  if (!grad_output.defined()) {
    GRASP_CHECK(numel() == 1, "backward: grad_output can be omitted only for one-element outputs, got shape ", shape());
    grad_output = Tensor::ones(shape());
  }
  GRASP_CHECK(grad_output.shape() == shape(), "backward: grad_output shape ", grad_output.shape(),
              " does not match output shape ", shape());
  NoGradGuard no_grad;

  std::shared_ptr<Node> root = grad_fn() ? grad_fn() : accumulator_of(*this);
  // 1. Dependency counts: how many edges point at each node (explicit stack, no recursion).
  std::unordered_map<Node*, int> deps;
  std::vector<Node*> stack{root.get()};
  deps[root.get()] = 0;
  while (!stack.empty()) {
    Node* n = stack.back();
    stack.pop_back();
    GRASP_CHECK(!n->released, "backward: trying to backward through the graph a second time (node '", n->name,
                "' was freed); call backward(grad, /*retain_graph=*/true) the first time");
    for (const auto& e : n->next) {
      if (!e) continue;
      auto [it, inserted] = deps.try_emplace(e.get(), 0);
      ++it->second;
      if (inserted) stack.push_back(e.get());
    }
  }
  // 2. Run nodes whose consumers have all delivered their gradient; sum at fan-in (once all have
  // arrived, or when kMaxPending wait: a bound on the gradients kept alive for one node).
  constexpr size_t kMaxPending = 8;
  std::unordered_map<Node*, std::vector<Tensor>> pending;
  pending[root.get()].push_back(grad_output);
  std::vector<Node*> ready{root.get()};
  while (!ready.empty()) {
    Node* n = ready.back();
    ready.pop_back();
    Tensor g;
    if (auto it = pending.find(n); it != pending.end()) {
      g = sum_of_gradients(it->second);
      pending.erase(it);
    }
    if (n->is_accumulator()) {
      if (g.defined()) accumulate_into_leaf(*n, g);
      continue;
    }
    std::vector<Tensor> input_grads;
    if (g.defined()) {
      const bool timed = detail::op_profiling();
      const auto t0 = timed ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
      input_grads = n->backward(*n, g);
      if (timed) detail::note_backward(n->name.c_str(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      GRASP_CHECK(input_grads.size() == n->next.size(), "backward of '", n->name, "' returned ", input_grads.size(),
                  " gradients for ", n->next.size(), " inputs");
    }
    for (size_t i = 0; i < n->next.size(); ++i) {
      Node* child = n->next[i].get();
      if (!child) continue;
      if (i < input_grads.size() && input_grads[i].defined()) {
        const Tensor& gi = input_grads[i];
        GRASP_CHECK(gi.shape() == child->output_shape, "backward of '", n->name, "': gradient for input ", i,
                    " has shape ", gi.shape(), ", expected ", child->output_shape);
        std::vector<Tensor>& gs = pending[child];
        gs.push_back(gi);
        if (gs.size() == kMaxPending) {
          Tensor sum = sum_of_gradients(gs);
          gs.assign(1, std::move(sum));
        }
      }
      if (--deps[child] == 0) ready.push_back(child);
    }
    if (!retain_graph) n->release();
  }
}

}  // namespace grasp::ag
