// Reader and writer for the safetensors format (8-byte header length, JSON header, raw data).
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace grasp {

// One stored tensor: dtype name as in safetensors ("F32", "F64", "I64", "I32", "U8", ...),
// shape, and the raw little-endian bytes.
struct StoredTensor {
  std::string dtype = "F32";
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;

  int64_t numel() const;
  // The values converted to float (F32, F64, I64, I32, U8, BOOL); throws for other dtypes.
  std::vector<float> to_f32() const;
  std::vector<double> to_f64() const;
  static StoredTensor from_f32(const std::vector<int64_t>& shape, const float* data);
  static StoredTensor from_f64(const std::vector<int64_t>& shape, const double* data);
  static StoredTensor from_i64(const std::vector<int64_t>& shape, const int64_t* data);
};

struct SafeTensorsFile {
  std::map<std::string, StoredTensor> tensors;
  std::map<std::string, std::string> metadata;  // "__metadata__": string -> string

  const StoredTensor& at(const std::string& name) const;  // throws naming the file's keys
  bool contains(const std::string& name) const { return tensors.count(name) != 0; }
  std::string source;  // path it was read from (for messages)
};

// Bytes per element of a safetensors dtype; throws for an unknown dtype.
int64_t dtype_size(const std::string& dtype);
bool is_known_dtype(const std::string& dtype);

// The largest JSON header read_safetensors accepts (the format's reference reader uses the same cap);
// a bigger one is refused before it is parsed.
inline constexpr uint64_t kMaxSafetensorsHeaderBytes = 100'000'000;

// Reads and validates a whole file; a truncated or corrupt file throws grasp::Error naming the
// file and what is wrong (never reads out of bounds, never allocates more than the file's size):
// a header length beyond the file or over kMaxSafetensorsHeaderBytes, invalid JSON, a key twice, an
// unknown dtype, a shape that overflows or disagrees with its byte range, offsets outside the data
// section, overlapping, leaving gaps or not reaching its end.
SafeTensorsFile read_safetensors(const std::filesystem::path& path);
SafeTensorsFile parse_safetensors(const std::vector<uint8_t>& bytes, const std::string& source);

// Writes atomically: a temporary file beside `path`, fsync, then rename over `path`.
void write_safetensors(const std::filesystem::path& path, const SafeTensorsFile& file);
std::vector<uint8_t> serialize_safetensors(const SafeTensorsFile& file);

// Writes `bytes` to `path` atomically (temporary file, fsync, rename). A failure (disk full, an I/O
// error) throws grasp::RuntimeFailure naming the file and the errno text; `path` keeps its contents.
void write_file_atomic(const std::filesystem::path& path, const void* data, size_t size);

// Writes all `size` bytes to `fd` in two halves with fault_point_mid_write(path) between them (the
// crash tests' hook); returns 0, or the errno of the failed write. Every run-file write goes through it.
int write_with_fault_point(int fd, const std::filesystem::path& path, const void* data, size_t size);

// Removes the temporary files (NAME.tmpPID) that write_file_atomic leaves in `dir` when a process
// is killed mid-write; returns how many. The files they were meant to replace are untouched.
int remove_stale_temporaries(const std::filesystem::path& dir);

}  // namespace grasp
