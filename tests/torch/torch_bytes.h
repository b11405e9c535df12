// Test builders of what torch.save writes, by hand: pickle opcodes, pickled modules / state dicts, zip archives, legacy streams.
#pragma once
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "torch/zip.h"

namespace grasp::testing {

// One tensor as _rebuild_tensor_v2 names it; `legacy` adds the legacy stream's sixth storage-id item (view).
struct TensorSpec {
  std::string key;  // storage key
  int64_t numel = 0;
  std::vector<int64_t> size, stride;
  int64_t offset = 0;
  std::string type = "FloatStorage";
  std::string location = "cpu";
  bool parameter = false;
  bool legacy = false;
  std::optional<std::pair<int64_t, int64_t>> view;  // legacy view_metadata (offset, numel) of the root storage
};

// A pickled nn.Module: class, _parameters / _buffers (nullopt = registered as None), children.
struct ModuleSpec {
  std::string module = "torch.nn.modules.conv", cls = "Conv2d";
  std::vector<std::pair<std::string, std::optional<TensorSpec>>> parameters, buffers;
  std::vector<std::string> non_persistent;
  std::vector<std::pair<std::string, std::optional<ModuleSpec>>> children;
};

class PickleBytes {
 public:
  std::string s;

  PickleBytes& raw(const std::string& bytes) { s += bytes; return *this; }
  PickleBytes& op(uint8_t c) { s += static_cast<char>(c); return *this; }
  PickleBytes& le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
    return *this;
  }
  PickleBytes& proto(int v) { return op(0x80).op(static_cast<uint8_t>(v)); }
  PickleBytes& global(const std::string& module, const std::string& name) { return op('c').raw(module + "\n" + name + "\n"); }
  PickleBytes& str(const std::string& t) { return op('X').le(t.size(), 4).raw(t); }
  PickleBytes& integer(int64_t v) {
    if (v >= 0 && v < 256) return op('K').le(static_cast<uint64_t>(v), 1);
    if (v >= 0 && v < 65536) return op('M').le(static_cast<uint64_t>(v), 2);
    if (v >= INT32_MIN && v <= INT32_MAX) return op('J').le(static_cast<uint32_t>(static_cast<int32_t>(v)), 4);
    return op(0x8a).op(8).le(static_cast<uint64_t>(v), 8);
  }
  PickleBytes& mark() { return op('('); }
  PickleBytes& tuple() { return op('t'); }
  PickleBytes& none() { return op('N'); }
  PickleBytes& boolean(bool b) { return op(b ? 0x88 : 0x89); }
  PickleBytes& reduce() { return op('R'); }
  PickleBytes& stop() { return op('.'); }
  PickleBytes& ordered_dict() { return global("collections", "OrderedDict").op(')').reduce(); }
  PickleBytes& ints(const std::vector<int64_t>& v) {
    mark();
    for (int64_t x : v) integer(x);
    return tuple();
  }

  PickleBytes& tensor(const TensorSpec& t) {
    if (t.parameter) global("torch._utils", "_rebuild_parameter").mark();
    global("torch._utils", "_rebuild_tensor_v2").mark();
    mark().str("storage").global("torch", t.type).str(t.key).str(t.location).integer(t.numel);
    if (t.legacy) {
      if (t.view) mark().str(t.key + "_view").integer(t.view->first).integer(t.view->second).tuple();
      else none();
    }
    tuple().op('Q');
    integer(t.offset).ints(t.size).ints(t.stride).boolean(false).ordered_dict().tuple().reduce();
    if (t.parameter) boolean(true).ordered_dict().tuple().reduce();
    return *this;
  }
  PickleBytes& state_dict(const std::vector<std::pair<std::string, TensorSpec>>& entries) {
    ordered_dict().mark();
    for (const auto& [name, t] : entries) str(name).tensor(t);
    return op('u');
  }
  PickleBytes& module(const ModuleSpec& m) {
    global(m.module, m.cls).op(')').op(0x81).op('}').mark();
    str("training").boolean(false);
    for (const auto* group : {&m.parameters, &m.buffers}) {
      str(group == &m.parameters ? "_parameters" : "_buffers").ordered_dict().mark();
      for (const auto& [name, t] : *group) {
        str(name);
        if (t) tensor(*t);
        else none();
      }
      op('u');
    }
    if (!m.non_persistent.empty()) {
      str("_non_persistent_buffers_set").global("__builtin__", "set").mark().op(']').mark();
      for (const auto& n : m.non_persistent) str(n);
      op('e').tuple().reduce();
    }
    str("_modules").ordered_dict().mark();
    for (const auto& [name, child] : m.children) {
      str(name);
      if (child) module(*child);
      else none();
    }
    return op('u').op('u').op('b');
  }
  std::vector<uint8_t> bytes() const { return std::vector<uint8_t>(s.begin(), s.end()); }
};

inline std::string f32_bytes(const std::vector<float>& v) {
  std::string s(v.size() * 4, '\0');
  if (!v.empty()) std::memcpy(s.data(), v.data(), s.size());
  return s;
}

// A zip archive of stored entries laid out as PyTorch writes it: local headers with the data-descriptor
// flag and zero sizes, a data descriptor after each entry, the central directory, a zip64 end record
// and locator, the end record. `method` is written into both headers of every entry (0 = stored).
inline std::vector<uint8_t> zip_bytes(const std::vector<std::pair<std::string, std::string>>& entries, uint16_t method = 0) {
  PickleBytes out, dir;
  for (const auto& [name, data] : entries) {
    const uint64_t at = out.s.size();
    const uint32_t crc = grasp::crc32(reinterpret_cast<const uint8_t*>(data.data()), data.size());
    out.le(0x04034b50, 4).le(0, 2).le(0x0808, 2).le(method, 2).le(0, 4).le(0, 4).le(0, 4).le(0, 4);
    out.le(name.size(), 2).le(0, 2).raw(name).raw(data);
    out.le(0x08074b50, 4).le(crc, 4).le(data.size(), 4).le(data.size(), 4);
    dir.le(0x02014b50, 4).le(0, 2).le(0, 2).le(0x0808, 2).le(method, 2).le(0, 4).le(crc, 4);
    dir.le(data.size(), 4).le(data.size(), 4).le(name.size(), 2).le(0, 2).le(0, 2).le(0, 2).le(0, 2).le(0, 4);
    dir.le(at, 4).raw(name);
  }
  const uint64_t dir_at = out.s.size();
  out.raw(dir.s);
  const uint64_t z64 = out.s.size();
  out.le(0x06064b50, 4).le(44, 8).le(0, 2).le(0, 2).le(0, 4).le(0, 4).le(entries.size(), 8).le(entries.size(), 8);
  out.le(dir.s.size(), 8).le(dir_at, 8);
  out.le(0x07064b50, 4).le(0, 4).le(z64, 8).le(1, 4);
  out.le(0x06054b50, 4).le(0, 2).le(0, 2).le(entries.size(), 2).le(entries.size(), 2).le(dir.s.size(), 4).le(dir_at, 4).le(0, 2);
  return out.bytes();
}

// A legacy torch.save stream: magic, protocol 1001, system info, `object` (a whole pickle), the keys,
// then per key its 8-byte element count and data.
inline std::vector<uint8_t> legacy_bytes(const std::string& object,
                                         const std::vector<std::tuple<std::string, uint64_t, std::string>>& storages) {
  PickleBytes p;
  p.proto(2).op(0x8a).op(10).raw("\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19").stop();
  p.proto(2).integer(1001).stop();
  p.proto(2).op('}').mark().str("protocol_version").integer(1001).str("little_endian").boolean(true).op('u').stop();
  p.raw(object);
  p.proto(2).op(']').mark();
  for (const auto& st : storages) p.str(std::get<0>(st));
  p.op('e').stop();
  for (const auto& [key, count, data] : storages) p.le(count, 8).raw(data);
  return p.bytes();
}

}  // namespace grasp::testing
