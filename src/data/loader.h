// Batching loader: per-epoch seeded shuffling and augmentation, batches as contiguous float
// buffers, the next batch prepared on a worker thread (results independent of timing).
#pragma once
#include <cstdint>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "data/augment.h"
#include "data/dataset.h"
#include "data/sample.h"

namespace grasp::data {

struct LoaderOptions {
  size_t batch_size = 8;
  bool shuffle = true;      // new order every epoch, a function of (seed, epoch)
  bool drop_last = false;   // drop a final batch smaller than batch_size
  uint64_t seed = 123;
  AugmentOptions augment;   // none by default; AugmentOptions::reference() for training
  SampleOptions sample;
  bool prefetch = true;     // build batch k + 1 on a worker thread while batch k is used
  bool keep_samples = false;  // also return the Sample structs (GT rectangles, RGB) in Batch::samples
  // Data-parallel training: this loader builds only shard `shard` of `shards` of every batch, the
  // samples at positions [len * shard / shards, len * (shard + 1) / shards) of the global batch (its
  // order, augmentation and size are those of the unsharded loader's; a shard must not be empty).
  size_t shard = 0, shards = 1;
};

// N samples stacked: input [N, C, H, W] and target [N, 4, H, W], row-major float32.
struct Batch {
  size_t n = 0;
  int channels = 0, height = 0, width = 0;
  std::vector<float> input;   // [N, C, H, W]
  std::vector<float> target;  // [N, 4, H, W]
  std::vector<size_t> indices;  // dataset index of each sample
  std::vector<std::string> ids;
  std::vector<SampleTransform> transforms;
  std::vector<Sample> samples;  // only with LoaderOptions::keep_samples
  uint64_t epoch = 0;
  size_t batch_index = 0;  // position within the epoch
  size_t global_n = 0;       // samples in the whole (unsharded) batch; n when not sharded
  size_t global_offset = 0;  // position of this batch's first sample in the whole batch

  std::vector<int64_t> input_shape() const { return {int64_t(n), channels, height, width}; }
  std::vector<int64_t> target_shape() const { return {int64_t(n), 4, height, width}; }
};

// Builds one batch from `indices` (dataset indices), drawing each sample's transform from
// sample_seed(options.seed, epoch, index) when augmentation is on.
Batch make_batch(const Dataset& dataset, const std::vector<size_t>& indices, uint64_t epoch,
                 const LoaderOptions& options);

class Loader {
 public:
  // `indices`: the dataset images this loader serves (e.g. Split::train). The dataset must
  // outlive the loader.
  Loader(const Dataset& dataset, std::vector<size_t> indices, LoaderOptions options = {});
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  size_t size() const { return indices_.size(); }
  size_t batches_per_epoch() const;
  const LoaderOptions& options() const { return options_; }

  // The order of dataset indices in `epoch` (a seeded shuffle of `indices`, or as given).
  std::vector<size_t> epoch_order(uint64_t epoch) const;

  // Starts `epoch` (drops any batch still being prepared for the previous one).
  void start_epoch(uint64_t epoch);
  // The next batch of the current epoch; false when the epoch is exhausted. Rethrows any error
  // raised while preparing the batch (e.g. a corrupt image, named with its file).
  bool next(Batch& batch);

 private:
  Batch build(size_t batch_index) const;
  void launch(size_t batch_index);

  const Dataset& dataset_;
  std::vector<size_t> indices_;
  LoaderOptions options_;
  uint64_t epoch_ = 0;
  std::vector<size_t> order_;
  size_t next_batch_ = 0;
  bool started_ = false;
  std::future<Batch> pending_;
  size_t pending_index_ = 0;
};

}  // namespace grasp::data
