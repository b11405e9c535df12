// Tests of the safetensors reader/writer: round trip, corrupt and truncated files, real weights.
#include "common/safetensors.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "support/error_of.h"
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

namespace {

// A file from a hand-written JSON header and `data_bytes` zero bytes of data (padded as the format says).
std::vector<uint8_t> with_header(std::string json, size_t data_bytes) {
  while ((json.size() + 8) % 8) json.push_back(' ');
  std::vector<uint8_t> b(8 + json.size() + data_bytes, 0);
  const uint64_t n = json.size();
  std::memcpy(b.data(), &n, 8);
  std::memcpy(b.data() + 8, json.data(), json.size());
  return b;
}

std::string parse_error(const std::vector<uint8_t>& bytes) {
  try {
    parse_safetensors(bytes, "evil.safetensors");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Every way an untrusted header can lie is one clear line naming the file, found before any copy.
TEST(SafeTensors, UntrustedHeadersAreRefusedWithOneLineEach) {
  const std::string w = R"("w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]})";
  const struct {
    std::vector<uint8_t> bytes;
    std::string expect;
  } cases[] = {
      {with_header("{" + w + "}", 8), ""},  // the well-formed control
      {with_header("{" + w + ", " + w + "}", 8), "the key 'w' appears twice"},
      {with_header(R"({"__metadata__": {"a": "1", "a": "2"}})", 0), "the key 'a' appears twice"},
      {with_header(R"({"w": {"dtype": "F33", "shape": [2], "data_offsets": [0, 8]}})", 8), "unknown dtype 'F33'"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [4294967296, 4294967296], "data_offsets": [0, 0]}})", 0),
       "more than 2^63 elements"},
      {with_header(R"({"w": {"dtype": "F64", "shape": [2305843009213693952], "data_offsets": [0, 0]}})", 0),
       "needs 2305843009213693952 x 8 bytes"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [-1], "data_offsets": [0, 0]}})", 0), "negative dimension"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}})", 8), "needs 3 x 4 bytes"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})", 4), "spans bytes [0, 8)"},
      {with_header(R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]},
                      "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})", 12),
       "overlaps the tensor before it"},
      {with_header(R"({"a": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]},
                      "b": {"dtype": "F32", "shape": [1], "data_offsets": [8, 12]}})", 12),
       "4 unused bytes before tensor 'b'"},
      {with_header("{" + w + "}", 16), "8 bytes after the last tensor"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8.9e86]}})", 8),
       "data_offsets must hold non-negative integers, got 8.9e+86"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [2], "data_offsets": [-1, 8]}})", 8),
       "data_offsets must hold non-negative integers, got -1"},
      {with_header(R"({"w": {"dtype": "F32", "shape": [2.5], "data_offsets": [0, 8]}})", 8),
       "shape must hold integers, got 2.5"},
  };
  for (const auto& c : cases) {
    const std::string e = parse_error(c.bytes);
    if (c.expect.empty()) {
      EXPECT_EQ(e, "");
      continue;
    }
    EXPECT_NE(e.find(c.expect), std::string::npos) << "expected '" << c.expect << "', got: " << e;
    EXPECT_EQ(e.rfind("evil.safetensors: ", 0), 0u) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  // A header length over the cap is refused before the JSON is read (the bytes exist: no truncation).
  std::vector<uint8_t> huge(8 + kMaxSafetensorsHeaderBytes + 1, ' ');
  const uint64_t n = kMaxSafetensorsHeaderBytes + 1;
  std::memcpy(huge.data(), &n, 8);
  EXPECT_NE(parse_error(huge).find("exceeds the cap of 100000000 bytes"), std::string::npos);
}

// The writer orders the data by element size (then by name), so every tensor is aligned to it.
TEST(SafeTensors, WrittenTensorsAreAlignedToTheirElementSize) {
  SafeTensorsFile f;
  const uint8_t flag = 1;
  const float x[3] = {1, 2, 3};
  const int64_t step = 9;
  f.tensors["a.mask"].dtype = "U8";
  f.tensors["a.mask"].shape = {1};
  f.tensors["a.mask"].bytes = {flag};
  f.tensors["b.weight"] = StoredTensor::from_f32({3}, x);
  f.tensors["c.step"] = StoredTensor::from_i64({}, &step);
  const std::vector<uint8_t> bytes = serialize_safetensors(f);
  uint64_t n = 0;
  std::memcpy(&n, bytes.data(), 8);
  EXPECT_EQ((8 + n) % 8, 0u);
  const auto header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + long(n));
  EXPECT_EQ(header["c.step"]["data_offsets"][0], 0);
  EXPECT_EQ(header["b.weight"]["data_offsets"][0], 8);
  EXPECT_EQ(header["a.mask"]["data_offsets"][0], 20);
  const SafeTensorsFile g = parse_safetensors(bytes, "mem");
  EXPECT_EQ(g.at("b.weight").bytes, f.tensors["b.weight"].bytes);
  EXPECT_EQ(g.at("a.mask").bytes, f.tensors["a.mask"].bytes);
}

TEST(SafeTensors, ATensorNamedLikeTheMetadataKeyIsNotWritten) {
  // It would be read back as the metadata object (found by fuzzing the PyTorch reader).
  SafeTensorsFile f;
  const float x[1] = {1};
  f.tensors["__metadata__"] = StoredTensor::from_f32({1}, x);
  const std::string e = grasp::testing::error_of([&] { serialize_safetensors(f); });
  EXPECT_NE(e.find("__metadata__"), std::string::npos) << e;
}
