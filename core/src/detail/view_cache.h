// Evaluated views of a scene's current timestep under its current
// configuration, by exact pose: a map after a search, or a second client's
// identical query, costs nothing twice. Used from the scene's worker only.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <tuple>
#include <utility>

#include "vopt/engine/types.h"

namespace vopt::core::detail {

class ViewCache {
 public:
  explicit ViewCache(size_t capacity) : capacity_(capacity) {}

  // Entries of another key (timestep generation, config version) are
  // dropped first.
  void Key(uint64_t generation, uint64_t config_version, engine::ViewMetric metric);
  // By image size (a scan may run at its own) and exact canonical pose.
  const engine::ViewResult* Find(int width, int height, engine::Pose p) const;
  void Put(int width, int height, const engine::ViewResult& v);  // a full cache starts over
  size_t size() const { return map_.size(); }

 private:
  struct PoseKey {
    int width, height;
    uint64_t theta, phi;
    bool operator==(const PoseKey&) const = default;
  };
  struct Hash {
    size_t operator()(const PoseKey& k) const {
      return (k.theta * 0x9E3779B97F4A7C15ull ^ (k.phi + (k.theta >> 7))) + static_cast<size_t>(k.width) * 31 + k.height;
    }
  };
  static PoseKey KeyOf(int width, int height, engine::Pose p);

  size_t capacity_;
  std::tuple<uint64_t, uint64_t, engine::ViewMetric> key_{~0ull, ~0ull, engine::ViewMetric::kDataColourMi};
  std::unordered_map<PoseKey, engine::ViewResult, Hash> map_;
};

}  // namespace vopt::core::detail
