// Tests of the safetensors reader/writer: round trip, corrupt and truncated files, real weights.
#include "common/safetensors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/check.h"
#include "support/scratch.h"
#include "support/shared.h"

using namespace grasp;

TEST(SafeTensors, RoundTripIsBitExact) {
  SafeTensorsFile f;
  std::vector<float> a = {1.5f, -2.25f, 3.0f, 1e-30f, 7.0f, 8.0f};
  std::vector<int64_t> b = {6995};
  f.tensors["conv.weight"] = StoredTensor::from_f32({2, 3}, a.data());
  f.tensors["bn.num_batches_tracked"] = StoredTensor::from_i64({}, b.data());
  f.metadata["arch"] = "ginnet";
  auto bytes = serialize_safetensors(f);
  auto g = parse_safetensors(bytes, "mem");
  EXPECT_EQ(g.metadata.at("arch"), "ginnet");
  EXPECT_EQ(g.at("conv.weight").shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(g.at("conv.weight").bytes, f.tensors["conv.weight"].bytes);
  EXPECT_EQ(g.at("bn.num_batches_tracked").to_f32()[0], 6995.0f);
  EXPECT_EQ(serialize_safetensors(g), bytes);
}

TEST(SafeTensors, TruncatedAndCorruptFilesThrowClearErrors) {
  SafeTensorsFile f;
  std::vector<float> a(100, 1.0f);
  f.tensors["w"] = StoredTensor::from_f32({10, 10}, a.data());
  auto bytes = serialize_safetensors(f);
  for (size_t cut : {size_t{0}, size_t{5}, size_t{20}, bytes.size() - 1}) {
    std::vector<uint8_t> t(bytes.begin(), bytes.begin() + static_cast<long>(cut));
    try {
      parse_safetensors(t, "cut.safetensors");
      FAIL() << "no error for a file cut at " << cut;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut.safetensors"), std::string::npos) << e.what();
    }
  }
  auto bad = bytes;
  bad[8] = '#';  // the opening brace of the JSON header
  EXPECT_THROW(parse_safetensors(bad, "bad"), Error);
  EXPECT_THROW(f.at("missing"), Error);
}

TEST(SafeTensors, ReadsRealCheckpoint) {
  GRASP_SHARED_FILE(path, "weights/ginnet_authors_epoch06.safetensors");
  auto f = read_safetensors(path);
  int64_t params = 0;
  for (const auto& [name, t] : f.tensors)
    if (name.find("running_") == std::string::npos && name.find("num_batches") == std::string::npos)
      params += t.numel();
  EXPECT_EQ(params, 592300);
  EXPECT_EQ(f.at("conv1.weight").shape, (std::vector<int64_t>{32, 4, 9, 9}));
}

TEST(SafeTensors, AtomicWriteReplacesWholeAndStaleTemporariesAreRemoved) {
  namespace fs = std::filesystem;
  const grasp::testing::Scratch scratch("atomic_write");
  const fs::path& dir = scratch.dir;
  const std::string first = "first contents", second = "the second, longer contents";
  write_file_atomic(dir / "f.txt", first.data(), first.size());
  write_file_atomic(dir / "f.txt", second.data(), second.size());
  std::ifstream in(dir / "f.txt");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), second);

  // What a killed writer leaves (NAME.tmpPID) goes; anything else named like it stays.
  for (const char* name : {"f.txt.tmp4242", "ckpt.safetensors.tmp17", "notes.tmp", "x.tmpabc", ".tmp12"})
    std::ofstream(dir / name) << "partial";
  EXPECT_EQ(remove_stale_temporaries(dir), 2);
  for (const char* gone : {"f.txt.tmp4242", "ckpt.safetensors.tmp17"}) EXPECT_FALSE(fs::exists(dir / gone)) << gone;
  for (const char* kept : {"f.txt", "notes.tmp", "x.tmpabc", ".tmp12"}) EXPECT_TRUE(fs::exists(dir / kept)) << kept;
  EXPECT_EQ(remove_stale_temporaries(dir / "missing"), 0);
}
