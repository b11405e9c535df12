// Header sniffing for PNG, TIFF (classic and BigTIFF) and JPEG: width and height without decoding.
#include "common/image_header.h"

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "common/check.h"

namespace grasp {

namespace {

// The first `n` bytes of `file` (fewer when it is shorter).
std::vector<uint8_t> head(const std::filesystem::path& file, size_t n) {
  std::ifstream in(file, std::ios::binary);
  std::vector<uint8_t> b(n);
  in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(n));
  b.resize(static_cast<size_t>(std::max<std::streamsize>(0, in.gcount())));
  return b;
}

uint64_t be(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}
uint64_t le(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

std::optional<ImageDims> png_size(const std::vector<uint8_t>& b) {
  if (b.size() < 24 || std::memcmp(b.data() + 12, "IHDR", 4) != 0) return std::nullopt;
  return ImageDims{be(b.data() + 16, 4), be(b.data() + 20, 4)};
}

// TIFF: the ImageWidth (256) and ImageLength (257) entries of the first IFD, which may sit anywhere
// in the file (read with seeks, bounded).
std::optional<ImageDims> tiff_size(const std::filesystem::path& file, const std::vector<uint8_t>& b) {
  const bool little = b[0] == 'I';
  auto num = [&](const uint8_t* p, int n) { return little ? le(p, n) : be(p, n); };
  const uint64_t magic = num(b.data() + 2, 2);
  if (magic != 42 && magic != 43) return std::nullopt;
  const bool big = magic == 43;  // BigTIFF: 8-byte offsets and counts, 20-byte entries
  if (big && b.size() < 16) return std::nullopt;
  const uint64_t ifd = big ? num(b.data() + 8, 8) : num(b.data() + 4, 4);
  std::ifstream in(file, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(std::min<uint64_t>(ifd, uint64_t(1) << 62)));
  uint8_t count_bytes[8] = {};
  if (!in.read(reinterpret_cast<char*>(count_bytes), big ? 8 : 2)) return std::nullopt;
  const uint64_t entries = std::min<uint64_t>(num(count_bytes, big ? 8 : 2), 4096);
  const int entry_size = big ? 20 : 12;
  std::vector<uint8_t> e(static_cast<size_t>(entries) * entry_size);
  if (!in.read(reinterpret_cast<char*>(e.data()), static_cast<std::streamsize>(e.size()))) return std::nullopt;
  std::optional<uint64_t> width, height;
  for (uint64_t i = 0; i < entries; ++i) {
    const uint8_t* p = e.data() + i * entry_size;
    const uint64_t tag = num(p, 2), type = num(p + 2, 2);
    const uint8_t* value = p + (big ? 12 : 8);
    uint64_t v = 0;
    if (type == 3) v = num(value, 2);        // SHORT
    else if (type == 4) v = num(value, 4);   // LONG
    else if (type == 16) v = num(value, 8);  // LONG8 (BigTIFF)
    else continue;
    if (tag == 256) width = v;
    if (tag == 257) height = v;
  }
  if (!width || !height) return std::nullopt;
  return ImageDims{*width, *height};
}

// JPEG: walk the marker segments to the first start-of-frame (SOF0..SOF15 but DHT, JPG, DAC).
std::optional<ImageDims> jpeg_size(const std::filesystem::path& file) {
  const std::vector<uint8_t> b = head(file, size_t(1) << 20);  // SOF sits after the tables, within the first MiB
  size_t at = 2;
  while (at + 9 < b.size()) {
    if (b[at] != 0xFF) return std::nullopt;
    const uint8_t marker = b[at + 1];
    if (marker == 0xFF) { ++at; continue; }  // fill byte
    const uint64_t length = be(b.data() + at + 2, 2);
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
      return ImageDims{be(b.data() + at + 7, 2), be(b.data() + at + 5, 2)};
    if (length < 2) return std::nullopt;
    at += 2 + length;
  }
  return std::nullopt;
}

}  // namespace

std::optional<ImageDims> read_declared_image_size(const std::filesystem::path& file) {
  const std::vector<uint8_t> b = head(file, 24);
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (b.size() >= 8 && std::memcmp(b.data(), kPng, 8) == 0) return png_size(b);
  if (b.size() >= 8 && ((b[0] == 'I' && b[1] == 'I') || (b[0] == 'M' && b[1] == 'M'))) return tiff_size(file, b);
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return jpeg_size(file);
  return std::nullopt;
}

uint64_t max_image_pixels() {
  const char* v = std::getenv("GRASP_MAX_IMAGE_PIXELS");
  if (!v || !*v) return uint64_t(1) << 27;
  char* end = nullptr;
  const unsigned long long n = std::strtoull(v, &end, 10);
  GRASP_CHECK(*end == 0 && n > 0 && v[0] != '-', "GRASP_MAX_IMAGE_PIXELS: expected a positive integer, got '", v, "'");
  return n;
}

void check_image_size_before_decoding(const std::filesystem::path& file) {
  const std::optional<ImageDims> d = read_declared_image_size(file);
  if (!d) return;
  GRASP_CHECK(d->width > 0 && d->height > 0, file.string(), ": the header declares an empty image (", d->width, " x ",
              d->height, ")");
  const uint64_t cap = max_image_pixels();
  uint64_t pixels = 0;
  const bool overflow = __builtin_mul_overflow(d->width, d->height, &pixels);
  GRASP_CHECK(!overflow && pixels <= cap, file.string(), ": the header declares ", d->width, " x ", d->height,
              " pixels, more than the cap of ", cap, " (GRASP_MAX_IMAGE_PIXELS); refused before decoding");
}

}  // namespace grasp
