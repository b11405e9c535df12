// DataParallel: shards, weighted losses, bucketed gradient sums, rank 0's state.
#include "train/data_parallel.h"

#include <algorithm>
#include <cstring>

#include "common/check.h"

namespace grasp::train {

namespace {

ag::DataParallelContext context_for(ProcessGroup& group, bool sync_batchnorm) {
  ag::DataParallelContext c;
  if (group.distributed() && sync_batchnorm)
    c.sync_batch_norm = [&group](double* values, size_t n) { group.sum(values, n); };
  return c;
}

}  // namespace

DataParallel::DataParallel(ProcessGroup& group, nn::Module& model, nn::NamedTensors params, bool sync_batchnorm)
    : group_(group), model_(model), params_(std::move(params)), buffers_(model.named_buffers()),
      scope_(context_for(group, sync_batchnorm)) {}

void DataParallel::broadcast_state() {
  if (!active()) return;
  for (auto& [name, t] : model_.named_parameters()) group_.broadcast(t.data(), static_cast<size_t>(t.numel()));
  for (auto& [name, t] : buffers_) group_.broadcast(t.data(), static_cast<size_t>(t.numel()));
}

void DataParallel::begin_step(const data::Batch& batch) {
  if (!active()) return;
  scope_.set_batch_offset(static_cast<int64_t>(batch.global_offset));
  for (auto& [name, t] : buffers_) group_.broadcast(t.data(), static_cast<size_t>(t.numel()));
}

bool DataParallel::from_writer(bool value) {
  if (!active()) return value;
  double v = value ? 1.0 : 0.0;
  group_.broadcast(&v, 1);
  return v != 0;
}

void DataParallel::sum(double& total, std::vector<double>& terms) {
  if (!active()) return;
  std::vector<double> v(terms.size() + 1);
  v[0] = total;
  std::copy(terms.begin(), terms.end(), v.begin() + 1);
  group_.sum(v.data(), v.size());
  total = v[0];
  std::copy(v.begin() + 1, v.end(), terms.begin());
}

void DataParallel::reduce_gradients() {
  if (!active()) return;
  // Parameters in registration order, packed into buckets; a parameter without a gradient (unused
  // in this graph, as on every rank: the graphs are the same) is left out on every rank alike.
  std::vector<ag::Tensor> grads;
  for (const auto& [name, p] : params_)
    if (p.grad().defined()) grads.push_back(p.grad());
  size_t i = 0;
  while (i < grads.size()) {
    size_t j = i, floats = 0;
    while (j < grads.size() && (j == i || floats + static_cast<size_t>(grads[j].numel()) <= kBucketFloats))
      floats += static_cast<size_t>(grads[j++].numel());
    bucket_.resize(floats);
    size_t at = 0;
    for (size_t k = i; k < j; ++k) {
      const size_t n = static_cast<size_t>(grads[k].numel());
      std::memcpy(bucket_.data() + at, grads[k].data(), n * sizeof(float));
      at += n;
    }
    group_.sum(bucket_.data(), floats);
    at = 0;
    for (size_t k = i; k < j; ++k) {
      const size_t n = static_cast<size_t>(grads[k].numel());
      std::memcpy(grads[k].data(), bucket_.data() + at, n * sizeof(float));
      at += n;
    }
    i = j;
  }
}

}  // namespace grasp::train
