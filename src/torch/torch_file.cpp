// The two torch.save containers: the zip archive and the legacy stream, and the detection by first bytes.
#include "torch/torch_file.h"

#include <cstring>
#include <fstream>

#include "common/check.h"
#include "common/file_type.h"
#include "torch/pickle.h"
#include "common/suggest.h"
#include "torch/torch_state.h"
#include "torch/zip.h"

namespace grasp {

namespace {

// The legacy stream's magic number 0x1950a86a20f9469cfc6c as LONG1's little-endian bytes.
constexpr uint8_t kMagic[10] = {0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19};
constexpr int64_t kLegacyProtocol = 1001;

uint64_t max_tensor_bytes(size_t file_size) { return 4 * static_cast<uint64_t>(file_size) + (uint64_t{1} << 20); }

std::string first_bytes(const std::vector<uint8_t>& b) {
  std::string s;
  for (size_t i = 0; i < b.size() && i < 8; ++i) {
    if (i) s += ' ';
    s += "0123456789abcdef"[b[i] >> 4];
    s += "0123456789abcdef"[b[i] & 15];
  }
  return s.empty() ? "none" : s;
}

TorchFile finish(TorchStateDict sd, const char* container, const std::string& source) {
  TorchFile f;
  f.tensors = std::move(sd.tensors);
  f.parameters = std::move(sd.parameters);
  f.root = std::move(sd.root);
  f.container = container;
  f.source = source;
  return f;
}

TorchFile parse_zip(const std::vector<uint8_t>& bytes, const std::string& source) {
  const uint8_t* data = bytes.data();
  const ZipArchive zip = read_zip(data, bytes.size(), source);
  // <folder>/data.pkl: the folder is the archive's name (torch.save uses the file's stem, or "archive").
  std::string prefix;
  for (const auto& e : zip.entries) {
    const size_t slash = e.name.find('/');
    if (slash == std::string::npos || e.name.substr(slash) != "/data.pkl") continue;
    GRASP_CHECK(prefix.empty(), source, ": a zip archive with two data.pkl ('", prefix, "/data.pkl', '", e.name,
                "'); expected one (torch.save writes one)");
    prefix = e.name.substr(0, slash);
  }
  GRASP_CHECK(!prefix.empty(), source, ": a zip archive but not a PyTorch file: no <folder>/data.pkl among its ",
              zip.entries.size(), " entries");
  if (const ZipEntry* order = zip.find(prefix + "/byteorder")) {
    const std::vector<uint8_t> b = zip_entry_bytes(data, bytes.size(), *order, source);
    GRASP_CHECK(std::string(b.begin(), b.end()) == "little", source, ": the storages are stored '",
                std::string(b.begin(), b.end()).substr(0, 16), "' endian; only little-endian files are read");
  }
  const ZipEntry& pkl = *zip.find(prefix + "/data.pkl");
  const uint8_t* pdata = zip_entry_data(data, bytes.size(), pkl, source);
  const pickle::Pickle p = pickle::parse(pdata, static_cast<size_t>(pkl.size), source + " (" + pkl.name + ")");
  const auto storages = torch_storages(p);
  const TorchStorageBytes lookup = [&](const TorchStorage& s) {
    const std::string name = prefix + "/data/" + s.key;
    const ZipEntry* e = zip.find(name);
    GRASP_CHECK(e, source, ": storage '", s.key, "' named by the pickle is not in the archive (no ", name, ")");
    const uint64_t need = static_cast<uint64_t>(s.numel) * static_cast<uint64_t>(s.element_size);
    GRASP_CHECK(e->size == need, source, ": storage '", s.key, "' (", name, ") has ", e->size, " bytes, the pickle declares ",
                s.numel, " x ", s.element_size, " = ", need, e->size < need ? " (storage shorter than declared)" : "");
    return zip_entry_data(data, bytes.size(), *e, source);
  };
  return finish(torch_state_dict(p, storages, lookup, max_tensor_bytes(bytes.size())), "zip archive", source);
}

TorchFile parse_legacy(const std::vector<uint8_t>& bytes, const std::string& source) {
  const uint8_t* data = bytes.data();
  size_t pos = 0;
  auto next = [&](const char* what) {
    pickle::Pickle p = pickle::parse(data + pos, bytes.size() - pos, source + " (" + what + ")", pos);
    pos += p.end;
    return p;
  };
  const pickle::Pickle magic = next("magic number");
  const pickle::Value& m = magic.at(magic.root);
  GRASP_CHECK(m.kind == pickle::Kind::BigInt && m.text == std::string(reinterpret_cast<const char*>(kMagic), 10), source,
              ": not a PyTorch file: the first pickle is ", pickle::repr(magic, magic.root),
              ", expected the legacy magic number 0x1950a86a20f9469cfc6c");
  const pickle::Pickle version = next("protocol version");
  GRASP_CHECK(version.at(version.root).kind == pickle::Kind::Int && version.at(version.root).integer == kLegacyProtocol,
              source, ": legacy protocol version ", pickle::repr(version, version.root), ", expected ", kLegacyProtocol);
  const pickle::Pickle info = next("system info");
  if (info.at(info.root).kind == pickle::Kind::Dict) {
    const pickle::Ref le = info.dict_get(info.root, "little_endian");
    GRASP_CHECK(le == pickle::kNoRef || info.at(le).kind != pickle::Kind::Bool || info.at(le).integer == 1, source,
                ": written on a big-endian machine; only little-endian files are read");
  }
  const pickle::Pickle object = next("object pickle");
  const pickle::Pickle keys = next("storage keys");
  const auto storages = torch_storages(object);
  const pickle::Value& list = keys.at(keys.root);
  GRASP_CHECK(list.kind == pickle::Kind::List || list.kind == pickle::Kind::Tuple, source,
              ": expected the list of storage keys after the object pickle, got ", pickle::repr(keys, keys.root));
  std::map<std::string, const uint8_t*> at;
  for (pickle::Ref k : list.items) {
    GRASP_CHECK(keys.at(k).kind == pickle::Kind::Str, source, ": a storage key is ", pickle::repr(keys, k),
                ", expected a string");
    const std::string& key = keys.at(k).text;
    const auto s = storages.find(key);
    GRASP_CHECK(s != storages.end(), source, ": the key list names storage '", key, "', which the pickle never uses");
    GRASP_CHECK(!at.count(key), source, ": the key list names storage '", key, "' twice");
    GRASP_CHECK(bytes.size() - pos >= 8, source, ": truncated: storage '", key, "' needs its 8-byte element count at byte ",
                pos, ", ", bytes.size() - pos, " bytes left");
    uint64_t count = 0;
    for (int i = 7; i >= 0; --i) count = (count << 8) | data[pos + static_cast<size_t>(i)];
    pos += 8;
    GRASP_CHECK(count == static_cast<uint64_t>(s->second.numel), source, ": storage '", key, "' holds ", count,
                " elements, the pickle declares ", s->second.numel);
    const uint64_t need = count * static_cast<uint64_t>(s->second.element_size);
    GRASP_CHECK(need <= bytes.size() - pos, source, ": truncated: storage '", key, "' needs ", need, " bytes at byte ", pos,
                ", ", bytes.size() - pos, " left");
    at[key] = data + pos;
    pos += static_cast<size_t>(need);
  }
  const TorchStorageBytes lookup = [&](const TorchStorage& s) {
    const auto it = at.find(s.key);
    GRASP_CHECK(it != at.end(), source, ": storage '", s.key, "' is missing from the key list (truncated stream?)");
    return it->second;
  };
  return finish(torch_state_dict(object, storages, lookup, max_tensor_bytes(bytes.size())), "legacy stream", source);
}

bool is_zip(const uint8_t* d, size_t n) { return n >= 4 && d[0] == 'P' && d[1] == 'K' && d[2] == 3 && d[3] == 4; }

}  // namespace

bool looks_like_torch_file(const uint8_t* d, size_t n) {
  if (is_zip(d, n)) return true;
  if (n < 2 || d[0] != 0x80) return false;
  size_t at = 2;
  if (n > at && d[at] == 0x95) at += 9;  // FRAME (protocol 4+)
  return n >= at + 12 && d[at] == 0x8a && d[at + 1] == 10 && std::memcmp(d + at + 2, kMagic, 10) == 0;
}

TorchFile parse_torch_file(const std::vector<uint8_t>& bytes, const std::string& source) {
  if (is_zip(bytes.data(), bytes.size())) return parse_zip(bytes, source);
  GRASP_CHECK(looks_like_torch_file(bytes.data(), bytes.size()), source,
              ": not a PyTorch file (expected a zip archive starting 'PK\\3\\4' or a legacy torch.save stream starting "
              "with its magic number, found the bytes ", first_bytes(bytes), ")");
  return parse_legacy(bytes, source);
}

namespace {
std::vector<uint8_t> read_all(const std::filesystem::path& path, const char* what) {
  std::error_code ec;
  GRASP_CHECK(std::filesystem::exists(path, ec), path.string(), ": no such ", what, did_you_mean_path(path));
  GRASP_CHECK(!std::filesystem::is_directory(path, ec), path.string(), ": is a folder, expected a ", what);
  std::ifstream in(path, std::ios::binary);
  GRASP_CHECK(in.good(), path.string(), ": cannot open ", what);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
}  // namespace

TorchFile read_torch_file(const std::filesystem::path& path) {
  return parse_torch_file(read_all(path, "PyTorch file"), path.string());
}

SafeTensorsFile to_safetensors(const TorchFile& file) {
  SafeTensorsFile out;
  out.tensors = file.tensors;
  out.source = file.source;
  std::string source = file.source;  // a path; JSON needs UTF-8
  if (!pickle::is_utf8(source))
    for (char& c : source) c = static_cast<unsigned char>(c) < 0x80 ? c : '?';
  out.metadata["source"] = source;
  out.metadata["class"] = file.root.substr(file.root.rfind('.') == std::string::npos ? 0 : file.root.rfind('.') + 1);
  out.metadata["container"] = "PyTorch " + file.container;
  return out;
}

SafeTensorsFile read_tensor_file(const std::filesystem::path& path) {
  const std::vector<uint8_t> bytes = read_all(path, "weights file");
  if (looks_like_torch_file(bytes.data(), bytes.size())) return to_safetensors(parse_torch_file(bytes, path.string()));
  // A safetensors file's JSON header starts at byte 8; anything else of a known kind is named.
  if (bytes.size() < 9 || bytes[8] != '{')
    if (const std::string kind = sniff_file_type(bytes.data(), bytes.size()); !kind.empty())
      GRASP_FAIL(path.string(), ": is ", kind, ", not a model checkpoint (expected a .safetensors file written by grasp, "
                 "or a PyTorch .pt/.pth file)");
  return parse_safetensors(bytes, path.string());
}

}  // namespace grasp
