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
// A search's latency budget (pose_budget_ms, auto_budget_ms): at most an hour.
inline constexpr double kMaxPoseBudgetMs = 3600000;
// Best-N: at most this many distinct views in one answer (top).
inline constexpr int kMaxTopViews = 100;
// The automatic search's budget when the scene sets none (auto_budget_ms),
// per engine (engine::DefaultAutoBudgetMs). The CPU's (and the MPI
// engine's): a pose at least once a second at the defaults; the CUDA
// engine's: at least 5 a second and push-to-pose under 100 ms at 10 pushes
// a second on an H100 at 256^3/512^2 (docs/benchmarks.md, "The steering at
// the simulation's pace").
inline constexpr double kDefaultAutoBudgetMs = 500;
inline constexpr double kDefaultCudaAutoBudgetMs = 60;
// WatchBestView's rate (poses a second of a display track) and the longest
// transition between two published poses on it.
inline constexpr double kMaxWatchRateHz = 120;
inline constexpr double kMaxPacedTransitionS = 2.0;
// Evaluated views a scene caches for its current timestep.
inline constexpr size_t kViewCacheEntries = 65536;

}  // namespace vopt::engine
