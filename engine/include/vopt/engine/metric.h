// Host-side pieces of docs/spec.md shared by both engines: validation, the
// transfer-function table, the camera frame, the brick visibility used for
// empty-space skipping, and mutual information from integer counts.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "vopt/engine/engine.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::kernels {
struct CameraFrame;
struct MarchParams;
struct MiSums;
struct Rgba;
}  // namespace vopt::kernels

namespace vopt::engine {

// Dimensions, spacing, size, and the NaN policy (REJECT refuses NaN; +-Inf
// is always refused). Messages name the first offending node.
Status ValidateVolume(const Volume& volume, NanPolicy nan_policy);

// Fills the fields of a ResidentVolume that both engines share: dims,
// spacing, finite value range, NaN count, brick min/max.
void DescribeVolume(const Volume& volume, ResidentVolume* out);

// Every option of a ViewConfig against docs/spec.md's domains.
Status ValidateViewConfig(const ViewConfig& config);

// docs/spec.md §3: control points -> table (linear interpolation at m/(T-1),
// constant beyond the end points). Refuses x or components outside [0, 1],
// T < 2, density <= 0, no points.
StatusOr<TransferFunction> BuildTransferFunction(const TransferFunctionSpec& spec);

// The value range a view uses: the scene's pinned range, or the volume's.
struct ValueRange {
  double lo = 0.0, hi = 0.0;
};
ValueRange RangeInUse(const ResidentVolume& volume, const MetricOptions& metric);

// docs/spec.md §2 in double, rounded once to float.
kernels::CameraFrame MakeCameraFrame(const ResidentVolume& volume, const CameraOptions& camera,
                                     Pose pose);

// One flag per brick: 1 when a sample in it can have TF opacity > 0.
// Conservative by one table entry on each side to absorb float rounding.
std::vector<uint8_t> BrickVisibility(const BrickGrid& bricks, const TransferFunction& tf,
                                     const ValueRange& range);

// MarchParams::brick_skip from visibility flags: 0 for a visible brick, else
// min(kMaxBrickSkip, Chebyshev distance in bricks to the nearest visible one).
constexpr int kMaxBrickSkip = 32;
std::vector<uint8_t> BrickSkipDistances(const BrickGrid& bricks, const std::vector<uint8_t>& visible);

// The skip table a view configuration uses (visibility, then distances), or
// null when skipping does not apply (turned off, or count = ALL). Cached on
// the volume for the last (TF, range) asked for; thread-safe.
std::shared_ptr<const std::vector<uint8_t>> BrickSkipTable(const ResidentVolume& volume,
                                                           const ViewConfig& config);

// The tiles of a tiles_x x tiles_y grid (tile_w x tile_h pixels each,
// row-major indices) sorted by pixel distance from the image centre, nearest
// first, ties in row order. The camera looks at the volume's centre, so the
// central tiles hold the longest rays: a launch that starts them first ends
// sooner (the CUDA engine's centre order; tests/bench/launch_model).
std::vector<int> CentreFirstTileOrder(int tiles_x, int tiles_y, int tile_w, int tile_h);

// The CUDA kernel's pixel tile for a block of `threads` (256, 64 or 32):
// 16 wide for 256 threads, else 8; the height is threads / width.
constexpr int TileWidth(int threads) { return threads >= 256 ? 16 : 8; }

// Everything MarchRay needs except device pointers, which the engine sets:
// tf and brick_skip are left null.
kernels::MarchParams MakeMarchParams(const ResidentVolume& volume, const ViewConfig& config);

// docs/spec.md §5 from integer counts, in double, non-zero cells only.
MiResult ComputeMi(const JointHistogram& hist, Estimator estimator);
// Same, from a flat count array of value_bins x colour_bins. When cells is
// given it lists every non-zero cell in ascending order (the sum then runs in
// the same order as over the whole array, so the result is bit-identical)
// and only those are read.
MiResult ComputeMi(const uint64_t* counts, int value_bins, int colour_bins, Estimator estimator,
                   const std::vector<uint32_t>* cells = nullptr);
// The estimator's result from the sums of kernels/mi.h (how the CUDA engine,
// which sums on the device, finishes the same computation). These two read
// counts of NEAREST binning (kAuto is Miller-Madow there).
MiResult FinishMi(const kernels::MiSums& sums, Estimator estimator);

// What the engines call: the metric's estimator in effect and its binning
// (LINEAR counts are 2^24 per sample; `samples` reports samples).
MiResult ComputeMi(const uint64_t* counts, int value_bins, int colour_bins, const MetricOptions& metric,
                   const std::vector<uint32_t>* cells = nullptr);
MiResult FinishMi(const kernels::MiSums& sums, const MetricOptions& metric);

// docs/spec.md §3's image pixel from a ray's premultiplied (C, A): C over
// black with alpha 255, or under `transparent` the straight colour C / A
// (0 where A = 0) with alpha A, each round(255 clamp(x, 0, 1)).
void PixelRgba8(float r, float g, float b, float a, bool transparent, uint8_t* px);

// docs/spec.md §5 "Other metrics": the length of a view's count array
// (kernels::MetricLayout) under `metric`, 0 for data_colour_mi (nothing is
// counted beside the joint histogram then).
size_t MetricCountsSize(const MetricOptions& metric);
// Fills r's other metrics from a view's count array (MetricCountsSize
// entries) and r's joint-histogram entropies, and makes r->mi_bits the
// value of metric.view_metric. Does nothing under data_colour_mi.
void FinishViewMetrics(const uint64_t* counts, const MetricOptions& metric, MiResult* r);

// Counts one LINEAR sample adds in all: 64^4 (docs/spec.md §4).
inline constexpr uint64_t kLinearSampleWeight = uint64_t{1} << 24;

}  // namespace vopt::engine
