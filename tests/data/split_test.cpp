// Split specifications: sizes, disjointness, determinism, fold coverage, ids files, label fractions.
#include "data/split.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>

#include "common/check.h"
#include "data/rng.h"
#include "fixture_dataset.h"
#include "support/error_of.h"

using namespace grasp;
using namespace grasp::data;

namespace {

std::vector<std::string> make_ids(size_t n) {
  std::vector<std::string> ids;
  for (size_t i = 0; i < n; ++i) ids.push_back("pcd" + std::to_string(1000 + i));
  return ids;
}

void expect_partition(const Split& s, size_t n) {
  std::set<size_t> all(s.train.begin(), s.train.end());
  for (size_t i : s.test) EXPECT_TRUE(all.insert(i).second) << "index " << i << " in train and test";
  EXPECT_EQ(all.size(), n);
  EXPECT_TRUE(std::is_sorted(s.train.begin(), s.train.end()));
  EXPECT_TRUE(std::is_sorted(s.test.begin(), s.test.end()));
}

using grasp::testing::error_of;

}  // namespace

TEST(Split, NumpyPermutationMatchesLegacyNumpy) {
  // np.random.seed(0); np.random.permutation(10) and the same for seed 42.
  EXPECT_EQ(numpy_permutation(10, 0), (std::vector<size_t>{2, 8, 4, 9, 1, 6, 7, 3, 0, 5}));
  EXPECT_EQ(numpy_permutation(10, 42), (std::vector<size_t>{8, 1, 5, 0, 7, 2, 9, 4, 3, 6}));
}

TEST(Split, SequentialMatchesTheReferenceCounts) {
  const auto ids = make_ids(885);
  const Split s = make_split(ids, "seq:0.9");
  EXPECT_EQ(s.train.size(), 796u);  // floor(0.9 * 885)
  EXPECT_EQ(s.test.size(), 89u);    // the 89 test images of every GI-NNet table
  EXPECT_EQ(s.train.front(), 0u);
  EXPECT_EQ(s.test.front(), 796u);
  expect_partition(s, 885);
  EXPECT_EQ(make_split(ids, "seq:1").test.size(), 0u);
  EXPECT_EQ(make_split(ids, "seq:0").train.size(), 0u);
}

TEST(Split, ShuffleIsDeterministicDisjointAndSeedDependent) {
  const auto ids = make_ids(75);
  const Split a = make_split(ids, "shuffle:0.8:123");
  const Split b = make_split(ids, "shuffle:0.8:123");
  const Split c = make_split(ids, "shuffle:0.8:7");
  EXPECT_EQ(a.train, b.train);
  EXPECT_EQ(a.test, b.test);
  EXPECT_NE(a.test, c.test);
  EXPECT_EQ(a.train.size(), 60u);
  expect_partition(a, 75);
  // Membership is the reference's: the first floor(F n) of numpy's shuffle.
  const auto perm = numpy_permutation(75, 123);
  std::vector<size_t> want(perm.begin(), perm.begin() + 60);
  std::sort(want.begin(), want.end());
  EXPECT_EQ(a.train, want);
}

TEST(Split, FoldsCoverEveryImageExactlyOnce) {
  const auto ids = make_ids(75);
  for (const std::string suffix : {"", ":5"}) {
    std::vector<int> tested(75, 0);
    for (int k = 1; k <= 4; ++k) {
      const Split s = make_split(ids, "fold:" + std::to_string(k) + "/4" + suffix);
      expect_partition(s, 75);
      EXPECT_GE(s.test.size(), 18u);
      EXPECT_LE(s.test.size(), 19u);
      for (size_t i : s.test) ++tested[i];
    }
    for (int t : tested) EXPECT_EQ(t, 1);
  }
  const Split first = make_split(ids, "fold:1/5");
  EXPECT_EQ(first.test, (std::vector<size_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14}));
}

// fold:K/N:SEED, from its definition in split.h: take numpy's permutation of range(n) for SEED (pinned
// against numpy above) and cut it into N contiguous chunks at floor(j n / N), j = 0..N; chunk K
// (1-based) is the test side, the rest train. With n = 75 and N = 4 the cuts are 0, 18, 37, 56, 75:
// chunk sizes 18, 19, 19, 19 (the short chunk first, unlike numpy.array_split's 19, 19, 19, 18).
TEST(Split, SeededFoldIsTheKthContiguousChunkOfTheNumpyPermutation) {
  const size_t n = 75, folds = 4;
  const auto ids = make_ids(n);
  for (const uint32_t seed : {0u, 5u, 123u}) {
    const auto perm = numpy_permutation(n, seed);
    std::vector<int> tested(n, 0);
    for (size_t k = 1; k <= folds; ++k) {
      const size_t begin = (k - 1) * n / folds, end = k * n / folds;
      std::vector<size_t> want_test(perm.begin() + begin, perm.begin() + end), want_train;
      want_train.insert(want_train.end(), perm.begin(), perm.begin() + begin);
      want_train.insert(want_train.end(), perm.begin() + end, perm.end());
      std::sort(want_test.begin(), want_test.end());
      std::sort(want_train.begin(), want_train.end());
      const std::string spec = "fold:" + std::to_string(k) + "/" + std::to_string(folds) + ":" + std::to_string(seed);
      const Split s = make_split(ids, spec);
      EXPECT_EQ(s.test, want_test) << spec;
      EXPECT_EQ(s.train, want_train) << spec;
      EXPECT_EQ(s.test.size(), k == 1 ? 18u : 19u) << spec;
      for (size_t i : s.test) ++tested[i];
    }
    // The N test sides partition the ids: each id is tested in exactly one fold.
    EXPECT_EQ(std::count(tested.begin(), tested.end(), 1), std::ptrdiff_t(n)) << "seed " << seed;
  }
}

TEST(Split, AllUsesEveryImageOnBothSides) {
  const Split s = make_split(make_ids(10), "all");
  EXPECT_EQ(s.train.size(), 10u);
  EXPECT_EQ(s.test, s.train);
}

TEST(Split, IdsFileRoundTripsThroughWriteSplitFile) {
  grasp::testing::Scratch tmp("split");
  const auto ids = make_ids(40);
  const Split s = make_split(ids, "shuffle:0.75:3");
  const auto labelled = select_labelled(ids, s.train, "shuffle:0.25:9");
  const auto file = tmp.path() / "split.txt";
  write_split_file(file, ids, s, &labelled);
  const Split r = make_split(ids, "ids:" + file.string());
  EXPECT_EQ(r.train, s.train);
  EXPECT_EQ(r.test, s.test);
  EXPECT_EQ(select_labelled(ids, s.train, "ids:" + file.string()), labelled);
  // "all" writes every id on both sides; reading it back is allowed.
  write_split_file(file, ids, make_split(ids, "all"));
  EXPECT_EQ(make_split(ids, "ids:" + file.string()).test.size(), 40u);
}

TEST(Split, LabelFractionsFollowTheReferenceSplitRatio) {
  const auto ids = make_ids(885);
  const Split s = make_split(ids, "seq:0.9");
  // RGI-NNet split ratio 0.1: floor(0.1 * 885) = 88 labelled images, the first of the train side.
  const auto l = select_labelled(ids, s.train, "seq:0.1");
  ASSERT_EQ(l.size(), 88u);
  EXPECT_EQ(l.back(), 87u);
  EXPECT_EQ(select_labelled(ids, s.train, "all"), s.train);
  const auto r1 = select_labelled(ids, s.train, "shuffle:0.5:1");
  EXPECT_EQ(r1.size(), 442u);
  EXPECT_EQ(r1, select_labelled(ids, s.train, "shuffle:0.5:1"));
  for (size_t i : r1) EXPECT_LT(i, 796u);
  EXPECT_NE(error_of([&] { select_labelled(ids, s.train, "seq:0.95"); }).find("at most 796"), std::string::npos);
}

// A bare fraction could mean the reference's split ratio or a random draw: refused, naming both;
// and a label spec's range is a label fraction's, (0, 1], called a label spec.
TEST(Split, LabelSpecErrorsSayLabelSpecAndNameTheFormsOfABareFraction) {
  const auto ids = make_ids(40);
  const Split s = make_split(ids, "seq:0.5");
  const std::string bare = error_of([&] { select_labelled(ids, s.train, "0.1"); });
  EXPECT_NE(bare.find("ambiguous"), std::string::npos) << bare;
  EXPECT_NE(bare.find("train:0.1:SEED"), std::string::npos) << bare;
  EXPECT_NE(bare.find("seq:0.1"), std::string::npos) << bare;
  const std::string range = error_of([&] { select_labelled(ids, s.train, "train:1.5:1"); });
  EXPECT_EQ(range.rfind("label spec \"train:1.5:1\"", 0), 0u) << range;
  EXPECT_NE(range.find("(0, 1]"), std::string::npos) << range;
  EXPECT_EQ(range.find("split spec"), std::string::npos) << range;
  const std::string zero = error_of([&] { select_labelled(ids, s.train, "shuffle:0:1"); });
  EXPECT_NE(zero.find("(0, 1]"), std::string::npos) << zero;
  const std::string seed = error_of([&] { select_labelled(ids, s.train, "train:0.5:x"); });
  EXPECT_EQ(seed.rfind("label spec", 0), 0u) << seed;
  EXPECT_EQ(error_of([&] { select_labelled(ids, s.train, "foo"); }).find("ambiguous"), std::string::npos);
}

// train:F:SEED (the sweep's labels): floor(F x training images) from numpy's SEED permutation of the
// training side, so the same images for every method, nested across fractions, and another seed
// gives another set. The sweep's test split: 60 of 75 training images, 6/18/30/42/54 labelled.
TEST(Split, TrainFractionLabelsAreNumpyDrawnNestedAndSeeded) {
  const auto ids = make_ids(75);
  const Split s = make_split(ids, "fold:1/5:1");
  ASSERT_EQ(s.train.size(), 60u);
  const auto perm = numpy_permutation(60, 1);  // pinned against numpy in NumpyPermutationMatchesLegacyNumpy
  std::vector<size_t> previous;
  for (const auto& [f, n] : std::vector<std::pair<std::string, size_t>>{{"0.1", 6}, {"0.3", 18}, {"0.5", 30}, {"0.7", 42}, {"0.9", 54}}) {
    const auto l = select_labelled(ids, s.train, "train:" + f + ":1");
    ASSERT_EQ(l.size(), n) << f;
    std::vector<size_t> want;
    for (size_t i = 0; i < n; ++i) want.push_back(s.train[perm[i]]);
    std::sort(want.begin(), want.end());
    EXPECT_EQ(l, want) << f;
    EXPECT_TRUE(std::includes(l.begin(), l.end(), previous.begin(), previous.end())) << f << " does not contain the smaller set";
    previous = l;
  }
  EXPECT_NE(select_labelled(ids, s.train, "train:0.1:2"), select_labelled(ids, s.train, "train:0.1:1"));
  EXPECT_EQ(select_labelled(ids, s.train, "train:1:5"), s.train);
}

TEST(Split, ParseErrorsNameTheSpecAndTheExpectedForm) {
  const auto ids = make_ids(20);
  const std::string seq = error_of([&] { make_split(ids, "seq:abc"); });
  EXPECT_NE(seq.find("\"seq:abc\""), std::string::npos) << seq;
  EXPECT_NE(seq.find("seq:F"), std::string::npos) << seq;
  EXPECT_NE(error_of([&] { make_split(ids, "seq:1.5"); }).find("[0, 1]"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "shuffle:0.5"); }).find("shuffle:F:SEED"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "shuffle:0.5:-1"); }).find("SEED"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "fold:0/5"); }).find("1 <= K"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "fold:3"); }).find("fold:K/N"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "fold:1/50"); }).find("N <= 20"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "random"); }).find("expected all, seq:F"), std::string::npos);
  EXPECT_NE(error_of([&] { make_split(ids, "ids:/nonexistent/split.txt"); }).find("/nonexistent/split.txt"),
            std::string::npos);
  grasp::testing::Scratch tmp("badids");
  const auto file = tmp.path() / "ids.txt";
  grasp::testing::write_text(file, "# comment\ntrain pcd1000\ntest pcd9999\n");
  const std::string unknown = error_of([&] { make_split(ids, "ids:" + file.string()); });
  EXPECT_NE(unknown.find(file.string() + ":3"), std::string::npos) << unknown;
  grasp::testing::write_text(file, "train pcd1000\nvalidate pcd1001\n");
  EXPECT_NE(error_of([&] { make_split(ids, "ids:" + file.string()); }).find(file.string() + ":2"), std::string::npos);
}
