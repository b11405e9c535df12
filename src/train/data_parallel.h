// One training spread over the ranks of a ProcessGroup: each rank computes its shard of every
// global batch, its loss being its share of the global batch's (train/objective.h), so the summed
// gradients are the global batch's; they are summed in buckets; rank 0's weights and buffers are
// every rank's.
#pragma once
#include <vector>

#include "autograd/data_parallel.h"
#include "data/loader.h"
#include "nn/module.h"
#include "train/process_group.h"

namespace grasp::train {

class DataParallel {
 public:
  // params: the trainable parameters (their gradients are summed); sync_batchnorm: batch norm
  // over the global batch (train.sync_batchnorm). Alone (one rank) every call is a no-op.
  DataParallel(ProcessGroup& group, nn::Module& model, nn::NamedTensors params, bool sync_batchnorm);

  bool active() const { return group_.distributed(); }
  bool writer() const { return group_.rank() == 0; }  // rank 0 alone writes the run directory
  int rank() const { return group_.rank(); }
  int ranks() const { return group_.size(); }

  // Rank 0's parameters and buffers on every rank (after initialisation or a resume).
  void broadcast_state();
  // Before a step's forward: this rank's place in the global batch (dropout masks) and, as
  // PyTorch DDP does, rank 0's buffers (batch-norm running statistics, EMA codebooks).
  void begin_step(const data::Batch& batch);
  // Elementwise sums over the ranks, in place (e.g. loss denominators, the shares of loss terms).
  void sum(std::vector<double>& values) { group_.sum(values.data(), values.size()); }
  void sum(double& total, std::vector<double>& terms);
  // Every parameter gradient summed over the ranks.
  void reduce_gradients();
  bool any(bool local) { return group_.any(local); }
  bool from_writer(bool value);  // rank 0's value on every rank (e.g. its validation's verdict)
  double take_collective_seconds() { return group_.take_collective_seconds(); }

  // Gradients travel in buckets of at most this many floats (16 MiB): one bucket for GI-NNet.
  static constexpr size_t kBucketFloats = size_t{4} << 20;

 private:
  ProcessGroup& group_;
  nn::Module& model_;
  nn::NamedTensors params_, buffers_;
  ag::DataParallelScope scope_;
  std::vector<float> bucket_;
};

}  // namespace grasp::train
