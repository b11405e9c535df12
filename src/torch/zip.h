// A reader for zip archives held in memory, stored (uncompressed) entries only: what torch.save writes.
#pragma once
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace grasp {

struct ZipEntry {
  std::string name;
  uint64_t data_offset = 0;  // where the entry's bytes start in the archive
  uint64_t size = 0;
  uint32_t crc32 = 0;
};

struct ZipArchive {
  std::vector<ZipEntry> entries;  // in central-directory order
  std::map<std::string, size_t> index;  // name -> position in entries
  const ZipEntry* find(const std::string& name) const;  // nullptr when absent
};

// Reads the central directory (the end record, zip64 records when the 32-bit fields overflow) and
// each entry's local header. Throws grasp::Error naming `source` and the entry for: no end record (not a
// zip, or truncated), a split archive, a compressed or encrypted entry (one line: only stored entries
// are read), an entry or directory beyond the file, a name that differs between the two headers, a name twice.
ZipArchive read_zip(const uint8_t* data, size_t size, const std::string& source);

// The bytes of a stored entry; its CRC-32 checked (a mismatch throws naming the entry).
std::vector<uint8_t> zip_entry_bytes(const uint8_t* data, size_t size, const ZipEntry& entry, const std::string& source);
// The same check without a copy: a pointer into `data`.
const uint8_t* zip_entry_data(const uint8_t* data, size_t size, const ZipEntry& entry, const std::string& source);

uint32_t crc32(const uint8_t* data, size_t size);

}  // namespace grasp
