#include "detail/view_cache.h"

#include <bit>

namespace vopt::core::detail {

ViewCache::PoseKey ViewCache::KeyOf(engine::Pose p) {
  const engine::Pose c = engine::CanonicalPose(p);
  return {std::bit_cast<uint64_t>(c.theta + 0.0), std::bit_cast<uint64_t>(c.phi + 0.0)};  // +0.0: -0 is 0
}

void ViewCache::Key(uint64_t generation, uint64_t config_version, int width, int height) {
  const auto k = std::make_tuple(generation, config_version, width, height);
  if (k == key_) return;
  key_ = k;
  map_.clear();
}

const engine::ViewResult* ViewCache::Find(engine::Pose p) const {
  if (capacity_ == 0) return nullptr;
  auto it = map_.find(KeyOf(p));
  return it == map_.end() ? nullptr : &it->second;
}

void ViewCache::Put(const engine::ViewResult& v) {
  if (capacity_ == 0) return;
  if (map_.size() >= capacity_) map_.clear();
  map_[KeyOf(v.pose)] = v;
}

}  // namespace vopt::core::detail
