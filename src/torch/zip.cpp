// Zip central directory and local headers, every offset and length checked against the file.
#include "torch/zip.h"

#include <algorithm>

#include "common/check.h"

namespace grasp {

namespace {

uint64_t le(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

constexpr uint32_t kEndSig = 0x06054b50, kZip64EndSig = 0x06064b50, kZip64LocatorSig = 0x07064b50;
constexpr uint32_t kCentralSig = 0x02014b50, kLocalSig = 0x04034b50;
constexpr size_t kEndSize = 22, kCentralSize = 46, kLocalSize = 30;

}  // namespace

uint32_t crc32(const uint8_t* data, size_t size) {
  static const auto table = [] {
    std::vector<uint32_t> t(256);
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

const ZipEntry* ZipArchive::find(const std::string& name) const {
  const auto it = index.find(name);
  return it == index.end() ? nullptr : &entries[it->second];
}

ZipArchive read_zip(const uint8_t* data, size_t size, const std::string& source) {
  // The end record: the last 22 bytes, or earlier when the archive has a comment (at most 65535 bytes).
  size_t end = SIZE_MAX;
  for (size_t back = 0; back <= 65535 && kEndSize + back <= size; ++back) {
    const size_t at = size - kEndSize - back;
    if (le(data + at, 4) == kEndSig && le(data + at + 20, 2) == back) {
      end = at;
      break;
    }
  }
  GRASP_CHECK(end != SIZE_MAX, source, ": truncated or not a zip archive: no end-of-central-directory record");
  const uint8_t* e = data + end;
  GRASP_CHECK(le(e + 4, 2) == 0 && le(e + 6, 2) == 0, source, ": split (multi-disk) zip archives are not supported");
  uint64_t count = le(e + 10, 2), dir_size = le(e + 12, 4), dir_offset = le(e + 16, 4);
  if (count == 0xFFFF || dir_size == 0xFFFFFFFF || dir_offset == 0xFFFFFFFF) {
    // zip64: the locator sits just before the end record and names the zip64 end record.
    GRASP_CHECK(end >= 20 && le(data + end - 20, 4) == kZip64LocatorSig, source,
                ": corrupt zip64 archive: the end record's fields overflow but no zip64 locator precedes it");
    const uint64_t at = le(data + end - 20 + 8, 8);
    GRASP_CHECK(at <= end - 20 && end - 20 - at >= 56 && le(data + at, 4) == kZip64EndSig, source,
                ": corrupt zip64 archive: no zip64 end record at byte ", at);
    const uint8_t* z = data + at;
    GRASP_CHECK(le(z + 16, 4) == 0 && le(z + 20, 4) == 0, source, ": split (multi-disk) zip archives are not supported");
    count = le(z + 32, 8);
    dir_size = le(z + 40, 8);
    dir_offset = le(z + 48, 8);
  }
  GRASP_CHECK(dir_offset <= end && dir_size <= end - dir_offset, source, ": truncated or corrupt zip archive: the central "
              "directory (", dir_size, " bytes at ", dir_offset, ") lies beyond the end record at byte ", end);
  GRASP_CHECK(count <= dir_size / kCentralSize, source, ": corrupt zip archive: ", count, " entries cannot fit in a ",
              dir_size, "-byte central directory");
  ZipArchive zip;
  zip.entries.reserve(static_cast<size_t>(count));
  uint64_t pos = dir_offset;
  const uint64_t dir_end = dir_offset + dir_size;
  for (uint64_t i = 0; i < count; ++i) {
    GRASP_CHECK(dir_end - pos >= kCentralSize && le(data + pos, 4) == kCentralSig, source,
                ": corrupt zip archive: central directory entry ", i, " of ", count, " at byte ", pos, " is not one");
    const uint8_t* c = data + pos;
    const uint64_t flags = le(c + 8, 2), method = le(c + 10, 2);
    const uint64_t name_len = le(c + 28, 2), extra_len = le(c + 30, 2), comment_len = le(c + 32, 2);
    GRASP_CHECK(dir_end - pos - kCentralSize >= name_len + extra_len + comment_len, source,
                ": corrupt zip archive: central directory entry ", i, " runs past the directory");
    ZipEntry entry;
    entry.name.assign(reinterpret_cast<const char*>(c + kCentralSize), static_cast<size_t>(name_len));
    entry.crc32 = static_cast<uint32_t>(le(c + 16, 4));
    uint64_t packed = le(c + 20, 4), size_field = le(c + 24, 4), local = le(c + 42, 4);
    // zip64 extended information (extra field 0x0001): the 64-bit values of the fields that read 0xFFFFFFFF.
    const uint8_t* x = c + kCentralSize + name_len;
    for (uint64_t k = 0; k + 4 <= extra_len;) {
      const uint64_t id = le(x + k, 2), len = le(x + k + 2, 2);
      GRASP_CHECK(k + 4 + len <= extra_len, source, ": corrupt zip archive: entry '", entry.name, "' has a broken extra field");
      if (id == 0x0001) {
        uint64_t f = k + 4;
        for (uint64_t* field : {&size_field, &packed, &local}) {
          if (*field != 0xFFFFFFFF) continue;
          GRASP_CHECK(f + 8 <= k + 4 + len, source, ": corrupt zip64 entry '", entry.name, "': its extra field is too short");
          *field = le(x + f, 8);
          f += 8;
        }
      }
      k += 4 + len;
    }
    GRASP_CHECK(!(flags & 1), source, ": entry '", entry.name, "' is encrypted; only plain stored entries are read");
    GRASP_CHECK(method == 0, source, ": entry '", entry.name, "' is compressed (method ", method,
                method == 8 ? ", deflate" : "", "); only stored (uncompressed) entries are read, as torch.save writes them");
    GRASP_CHECK(packed == size_field, source, ": corrupt zip archive: stored entry '", entry.name, "' has ", packed,
                " bytes packed but ", size_field, " unpacked");
    GRASP_CHECK(local <= size && size - local >= kLocalSize && le(data + local, 4) == kLocalSig, source,
                ": truncated or corrupt zip archive: no local header for '", entry.name, "' at byte ", local);
    const uint64_t lname = le(data + local + 26, 2), lextra = le(data + local + 28, 2);
    const uint64_t start = local + kLocalSize + lname + lextra;
    GRASP_CHECK(start <= size && size_field <= size - start, source, ": truncated zip archive: entry '", entry.name,
                "' needs ", size_field, " bytes at byte ", start, ", the file has ", size);
    GRASP_CHECK(lname == name_len && std::equal(c + kCentralSize, c + kCentralSize + name_len, data + local + kLocalSize),
                source, ": corrupt zip archive: the local header of '", entry.name, "' names another entry");
    GRASP_CHECK(zip.index.emplace(entry.name, zip.entries.size()).second, source, ": corrupt zip archive: the entry '", entry.name, "' appears twice");
    entry.data_offset = start;
    entry.size = size_field;
    zip.entries.push_back(std::move(entry));
    pos += kCentralSize + name_len + extra_len + comment_len;
  }
  return zip;
}

const uint8_t* zip_entry_data(const uint8_t* data, size_t size, const ZipEntry& entry, const std::string& source) {
  GRASP_CHECK(entry.data_offset <= size && entry.size <= size - entry.data_offset, source, ": entry '", entry.name,
              "' lies beyond the file");
  const uint8_t* p = data + entry.data_offset;
  const uint32_t crc = crc32(p, static_cast<size_t>(entry.size));
  GRASP_CHECK(crc == entry.crc32, source, ": corrupt zip archive: entry '", entry.name, "' has CRC-32 ", crc,
              ", its header says ", entry.crc32);
  return p;
}

std::vector<uint8_t> zip_entry_bytes(const uint8_t* data, size_t size, const ZipEntry& entry, const std::string& source) {
  const uint8_t* p = zip_entry_data(data, size, entry, source);
  return std::vector<uint8_t>(p, p + entry.size);
}

}  // namespace grasp
