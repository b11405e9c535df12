// Matrix multiplication on Eigen's GEMM.
#include <Eigen/Core>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MapC = Eigen::Map<const RowMat>;
using Map = Eigen::Map<RowMat>;
}  // namespace

Tensor matmul(const Tensor& a, const Tensor& b) {
  GRASP_CHECK(a.dim() == 2 && b.dim() == 2, "matmul: expected 2-d operands, got ", a.shape(), " and ", b.shape());
  const int64_t m = a.size(0), k = a.size(1), n = b.size(1);
  GRASP_CHECK(b.size(0) == k, "matmul: inner dimensions differ: ", a.shape(), " x ", b.shape());
  Tensor out = Tensor::empty({m, n});
  Map(out.data(), m, n).noalias() = MapC(a.data(), m, k) * MapC(b.data(), k, n);
  if (tracing()) note_op("matmul", out, {a, b});
  if (!needs_grad({a, b})) return out;
  const bool ga = a.requires_grad(), gb = b.requires_grad();
  return record("matmul", out, {a, b}, {a.detach(), b.detach()}, [ga, gb, m, k, n](Node& node, const Tensor& g) -> std::vector<Tensor> {
    Tensor gA, gB;
    if (ga) {
      gA = Tensor::empty({m, k});
      Map(gA.data(), m, k).noalias() = MapC(g.data(), m, n) * MapC(node.saved[1].data(), k, n).transpose();
    }
    if (gb) {
      gB = Tensor::empty({k, n});
      Map(gB.data(), k, n).noalias() = MapC(node.saved[0].data(), m, k).transpose() * MapC(g.data(), m, n);
    }
    return {gA, gB};
  });
}

}  // namespace grasp::ag
