// The payloads of the state files (detail/state_dir.h frames them): a
// scene's record (name, creation time, settings) and a timestep's (its
// metadata, geometry and values as the engine holds them). Field by field,
// fixed-width, host byte order; docs/service.md "Durable state" lists them.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "vopt/core/scene_core.h"
#include "vopt/core/scene_settings.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::core::detail {

// A scene file's magic is its format's version: 2 added the binning and
// the sample offset (at the end of the settings); a version 1 file still
// loads, with the paper's nearest bins and centred samples (what its scene
// was measured with).
inline constexpr char kSceneMagic[] = "VOPTSCN2";     // 8 bytes, no NUL written
inline constexpr char kSceneMagicV1[] = "VOPTSCN1";   // read only
inline constexpr int kSceneVersion = 2;
inline constexpr char kTimestepMagic[] = "VOPTSTP1";
inline constexpr char kSceneSuffix[] = ".scene";
inline constexpr char kTimestepSuffix[] = ".step";

struct SceneRecord {
  std::string name;
  int64_t created_unix_ms = 0;
  SceneSettings settings;
};

std::string EncodeScene(const SceneRecord& r);
// DATA_LOSS naming `file` when the payload is short,
// has trailing bytes, an unknown enum, or settings the core would refuse.
// `version`: the file's format (its magic), 1 or kSceneVersion.
engine::StatusOr<SceneRecord> DecodeScene(std::span<const char> payload, const std::string& file,
                                          int version = kSceneVersion);

// A timestep's file is its header then the volume's floats.
std::string EncodeTimestepHeader(const TimestepMeta& meta, int64_t received_unix_ms, const engine::Volume& v);
struct TimestepRecord {
  TimestepMeta meta;
  int64_t received_unix_ms = 0;
  engine::Volume volume;
};
engine::StatusOr<TimestepRecord> DecodeTimestep(std::span<const char> payload, const std::string& file);

}  // namespace vopt::core::detail
