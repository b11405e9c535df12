// Loader: deterministic epoch orders and augmentation draws, one-batch-ahead prefetching.
#include "data/loader.h"

#include <algorithm>

#include "common/check.h"
#include "data/rng.h"

namespace grasp::data {

Batch make_batch(const Dataset& dataset, const std::vector<size_t>& indices, uint64_t epoch,
                 const LoaderOptions& options) {
  GRASP_CHECK(!indices.empty(), "make_batch: expected at least one sample index, got none");
  Batch b;
  b.n = b.global_n = indices.size();
  b.epoch = epoch;
  b.channels = channel_count(options.sample.channels);
  b.height = b.width = options.sample.output_size;
  const size_t in_per = static_cast<size_t>(b.channels) * b.height * b.width;
  const size_t tg_per = static_cast<size_t>(4) * b.height * b.width;
  b.input.resize(b.n * in_per);
  b.target.resize(b.n * tg_per);
  const bool augment = options.augment.enabled();
  for (size_t k = 0; k < b.n; ++k) {
    const size_t index = indices[k];
    const SampleTransform t =
        augment ? draw_transform(options.augment, sample_seed(options.seed, epoch, index)) : SampleTransform{};
    Sample s = make_sample(dataset, index, t, options.sample);
    std::copy(s.input.begin(), s.input.end(), b.input.begin() + k * in_per);
    std::copy(s.target.begin(), s.target.end(), b.target.begin() + k * tg_per);
    b.indices.push_back(index);
    b.ids.push_back(s.id);
    b.transforms.push_back(t);
    if (options.keep_samples) b.samples.push_back(std::move(s));
  }
  return b;
}

Loader::Loader(const Dataset& dataset, std::vector<size_t> indices, LoaderOptions options)
    : dataset_(dataset), indices_(std::move(indices)), options_(std::move(options)) {
  GRASP_CHECK(options_.batch_size > 0, "loader: expected batch_size > 0, got ", options_.batch_size);
  GRASP_CHECK(options_.shards >= 1 && options_.shard < options_.shards, "loader: expected shard < shards, got shard ",
              options_.shard, " of ", options_.shards);
  GRASP_CHECK(!indices_.empty(), "loader: expected at least one image index, got none");
  for (size_t i : indices_)
    GRASP_CHECK(i < dataset_.size(), "loader: expected indices < ", dataset_.size(), " (", dataset_.name(),
                " images), got ", i);
  options_.augment.validate();
}

Loader::~Loader() {
  if (pending_.valid()) pending_.wait();
}

size_t Loader::batches_per_epoch() const {
  const size_t n = indices_.size(), b = options_.batch_size;
  return options_.drop_last ? n / b : (n + b - 1) / b;
}

std::vector<size_t> Loader::epoch_order(uint64_t epoch) const {
  std::vector<size_t> order = indices_;
  if (!options_.shuffle) return order;
  Rng rng(mix_seeds(options_.seed, epoch, 0x5EEDull));
  for (size_t i = order.size(); i-- > 1;) std::swap(order[i], order[rng.uniform_int(0, static_cast<int64_t>(i))]);
  return order;
}

Batch Loader::build(size_t batch_index) const {
  const size_t begin = batch_index * options_.batch_size;
  const size_t end = std::min(order_.size(), begin + options_.batch_size);
  const size_t len = end - begin, k = options_.shard, p = options_.shards;
  const size_t lo = begin + len * k / p, hi = begin + len * (k + 1) / p;
  GRASP_CHECK(hi > lo, "loader: batch ", batch_index, " has ", len, " images, too few for ", p, " shards");
  Batch b = make_batch(dataset_, {order_.begin() + static_cast<long>(lo), order_.begin() + static_cast<long>(hi)},
                       epoch_, options_);
  b.batch_index = batch_index;
  b.global_n = len;
  b.global_offset = lo - begin;
  return b;
}

void Loader::launch(size_t batch_index) {
  pending_index_ = batch_index;
  if (batch_index >= batches_per_epoch()) return;
  if (options_.prefetch) pending_ = std::async(std::launch::async, [this, batch_index] { return build(batch_index); });
}

void Loader::start_epoch(uint64_t epoch) {
  if (pending_.valid()) {
    pending_.wait();
    pending_ = {};
  }
  epoch_ = epoch;
  order_ = epoch_order(epoch);
  next_batch_ = 0;
  started_ = true;
  launch(0);
}

bool Loader::next(Batch& batch) {
  GRASP_CHECK(started_, "loader: expected start_epoch() before next()");
  if (next_batch_ >= batches_per_epoch()) return false;
  if (options_.prefetch) {
    GRASP_CHECK(pending_.valid() && pending_index_ == next_batch_, "loader: internal error, no batch in flight");
    std::future<Batch> ready = std::move(pending_);
    pending_ = {};
    try {
      batch = ready.get();
    } catch (...) {
      ++next_batch_;
      launch(next_batch_);
      throw;
    }
  } else {
    batch = build(next_batch_);
  }
  ++next_batch_;
  launch(next_batch_);
  return true;
}

}  // namespace grasp::data
