// What the scene-core tests share: small scene settings (quick searches)
// and a timestep's metadata, and a fresh temporary directory.
#pragma once

#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <string>

#include "vopt/core/scene_core.h"
#include "vopt/core/scene_settings.h"

namespace vopt::testing {

// 32x32 images, 64 value bins, a 16-view scan and 30 evaluations.
inline core::SceneSettings SmallSettings(core::AutoSearch a = core::AutoSearch::kNever) {
  core::SceneSettings s = core::DefaultSceneSettings();
  s.view.camera.width = s.view.camera.height = 32;
  s.view.metric.value_bins = 64;
  s.optimiser.coarse_views = 16;
  s.optimiser.max_evals = 30;
  s.auto_search = a;
  return s;
}

inline core::TimestepMeta MetaOf(int64_t step, uint32_t crc) {
  core::TimestepMeta m;
  m.step = step;
  m.bytes = 4;
  m.crc32c = crc;
  return m;
}

// A new empty directory under the system's temporary one ("" on failure).
inline std::string MakeTempDir(const std::string& prefix) {
  std::string t = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
  return mkdtemp(t.data()) != nullptr ? t : "";
}

}  // namespace vopt::testing
