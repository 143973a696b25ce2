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
// the sample offset (at the end of the settings); 3 the automatic search's
// budget and the optimiser's options by name after the positional ones
// (a row the option table gains needs no new version). A version 1 file
// still loads, with the paper's nearest bins and centred samples (what its
// scene was measured with); version 1 and 2 files with the budgets' defaults.
inline constexpr char kSceneMagic[] = "VOPTSCN3";     // 8 bytes, no NUL written
inline constexpr char kSceneMagicV2[] = "VOPTSCN2";   // read only
inline constexpr char kSceneMagicV1[] = "VOPTSCN1";   // read only
inline constexpr int kSceneVersion = 3;
// A timestep file's magic is its format's version too: 2 added the scene's
// name and a CRC-32C of the header (a .step copied from another scene is
// refused); a version 1 file still loads, unchecked against its scene.
inline constexpr char kTimestepMagic[] = "VOPTSTP2";
inline constexpr char kTimestepMagicV1[] = "VOPTSTP1";  // read only
inline constexpr int kTimestepVersion = 2;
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

// A timestep's file is its header (version 2: the scene's name first, the
// header's CRC-32C last) then the volume's floats.
std::string EncodeTimestepHeader(const std::string& scene, const TimestepMeta& meta, int64_t received_unix_ms,
                                 const engine::Volume& v);
struct TimestepRecord {
  std::string scene;  // version 2; empty for version 1
  TimestepMeta meta;
  int64_t received_unix_ms = 0;
  engine::Volume volume;
};
// DATA_LOSS naming `file` when damaged; version 2 also when the header's
// CRC differs or it names another scene than `scene` (the message names
// both). `version`: the file's format (its magic), 1 or kTimestepVersion.
engine::StatusOr<TimestepRecord> DecodeTimestep(std::span<const char> payload, const std::string& file,
                                                int version = kTimestepVersion, const std::string& scene = "");

}  // namespace vopt::core::detail
