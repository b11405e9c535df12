// Thread-safe memory cache of decoded images (decode once, share read-only), with an LRU byte budget.
#pragma once
#include <cstddef>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

namespace grasp::data {

// The decoded images of one dataset entry. Never modified once cached.
struct DecodedImages {
  cv::Mat rgb;    // [H, W, 3] uint8, RGB order
  cv::Mat depth;  // [H, W] float32, metres, every pixel valid (data/depth_validity.h)
  std::vector<std::string> warnings;  // what decoding changed: a converted colour format, filled depth pixels
  size_t bytes() const { return rgb.total() * rgb.elemSize() + depth.total() * depth.elemSize(); }
};

class ImageCache {
 public:
  // capacity_bytes = 0: unlimited.
  explicit ImageCache(size_t capacity_bytes = 0) : capacity_(capacity_bytes) {}

  // The cached images of `key`, decoding them with `decode` on a miss. Decoding runs outside the
  // lock, so several threads may decode different keys at once; a key decoded twice concurrently
  // keeps the first result. Exceptions from `decode` propagate and nothing is cached.
  std::shared_ptr<const DecodedImages> get(size_t key, const std::function<DecodedImages()>& decode);

  void set_capacity(size_t capacity_bytes);
  void clear();
  size_t bytes() const;
  size_t entries() const;
  size_t hits() const;
  size_t misses() const;

 private:
  struct Slot {
    std::shared_ptr<const DecodedImages> images;
    std::list<size_t>::iterator lru;
  };
  void evict_locked();

  mutable std::mutex mutex_;
  size_t capacity_ = 0, bytes_ = 0, hits_ = 0, misses_ = 0;
  std::unordered_map<size_t, Slot> slots_;
  std::list<size_t> lru_;  // front = most recently used
};

}  // namespace grasp::data
