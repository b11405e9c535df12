// Vector-quantisation helpers: nearest codebook row, differentiable row gather, straight-through.
#include <Eigen/Core>
#include <limits>
#include <memory>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {
using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
}

std::vector<int64_t> nearest_codes(const Tensor& z, const Tensor& codebook) {
  GRASP_CHECK(z.dim() == 2 && codebook.dim() == 2 && z.size(1) == codebook.size(1),
              "nearest_codes: expected z [M, D] and codebook [K, D], got ", z.shape(), " and ", codebook.shape());
  const int64_t m = z.size(0), k = codebook.size(0), d = z.size(1);
  Eigen::Map<const RowMat> Z(z.data(), m, d), E(codebook.data(), k, d);
  const Eigen::VectorXf e2 = E.rowwise().squaredNorm();
  std::vector<int64_t> idx(m);
  const int64_t block = 256;
#pragma omp parallel for schedule(dynamic)
  for (int64_t r0 = 0; r0 < m; r0 += block) {
    const int64_t rows = std::min(block, m - r0);
    // distance = |z|^2 + |e|^2 - 2 z.e ; |z|^2 is constant per row and does not change the argmin
    RowMat dots = Z.middleRows(r0, rows) * E.transpose();
    for (int64_t r = 0; r < rows; ++r) {
      float best = std::numeric_limits<float>::infinity();
      int64_t bi = 0;
      for (int64_t j = 0; j < k; ++j) {
        const float dist = e2[j] - 2.f * dots(r, j);
        if (dist < best) {
          best = dist;
          bi = j;
        }
      }
      idx[r0 + r] = bi;
    }
  }
  return idx;
}

Tensor index_select_rows(const Tensor& rows, const std::vector<int64_t>& idx) {
  GRASP_CHECK(rows.dim() == 2, "index_select_rows: expected rows [K, D], got ", rows.shape());
  const int64_t k = rows.size(0), d = rows.size(1), m = static_cast<int64_t>(idx.size());
  Tensor out = Tensor::empty({m, d});
  for (int64_t i = 0; i < m; ++i) {
    GRASP_CHECK(idx[i] >= 0 && idx[i] < k, "index_select_rows: index ", idx[i], " out of range [0, ", k, ")");
    std::copy(rows.data() + idx[i] * d, rows.data() + (idx[i] + 1) * d, out.data() + i * d);
  }
  auto shared_idx = std::make_shared<std::vector<int64_t>>(idx);
  return record("index_select_rows", out, {rows}, {}, [shared_idx, k, d](Node&, const Tensor& g) -> std::vector<Tensor> {
    Tensor gr = Tensor::zeros({k, d});
    for (size_t i = 0; i < shared_idx->size(); ++i) {
      const float* src = g.data() + i * d;
      float* dst = gr.data() + (*shared_idx)[i] * d;
      for (int64_t j = 0; j < d; ++j) dst[j] += src[j];
    }
    return {gr};
  });
}

Tensor quantize_rows(const Tensor& z, const Tensor& codebook, std::vector<int64_t>* indices) {
  std::vector<int64_t> idx = nearest_codes(z, codebook);
  Tensor q;
  {
    TracePause pause;  // one op for the trace: nearest row and gather
    q = index_select_rows(codebook, idx).detach();
  }
  if (tracing()) note_op("quantize_rows", q, {z, codebook});
  if (indices) *indices = std::move(idx);
  return q;
}

Tensor straight_through(const Tensor& x, const Tensor& q) { return add(x, sub(q, x).detach()); }

}  // namespace grasp::ag
