// Reader and writer for the safetensors format, validated against truncation and corruption.
#include "common/safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <nlohmann/json.hpp>

#include "common/check.h"
#include "common/fault.h"
#include "common/file_type.h"
#include "common/suggest.h"

namespace grasp {

namespace {
// Every safetensors dtype and its element size; 0 for a name that is not one.
int64_t element_size(const std::string& dtype) {
  static const std::pair<const char*, int64_t> kDtypes[] = {
      {"F64", 8}, {"I64", 8}, {"U64", 8}, {"F32", 4}, {"I32", 4}, {"U32", 4}, {"F16", 2},
      {"BF16", 2}, {"I16", 2}, {"U16", 2}, {"U8", 1}, {"I8", 1}, {"BOOL", 1}};
  for (const auto& [name, size] : kDtypes)
    if (dtype == name) return size;
  return 0;
}
}  // namespace

bool is_known_dtype(const std::string& dtype) { return element_size(dtype) > 0; }

int64_t dtype_size(const std::string& dtype) {
  const int64_t size = element_size(dtype);
  GRASP_CHECK(size > 0, "safetensors: unknown dtype '", dtype, "'");
  return size;
}

namespace {
// The element count of `shape`, or -1 when a dimension is negative or the product overflows int64.
int64_t checked_numel(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape)
    if (d < 0 || __builtin_mul_overflow(n, d, &n)) return -1;
  return n;
}
}  // namespace

int64_t StoredTensor::numel() const {
  const int64_t n = checked_numel(shape);
  GRASP_CHECK(n >= 0, "safetensors: shape ", shape, " has a negative dimension or more than 2^63 elements");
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
  GRASP_CHECK(header_len <= kMaxSafetensorsHeaderBytes, source, ": header of ", header_len, " bytes exceeds the cap of ",
              kMaxSafetensorsHeaderBytes, " bytes (not a checkpoint this program wrote or reads)");
  const size_t data_start = 8 + header_len;
  const uint64_t data_len = bytes.size() - data_start;
  // Duplicate keys: JSON allows them and a parser keeps one silently; here they are an error.
  std::string duplicate;
  std::vector<std::set<std::string>> keys_at_depth;
  const nlohmann::json::parser_callback_t no_duplicates = [&](int depth, nlohmann::json::parse_event_t event,
                                                              nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (event == E::object_start) {
      if (keys_at_depth.size() <= size_t(depth)) keys_at_depth.resize(size_t(depth) + 1);
      keys_at_depth[size_t(depth)].clear();
    } else if (event == E::key && depth >= 1 && duplicate.empty()) {
      auto& seen = keys_at_depth[size_t(depth) - 1];
      if (!seen.insert(parsed.get<std::string>()).second) duplicate = parsed.get<std::string>();
    }
    return true;
  };
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + static_cast<long>(data_start), no_duplicates);
  } catch (const std::exception& e) {
    GRASP_FAIL(source, ": corrupt safetensors header (invalid JSON: ", e.what(), ")");
  }
  GRASP_CHECK(duplicate.empty(), source, ": corrupt safetensors header: the key '", duplicate, "' appears twice");
  GRASP_CHECK(header.is_object(), source, ": corrupt safetensors header (expected a JSON object)");

  // Every entry is checked before any tensor byte is copied: no copy can exceed the file.
  struct Span {
    uint64_t begin, end;
    std::string name;
  };
  std::vector<Span> spans;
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
    // Whole numbers only: a JSON float (1e87) or a negative offset converted by get<> would be
    // undefined behaviour or wrap around (found by fuzzing).
    const auto whole_numbers = [&](const char* key, bool non_negative) {
      const auto& v = entry[key];
      GRASP_CHECK(v.is_array(), source, ": tensor '", name, "' ", key, " must be an array");
      for (const auto& x : v)
        GRASP_CHECK(non_negative ? x.is_number_unsigned() : x.is_number_integer(), source, ": tensor '", name, "' ", key,
                    " must hold ", non_negative ? "non-negative " : "", "integers, got ", x.dump());
    };
    whole_numbers("shape", false);
    whole_numbers("data_offsets", true);
    StoredTensor t;
    std::vector<uint64_t> offsets;
    try {
      t.dtype = entry["dtype"].get<std::string>();
      t.shape = entry["shape"].get<std::vector<int64_t>>();
      offsets = entry["data_offsets"].get<std::vector<uint64_t>>();
    } catch (const nlohmann::json::exception& e) {
      GRASP_FAIL(source, ": corrupt entry for tensor '", name, "': ", e.what());
    }
    GRASP_CHECK(is_known_dtype(t.dtype), source, ": tensor '", name, "' has the unknown dtype '", t.dtype,
                "' (known: F64 F32 F16 BF16 I64 I32 I16 I8 U64 U32 U16 U8 BOOL)");
    GRASP_CHECK(offsets.size() == 2, source, ": tensor '", name, "' data_offsets must have 2 entries, got ",
                offsets.size());
    GRASP_CHECK(offsets[0] <= offsets[1] && offsets[1] <= data_len, source, ": truncated or corrupt: tensor '", name,
                "' spans bytes [", offsets[0], ", ", offsets[1], ") but the data section has ", data_len);
    const int64_t n = checked_numel(t.shape);
    GRASP_CHECK(n >= 0, source, ": tensor '", name, "' has the shape ", t.shape,
                ": a negative dimension or more than 2^63 elements");
    uint64_t expected = 0;
    GRASP_CHECK(!__builtin_mul_overflow(uint64_t(n), uint64_t(dtype_size(t.dtype)), &expected) &&
                    offsets[1] - offsets[0] == expected,
                source, ": tensor '", name, "' of ", t.dtype, " shape ", t.shape, " needs ", n, " x ",
                dtype_size(t.dtype), " bytes, the file gives ", offsets[1] - offsets[0]);
    spans.push_back({offsets[0], offsets[1], name});
    file.tensors.emplace(name, std::move(t));
  }
  // The tensors tile the data section exactly (as the format's reference reader requires): sorted by
  // offset, each starts where the previous one ends, and the last one ends with the file.
  std::sort(spans.begin(), spans.end(), [](const Span& x, const Span& y) {
    return x.begin != y.begin ? x.begin < y.begin : x.end < y.end;
  });
  uint64_t at = 0;
  for (const Span& sp : spans) {
    GRASP_CHECK(sp.begin >= at, source, ": corrupt: tensor '", sp.name, "' at bytes [", sp.begin, ", ", sp.end,
                ") overlaps the tensor before it (which ends at ", at, ")");
    GRASP_CHECK(sp.begin == at, source, ": corrupt: ", sp.begin - at, " unused bytes before tensor '", sp.name,
                "' (at ", at, ")");
    at = sp.end;
  }
  GRASP_CHECK(at == data_len, source, ": corrupt: ", data_len - at, " bytes after the last tensor (the data section has ",
              data_len, ", the tensors use ", at, ")");
  for (const Span& sp : spans)
    file.tensors[sp.name].bytes.assign(bytes.begin() + static_cast<long>(data_start + sp.begin),
                                       bytes.begin() + static_cast<long>(data_start + sp.end));
  return file;
}

SafeTensorsFile read_safetensors(const std::filesystem::path& path) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::exists(path, ec), path.string(), ": no such safetensors file", did_you_mean_path(path));
  std::ifstream in(path, std::ios::binary);
  GRASP_CHECK(in.good() && !std::filesystem::is_directory(path, ec), path.string(), ": cannot open safetensors file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 9 || bytes[8] != '{')
    if (const std::string kind = sniff_file_type(bytes.data(), bytes.size()); !kind.empty())
      GRASP_FAIL(path.string(), ": is ", kind, ", not a safetensors file");
  return parse_safetensors(bytes, path.string());
}

std::vector<uint8_t> serialize_safetensors(const SafeTensorsFile& file) {
  // Data order: wider dtypes first, then by name (as the format's reference writer), so that every
  // tensor starts at a multiple of its element size.
  std::vector<const std::pair<const std::string, StoredTensor>*> order;
  for (const auto& entry : file.tensors) order.push_back(&entry);
  std::stable_sort(order.begin(), order.end(), [](const auto* a, const auto* b) {
    return dtype_size(a->second.dtype) > dtype_size(b->second.dtype);
  });
  nlohmann::json header = nlohmann::json::object();
  uint64_t offset = 0;
  for (const auto* entry : order) {
    GRASP_CHECK(entry->first != "__metadata__", "safetensors: '__metadata__' is the format's metadata key, not a tensor name");
    const uint64_t n = entry->second.bytes.size();
    header[entry->first] = {{"dtype", entry->second.dtype}, {"shape", entry->second.shape}, {"data_offsets", {offset, offset + n}}};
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
  for (const auto* entry : order) {
    const StoredTensor& t = entry->second;
    if (!t.bytes.empty()) std::memcpy(out.data() + pos, t.bytes.data(), t.bytes.size());
    pos += t.bytes.size();
  }
  return out;
}

int write_with_fault_point(int fd, const std::filesystem::path& path, const void* data, size_t size) {
  auto write_all = [fd](const char* p, size_t left) {
    while (left > 0) {
      const ssize_t w = ::write(fd, p, left);
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) return errno;
      p += w;
      left -= static_cast<size_t>(w);
    }
    return 0;
  };
  // Two halves with a fault point between them: the crash tests kill the process there, or make the
  // write fail with ENOSPC (GRASP_FAULT, common/fault.h), and check that `path` keeps its contents.
  const char* bytes = static_cast<const char*>(data);
  if (const int err = write_all(bytes, size / 2)) return err;
  if (const int injected = fault_point_mid_write(path)) return injected;
  return write_all(bytes + size / 2, size - size / 2);
}

void write_file_atomic(const std::filesystem::path& path, const void* data, size_t size) {
  // Every failure is a RuntimeFailure naming `path` and the errno text; `path` keeps its previous contents.
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  GRASP_RUNTIME_CHECK(fd >= 0, "cannot write ", path.string(), ": ", std::strerror(errno), " (creating ", tmp.string(),
                      ")");
  auto fail = [&](int err) {
    ::close(fd);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    GRASP_RUNTIME_FAIL("cannot write ", path.string(), ": ", std::strerror(err), " (its previous contents are kept)");
  };
  if (const int err = write_with_fault_point(fd, path, data, size)) fail(err);
  if (::fsync(fd) != 0) fail(errno);
  ::close(fd);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    GRASP_RUNTIME_FAIL("cannot write ", path.string(), ": ", why, " (renaming ", tmp.string(), ")");
  }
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
