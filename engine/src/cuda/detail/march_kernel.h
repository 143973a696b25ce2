// The march kernel's launch interface (march_kernel.cu): one launch marches
// every ray of every view of a chunk (docs/gpu.md, "The kernel").
#pragma once

#include <cuda_runtime.h>

#include <cstddef>

#include "cuda/detail/cuda_common.h"
#include "kernels/march.h"
#include "kernels/view_metrics.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

// How counted samples reach the view's global histogram. The production
// engine launches kRun (kNone for Render); kGlobal and kShared are launched
// by the variants build only (VOPT_CUDA_HIST).
enum class Hist : int {
  kNone = 0,    // render-only variant (NullSink): the baseline of the ratio
  kGlobal = 1,  // one 64-bit global atomic per counted sample (naive)
  kRun = 2,     // runs of equal cells along the ray, one global atomic per run
  kShared = 3,  // runs, then a per-block shared-memory hash table, flushed once
};

// How a LINEAR-binning sample (docs/spec.md §4: up to 16 weighted cells)
// reaches the view's histogram under kRun: kernels::LinearRunSink's run
// sums, one global atomic per non-zero sum of a run, in a kernel instance of
// its own (so the NEAREST kernel keeps its registers) built for one of two
// occupancies. The production engine builds kDefaultLinearSink only; the
// variants build reads VOPT_CUDA_LINEAR (docs/gpu.md, "Variants").
enum class LinearSink : int {
  kRun128 = 0,   // 512 threads an SM (up to 128 registers; 96 used, no spill)
  kRun = 1,      // 1024 threads an SM (64 registers, 68 bytes spilled): the default up to 2026-12-24
  kNoFlush = 2,  // diagnostic: the run sums (LeanLinearRunSink), no histogram writes (counts wrong)
};
constexpr LinearSink kDefaultLinearSink = LinearSink::kRun128;

// Block shapes: 256 threads = a 16 x 16 pixel tile, 64 = 8 x 8, 32 = 8 x 4.
// A warp always covers 8 x 4 pixels. Small blocks let the block scheduler
// balance the tail of a launch of few views (rays differ in length).
constexpr int kBlockThreads = 256;  // the shared-table variant's block

// What a launch marches with. The defaults are the production engine's, and
// the only shape it launches (run length, 8 x 8 blocks, tiles nearest the
// image centre first); the variants build reads the others from
// VOPT_CUDA_HIST, VOPT_CUDA_BLOCK and VOPT_CUDA_ORDER.
struct MarchShape {
  Hist hist = Hist::kRun;
  LinearSink linear = kDefaultLinearSink;  // under binning = LINEAR
  int block_threads = 64;
  bool centre_first = true;  // tile order
  // Threads per block: 256 for the shared table.
  int threads() const { return hist == Hist::kShared ? kBlockThreads : block_threads; }
};

struct KernelArgs {
  kernels::MarchParams params;
  const kernels::CameraFrame* frames;  // one per view of the chunk
  unsigned long long* hist;      // views x cells
  size_t cells;
  int colour_bins;
  int tiles_x;
  const int* tile_order;         // tiles nearest the centre first; null: row order
  int first_tile;                // row order only: the launch's first tile (a band of rows)
  unsigned long long* stats;     // per view: marched, skipped
  float4* image;                 // Render only: width x height, else null
  // docs/spec.md §5 "Other metrics": views x layout.size() counts, or null
  // under data_colour_mi. Set, the launch is the run-length kernel of 64
  // threads a block whatever the shape says (the only one built with them).
  unsigned long long* metric_counts;
  kernels::MetricLayout layout;
};

// The sampler: the fast path's texture when `fast`, else
// kernels::TrilinearSampler on the device array.
struct MarchSampling {
  bool fast = false;
  cudaTextureObject_t tex = 0;
  kernels::TrilinearSampler exact{};
};

// Queues MarchKernel of `shape` on `stream`: grid (tiles, views) of
// shape.threads() threads a block. A shape this build has no kernel for is
// INTERNAL.
Status LaunchMarch(const MarchShape& shape, dim3 grid, const KernelArgs& a, const MarchSampling& s,
                   cudaStream_t stream);

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
