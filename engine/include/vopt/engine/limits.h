// Every size limit and default of a query or a timestep, defined once and
// used by every layer (engine validation, the scene core, the wire
// conversion, the server's checks and the CLI's flags). docs/interface.md
// lists them.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vopt::engine {

// Image side of a view or a render, in pixels.
inline constexpr int kMaxImageSide = 16384;
// Poses in one EvaluateView request.
inline constexpr int kMaxEvaluatePoses = 100000;
// Views in one map (a grid's n_theta x n_phi, or a Fibonacci set).
inline constexpr int64_t kMaxMapViews = 1000000;
// Views of a reference scan (BestView.reference_views).
inline constexpr int kMaxReferenceViews = 1000000;
// Per-timestep results a scene keeps.
inline constexpr int kMaxHistorySize = 100000;
inline constexpr int kDefaultHistorySize = 64;
// Raw or float size of one timestep (server default of --max-volume-bytes).
inline constexpr uint64_t kDefaultMaxVolumeBytes = uint64_t{4} << 30;
// One PushTimestep chunk.
inline constexpr size_t kMaxChunkBytes = size_t{4} << 20;
// Scenes one server holds (default of --max-scenes).
inline constexpr int kDefaultMaxScenes = 64;
// Evaluated views a scene caches for its current timestep.
inline constexpr size_t kViewCacheEntries = 65536;

}  // namespace vopt::engine
