// LRU image cache implementation.
#include "data/image_cache.h"

namespace grasp::data {

std::shared_ptr<const DecodedImages> ImageCache::get(size_t key, const std::function<DecodedImages()>& decode) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = slots_.find(key);
    if (it != slots_.end()) {
      ++hits_;
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      return it->second.images;
    }
    ++misses_;
  }
  auto images = std::make_shared<const DecodedImages>(decode());
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = slots_.find(key);
  if (it != slots_.end()) return it->second.images;
  lru_.push_front(key);
  slots_[key] = Slot{images, lru_.begin()};
  bytes_ += images->bytes();
  evict_locked();
  return images;
}

void ImageCache::evict_locked() {
  // Keep at least the newest entry even when it alone exceeds the budget.
  while (capacity_ > 0 && bytes_ > capacity_ && lru_.size() > 1) {
    const size_t victim = lru_.back();
    lru_.pop_back();
    auto it = slots_.find(victim);
    bytes_ -= it->second.images->bytes();
    slots_.erase(it);
  }
}

void ImageCache::set_capacity(size_t capacity_bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  capacity_ = capacity_bytes;
  evict_locked();
}

void ImageCache::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  slots_.clear();
  lru_.clear();
  bytes_ = 0;
}

size_t ImageCache::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}
size_t ImageCache::entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return slots_.size();
}
size_t ImageCache::hits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}
size_t ImageCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

}  // namespace grasp::data
