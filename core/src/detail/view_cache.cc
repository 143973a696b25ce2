#include "detail/view_cache.h"

#include <bit>

namespace vopt::core::detail {

ViewCache::PoseKey ViewCache::KeyOf(int width, int height, engine::Pose p) {
  const engine::Pose c = engine::CanonicalPose(p);
  return {width, height, std::bit_cast<uint64_t>(c.theta + 0.0), std::bit_cast<uint64_t>(c.phi + 0.0)};  // -0 is 0
}

void ViewCache::Key(uint64_t generation, uint64_t config_version, engine::ViewMetric metric) {
  const auto k = std::make_tuple(generation, config_version, metric);
  if (k == key_) return;
  key_ = k;
  map_.clear();
}

const engine::ViewResult* ViewCache::Find(int width, int height, engine::Pose p) const {
  if (capacity_ == 0) return nullptr;
  auto it = map_.find(KeyOf(width, height, p));
  return it == map_.end() ? nullptr : &it->second;
}

void ViewCache::Put(int width, int height, const engine::ViewResult& v) {
  if (capacity_ == 0) return;
  if (map_.size() >= capacity_) map_.clear();
  map_[KeyOf(width, height, v.pose)] = v;
}

}  // namespace vopt::core::detail
