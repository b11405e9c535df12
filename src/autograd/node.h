// Node: one recorded differentiable op; owns its backward function, saved tensors and input edges.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "autograd/tensor.h"

namespace grasp::ag {

// Backward function: given the gradient of the node's output, returns one gradient per input
// (an undefined Tensor where an input needs none). Saved tensors live in node.saved, not in the
// closure, so that destruction of long graphs stays iterative.
using BackwardFn = std::function<std::vector<Tensor>(Node& node, const Tensor& grad_output)>;

struct Node {
  std::string name;                          // op name, for messages ("conv2d", "add", ...)
  std::vector<std::shared_ptr<Node>> next;   // per input: the node producing its gradient, or null
  std::vector<Tensor> saved;                 // tensors the backward needs
  BackwardFn backward;                       // empty after release()
  Shape output_shape;                        // shape of the gradient this node expects
  bool released = false;
  std::weak_ptr<TensorImpl> leaf;            // set only for gradient accumulators of leaves

  bool is_accumulator() const { return !leaf.expired() || name == "AccumulateGrad"; }
  void release();  // frees the saved tensors and the backward function
  ~Node();         // iterative: never recurses down a long chain
};

// Records `backward` for an op with output `out` and inputs `inputs`, if grad mode is on and any
// input requires grad; sets out's grad_fn and requires_grad. Returns out.
Tensor record(const char* name, Tensor out, const std::vector<Tensor>& inputs, std::vector<Tensor> saved,
              BackwardFn backward);

// True if an op over these inputs must record a node.
bool needs_grad(const std::vector<Tensor>& inputs);

}  // namespace grasp::ag
