// Loader: batch layout, per-epoch seeded order, prefetch determinism, error propagation.
#include "data/loader.h"

#include <gtest/gtest.h>

#include <memory>
#include <set>

#include "common/check.h"
#include "data/cornell.h"
#include "data/jacquard.h"
#include "data/split.h"
#include "fixture_dataset.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::data;

namespace {

std::vector<Batch> run_epoch(Loader& loader, uint64_t epoch) {
  std::vector<Batch> out;
  loader.start_epoch(epoch);
  for (Batch b; loader.next(b);) out.push_back(std::move(b));
  return out;
}

std::vector<size_t> all_indices(const Dataset& ds) {
  std::vector<size_t> v(ds.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = i;
  return v;
}

}  // namespace

TEST(Loader, BatchesAreContiguousNCHWBuffersOfTheSamples) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  LoaderOptions o;
  o.batch_size = 4;
  o.augment = AugmentOptions::reference();
  o.seed = 11;
  Loader loader(ds, {3, 9, 27, 30, 31, 50}, o);
  EXPECT_EQ(loader.batches_per_epoch(), 2u);
  const auto batches = run_epoch(loader, 2);
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[0].n, 4u);
  EXPECT_EQ(batches[1].n, 2u);
  EXPECT_EQ(batches[0].input_shape(), (std::vector<int64_t>{4, 4, 224, 224}));
  EXPECT_EQ(batches[0].target_shape(), (std::vector<int64_t>{4, 4, 224, 224}));
  ASSERT_EQ(batches[0].input.size(), 4u * 4 * 224 * 224);
  // Sample k of the batch is make_sample with the transform of (seed, epoch, index).
  const Batch& b = batches[1];
  for (size_t k = 0; k < b.n; ++k) {
    const SampleTransform t = draw_transform(o.augment, sample_seed(11, 2, b.indices[k]));
    EXPECT_EQ(b.transforms[k], t);
    const Sample s = make_sample(ds, b.indices[k], t);
    EXPECT_EQ(b.ids[k], ds.id(b.indices[k]));
    EXPECT_TRUE(std::equal(s.input.begin(), s.input.end(), b.input.begin() + k * s.input.size()));
    EXPECT_TRUE(std::equal(s.target.begin(), s.target.end(), b.target.begin() + k * s.target.size()));
  }
}

TEST(Loader, EpochOrdersAreSeededPermutations) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const CornellDataset ds(root);
  const Split split = make_split(ds.ids(), "seq:0.8");
  LoaderOptions o;
  Loader a(ds, split.train, o), b(ds, split.train, o);
  EXPECT_EQ(a.epoch_order(0), b.epoch_order(0));
  EXPECT_NE(a.epoch_order(0), a.epoch_order(1));
  auto order = a.epoch_order(3);
  std::sort(order.begin(), order.end());
  EXPECT_EQ(order, split.train);
  o.seed = 124;
  EXPECT_NE(Loader(ds, split.train, o).epoch_order(0), a.epoch_order(0));
  o.shuffle = false;
  EXPECT_EQ(Loader(ds, split.train, o).epoch_order(5), split.train);
}

TEST(Loader, PrefetchingGivesTheSameBatchesAsSerialLoading) {
  grasp::testing::Scratch tmp("prefetch");
  grasp::testing::write_cornell_fixture(tmp.path(), 10);
  const CornellDataset ds(tmp.path());
  LoaderOptions o;
  o.batch_size = 3;
  o.augment = AugmentOptions::reference();
  o.augment.flip = true;
  o.augment.rotate_deg = 10;
  Loader fast(ds, all_indices(ds), o);
  o.prefetch = false;
  Loader slow(ds, all_indices(ds), o);
  for (uint64_t epoch : {0, 1}) {
    const auto a = run_epoch(fast, epoch);
    const auto b = run_epoch(slow, epoch);
    ASSERT_EQ(a.size(), 4u);
    ASSERT_EQ(a.size(), b.size());
    std::set<size_t> seen;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].indices, b[i].indices);
      EXPECT_EQ(a[i].input, b[i].input);
      EXPECT_EQ(a[i].target, b[i].target);
      seen.insert(a[i].indices.begin(), a[i].indices.end());
    }
    EXPECT_EQ(seen.size(), 10u);
  }
  // Same epoch again: identical, including the augmentation.
  EXPECT_EQ(run_epoch(fast, 1)[2].input, run_epoch(slow, 1)[2].input);
  // Abandoning an epoch half way is fine.
  fast.start_epoch(4);
  Batch first;
  ASSERT_TRUE(fast.next(first));
  fast.start_epoch(5);
  EXPECT_EQ(run_epoch(fast, 5).size(), 4u);
}

TEST(Loader, DropLastAndKeepSamples) {
  grasp::testing::Scratch tmp("droplast");
  grasp::testing::write_cornell_fixture(tmp.path(), 5);
  const CornellDataset ds(tmp.path());
  LoaderOptions o;
  o.batch_size = 2;
  o.drop_last = true;
  o.keep_samples = true;
  o.sample.channels = InputChannels::kDepth;
  Loader loader(ds, all_indices(ds), o);
  const auto batches = run_epoch(loader, 0);
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[0].channels, 1);
  EXPECT_EQ(batches[0].input.size(), 2u * 224 * 224);
  ASSERT_EQ(batches[0].samples.size(), 2u);
  EXPECT_EQ(batches[0].samples[1].id, batches[0].ids[1]);
  EXPECT_FALSE(batches[0].samples[1].gt.empty());
}

TEST(Loader, WorkerErrorsReachTheCallerWithTheFileName) {
  grasp::testing::Scratch tmp("worker_error");
  grasp::testing::write_cornell_fixture(tmp.path(), 4);
  const auto bad = tmp.path() / "02/pcd0103d.tiff";
  std::filesystem::resize_file(bad, 100);
  const CornellDataset ds(tmp.path());
  LoaderOptions o;
  o.batch_size = 1;
  o.shuffle = false;
  Loader loader(ds, all_indices(ds), o);
  loader.start_epoch(0);
  Batch b;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(loader.next(b));
  try {
    loader.next(b);
    FAIL() << "expected grasp::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
  }
  EXPECT_FALSE(loader.next(b));
}

TEST(Loader, ServesJacquardToo) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  const JacquardDataset ds(root);
  LoaderOptions o;
  o.batch_size = 4;
  o.augment = AugmentOptions::reference();
  Loader loader(ds, all_indices(ds), o);
  const auto batches = run_epoch(loader, 0);
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[1].input_shape(), (std::vector<int64_t>{4, 4, 224, 224}));
}

TEST(Loader, RejectsBadOptions) {
  grasp::testing::Scratch tmp("badopts");
  grasp::testing::write_cornell_fixture(tmp.path(), 2);
  const CornellDataset ds(tmp.path());
  LoaderOptions o;
  o.batch_size = 0;
  EXPECT_THROW(Loader(ds, {0, 1}, o), Error);
  EXPECT_THROW(Loader(ds, {0, 7}, LoaderOptions{}), Error);
  EXPECT_THROW(Loader(ds, {}, LoaderOptions{}), Error);
  Loader l(ds, {0}, LoaderOptions{});
  Batch b;
  EXPECT_THROW(l.next(b), Error);  // before start_epoch
}

TEST(Loader, ShardsOfEveryBatchConcatenateToTheWholeBatch) {
  grasp::testing::Scratch tmp("shards");
  grasp::testing::write_cornell_fixture(tmp.path(), 11);
  const CornellDataset ds(tmp.path());
  LoaderOptions o;
  o.batch_size = 5;  // 10 images (the 11th is left out until the end): two batches of 5
  o.augment = AugmentOptions::reference();
  o.augment.flip = true;
  o.augment.rotate_deg = 10;
  std::vector<size_t> ten = all_indices(ds);
  ten.pop_back();
  Loader whole(ds, ten, o);
  std::vector<std::unique_ptr<Loader>> shards;
  for (size_t k = 0; k < 3; ++k) {
    LoaderOptions so = o;
    so.shard = k;
    so.shards = 3;
    shards.push_back(std::make_unique<Loader>(ds, ten, so));
  }
  for (uint64_t epoch : {0, 3}) {
    const auto all = run_epoch(whole, epoch);
    ASSERT_EQ(all.size(), 2u);
    std::vector<std::vector<Batch>> parts;
    for (auto& l : shards) parts.push_back(run_epoch(*l, epoch));
    for (size_t b = 0; b < all.size(); ++b) {
      std::vector<size_t> indices;
      std::vector<float> input, target;
      size_t offset = 0;
      for (size_t k = 0; k < 3; ++k) {
        const Batch& p = parts[k][b];
        EXPECT_EQ(p.global_n, 5u);
        EXPECT_EQ(p.global_offset, offset) << "shard " << k;
        EXPECT_EQ(p.n, k == 0 ? 1u : 2u) << "positions [floor(5k/3), floor(5(k+1)/3)): 1, 2 and 2 samples";
        offset += p.n;
        indices.insert(indices.end(), p.indices.begin(), p.indices.end());
        input.insert(input.end(), p.input.begin(), p.input.end());
        target.insert(target.end(), p.target.begin(), p.target.end());
      }
      EXPECT_EQ(indices, all[b].indices);
      EXPECT_EQ(input, all[b].input);  // the same augmentation: drawn per sample index, not per shard
      EXPECT_EQ(target, all[b].target);
    }
  }
  // 11 images in batches of 5 end with a batch of 1: three shards cannot share it.
  LoaderOptions so = o;
  so.shard = 0;
  so.shards = 3;
  Loader short_last(ds, all_indices(ds), so);
  short_last.start_epoch(0);
  Batch b;
  ASSERT_TRUE(short_last.next(b));
  ASSERT_TRUE(short_last.next(b));
  try {
    short_last.next(b);
    ADD_FAILURE() << "a batch of 1 image for 3 shards was served";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("too few for 3 shards"), std::string::npos) << e.what();
  }
  so.shard = 3;
  EXPECT_THROW(Loader(ds, all_indices(ds), so), Error);
}
