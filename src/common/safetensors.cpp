// Reader and writer for the safetensors format, validated against truncation and corruption.
#include "common/safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "common/fault.h"

namespace grasp {

int64_t dtype_size(const std::string& dtype) {
  if (dtype == "F64" || dtype == "I64" || dtype == "U64") return 8;
  if (dtype == "F32" || dtype == "I32" || dtype == "U32") return 4;
  if (dtype == "F16" || dtype == "BF16" || dtype == "I16" || dtype == "U16") return 2;
  if (dtype == "U8" || dtype == "I8" || dtype == "BOOL") return 1;
  GRASP_FAIL("safetensors: unknown dtype '", dtype, "'");
}

int64_t StoredTensor::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

template <typename Out>
static std::vector<Out> convert(const StoredTensor& t) {
  const int64_t n = t.numel();
  std::vector<Out> out(static_cast<size_t>(n));
  auto load = [&](auto tag) {
    using T = decltype(tag);
    GRASP_CHECK(static_cast<int64_t>(t.bytes.size()) == n * static_cast<int64_t>(sizeof(T)),
                "safetensors: tensor of shape ", t.shape, " has ", t.bytes.size(), " bytes, expected ",
                n * sizeof(T));
    for (int64_t i = 0; i < n; ++i) {
      T v;
      std::memcpy(&v, t.bytes.data() + i * sizeof(T), sizeof(T));
      out[i] = static_cast<Out>(v);
    }
  };
  if (t.dtype == "F32") load(float{});
  else if (t.dtype == "F64") load(double{});
  else if (t.dtype == "I64") load(int64_t{});
  else if (t.dtype == "I32") load(int32_t{});
  else if (t.dtype == "U8" || t.dtype == "BOOL") load(uint8_t{});
  else GRASP_FAIL("safetensors: cannot convert dtype ", t.dtype, " to floating point");
  return out;
}

std::vector<float> StoredTensor::to_f32() const { return convert<float>(*this); }
std::vector<double> StoredTensor::to_f64() const { return convert<double>(*this); }

template <typename T>
static StoredTensor make(const char* dtype, const std::vector<int64_t>& shape, const T* data) {
  StoredTensor t;
  t.dtype = dtype;
  t.shape = shape;
  t.bytes.resize(static_cast<size_t>(t.numel()) * sizeof(T));
  if (!t.bytes.empty()) std::memcpy(t.bytes.data(), data, t.bytes.size());
  return t;
}
StoredTensor StoredTensor::from_f32(const std::vector<int64_t>& s, const float* d) { return make("F32", s, d); }
StoredTensor StoredTensor::from_f64(const std::vector<int64_t>& s, const double* d) { return make("F64", s, d); }
StoredTensor StoredTensor::from_i64(const std::vector<int64_t>& s, const int64_t* d) { return make("I64", s, d); }

const StoredTensor& SafeTensorsFile::at(const std::string& name) const {
  auto it = tensors.find(name);
  if (it == tensors.end()) {
    std::string keys;
    int shown = 0;
    for (const auto& [k, v] : tensors) {
      if (shown++ == 8) { keys += ", ..."; break; }
      keys += (keys.empty() ? "" : ", ") + k;
    }
    GRASP_FAIL(source, ": no tensor named '", name, "' (", tensors.size(), " keys: ", keys, ")");
  }
  return it->second;
}

SafeTensorsFile parse_safetensors(const std::vector<uint8_t>& bytes, const std::string& source) {
  GRASP_CHECK(bytes.size() >= 8, source, ": not a safetensors file (", bytes.size(),
              " bytes, expected at least an 8-byte header length)");
  uint64_t header_len = 0;
  std::memcpy(&header_len, bytes.data(), 8);
  GRASP_CHECK(header_len <= bytes.size() - 8, source, ": truncated or corrupt: header length ", header_len,
              " exceeds the ", bytes.size() - 8, " bytes after it");
  const size_t data_start = 8 + header_len;
  const size_t data_len = bytes.size() - data_start;
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + static_cast<long>(data_start));
  } catch (const std::exception& e) {
    GRASP_FAIL(source, ": corrupt safetensors header (invalid JSON: ", e.what(), ")");
  }
  GRASP_CHECK(header.is_object(), source, ": corrupt safetensors header (expected a JSON object)");
  SafeTensorsFile file;
  file.source = source;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const auto& entry = it.value();
    if (name == "__metadata__") {
      GRASP_CHECK(entry.is_object(), source, ": __metadata__ must be an object");
      for (auto m = entry.begin(); m != entry.end(); ++m) {
        GRASP_CHECK(m.value().is_string(), source, ": metadata '", m.key(), "' must be a string");
        file.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    GRASP_CHECK(entry.is_object() && entry.contains("dtype") && entry.contains("shape") &&
                    entry.contains("data_offsets"),
                source, ": tensor '", name, "' needs dtype, shape and data_offsets");
    StoredTensor t;
    try {
      t.dtype = entry["dtype"].get<std::string>();
      t.shape = entry["shape"].get<std::vector<int64_t>>();
      auto offsets = entry["data_offsets"].get<std::vector<uint64_t>>();
      GRASP_CHECK(offsets.size() == 2, source, ": tensor '", name, "' data_offsets must have 2 entries");
      GRASP_CHECK(offsets[0] <= offsets[1] && offsets[1] <= data_len, source, ": truncated or corrupt: tensor '",
                  name, "' spans bytes [", offsets[0], ", ", offsets[1], ") but the data section has ", data_len);
      for (int64_t d : t.shape) GRASP_CHECK(d >= 0, source, ": tensor '", name, "' has a negative dimension");
      const uint64_t expected = static_cast<uint64_t>(t.numel()) * static_cast<uint64_t>(dtype_size(t.dtype));
      GRASP_CHECK(offsets[1] - offsets[0] == expected, source, ": tensor '", name, "' of ", t.dtype, " shape ",
                  t.shape, " needs ", expected, " bytes, the file gives ", offsets[1] - offsets[0]);
      t.bytes.assign(bytes.begin() + static_cast<long>(data_start + offsets[0]),
                     bytes.begin() + static_cast<long>(data_start + offsets[1]));
    } catch (const nlohmann::json::exception& e) {
      GRASP_FAIL(source, ": corrupt entry for tensor '", name, "': ", e.what());
    }
    file.tensors.emplace(name, std::move(t));
  }
  return file;
}

SafeTensorsFile read_safetensors(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  GRASP_CHECK(in.good(), path.string(), ": cannot open safetensors file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_safetensors(bytes, path.string());
}

std::vector<uint8_t> serialize_safetensors(const SafeTensorsFile& file) {
  nlohmann::json header = nlohmann::json::object();
  uint64_t offset = 0;
  for (const auto& [name, t] : file.tensors) {
    const uint64_t n = t.bytes.size();
    header[name] = {{"dtype", t.dtype}, {"shape", t.shape}, {"data_offsets", {offset, offset + n}}};
    offset += n;
  }
  if (!file.metadata.empty()) header["__metadata__"] = file.metadata;
  std::string text = header.dump();
  while ((text.size() + 8) % 8 != 0) text.push_back(' ');  // align the data section to 8 bytes
  std::vector<uint8_t> out(8 + text.size() + offset);
  const uint64_t len = text.size();
  std::memcpy(out.data(), &len, 8);
  std::memcpy(out.data() + 8, text.data(), text.size());
  size_t pos = 8 + text.size();
  for (const auto& [name, t] : file.tensors) {
    if (!t.bytes.empty()) std::memcpy(out.data() + pos, t.bytes.data(), t.bytes.size());
    pos += t.bytes.size();
  }
  return out;
}

void write_file_atomic(const std::filesystem::path& path, const void* data, size_t size) {
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  GRASP_CHECK(fd >= 0, tmp.string(), ": cannot create file: ", std::strerror(errno));
  const char* bytes = static_cast<const char*>(data);
  auto write_all = [&](const char* p, size_t left) {
    while (left > 0) {
      const ssize_t w = ::write(fd, p, left);
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) {
        const int err = errno;
        ::close(fd);
        std::filesystem::remove(tmp);
        GRASP_FAIL(tmp.string(), ": write failed: ", std::strerror(err));
      }
      p += w;
      left -= static_cast<size_t>(w);
    }
  };
  // Two halves with a fault point between them: the crash tests kill the process there
  // (GRASP_FAULT, common/fault.h) and check that `path` still holds its previous contents.
  write_all(bytes, size / 2);
  fault_point_mid_write(path);
  write_all(bytes + size / 2, size - size / 2);
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  GRASP_CHECK(synced, tmp.string(), ": fsync failed");
  std::filesystem::rename(tmp, path);
  // Make the rename itself durable (best effort: not every file system syncs a directory).
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

int remove_stale_temporaries(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return 0;
  int removed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const size_t at = name.rfind(".tmp");
    if (at == std::string::npos || at == 0 || at + 4 == name.size() || !entry.is_regular_file(ec)) continue;
    if (!std::all_of(name.begin() + static_cast<long>(at) + 4, name.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    removed += std::filesystem::remove(entry.path(), ec) ? 1 : 0;
  }
  return removed;
}

void write_safetensors(const std::filesystem::path& path, const SafeTensorsFile& file) {
  const auto bytes = serialize_safetensors(file);
  write_file_atomic(path, bytes.data(), bytes.size());
}

}  // namespace grasp
