// Telling common file types by their magic bytes.
#include "common/file_type.h"

#include <algorithm>
#include <cstring>

namespace grasp {

std::string sniff_file_type(const uint8_t* b, size_t n) {
  auto starts = [&](const char* magic, size_t len) { return n >= len && std::memcmp(b, magic, len) == 0; };
  if (n == 0) return "an empty file";
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "a PNG image";
  if (starts("\xff\xd8\xff", 3)) return "a JPEG image";
  if (starts("II*\0", 4) || starts("MM\0*", 4)) return "a TIFF image";
  if (starts("\x1f\x8b", 2)) return "a gzip archive";
  if (starts("PK\x03\x04", 4)) return "a zip archive";
  const size_t head = std::min<size_t>(n, 512);
  const bool text = std::all_of(b, b + head, [](uint8_t c) { return c == '\n' || c == '\r' || c == '\t' || (c >= 0x20 && c != 0x7f); });
  if (text) return "a text file";
  return "";
}

}  // namespace grasp
