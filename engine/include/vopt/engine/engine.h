// The abstract engine: a CPU implementation (the reference) and a CUDA one,
// both built on the single definition of docs/spec.md in engine/kernels/.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <mutex>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

// Min and max of the finite values in each brick of brick_size^3 cells
// (nodes shared with the neighbouring bricks included). Bricks with no finite
// node hold min = +inf, max = -inf.
struct BrickGrid {
  // 4 cells a side up to 128 nodes along the longest axis, 8 above: finer
  // bricks skip more, but a ray then crosses more of them (measured in
  // docs/benchmarks.md).
  static int BrickSizeFor(int nx, int ny, int nz) { return std::max({nx, ny, nz}) <= 128 ? 4 : 8; }
  int brick_size = 8;  // a power of two
  int bnx = 0, bny = 0, bnz = 0;
  std::vector<float> min, max;
  size_t count() const { return static_cast<size_t>(bnx) * bny * bnz; }
};

// A timestep as an engine holds it: immutable once uploaded, shared by every
// query that runs on it, freed when the last one lets go.
class ResidentVolume {
 public:
  virtual ~ResidentVolume() = default;

  int nx = 0, ny = 0, nz = 0;
  float sx = 1.0f, sy = 1.0f, sz = 1.0f;
  double value_min = 0.0, value_max = 0.0;  // finite values only
  uint64_t nan_nodes = 0;
  BrickGrid bricks;
  size_t device_bytes = 0;  // memory the engine holds for it

  // The last skip table computed for this volume (BrickSkipTable in
  // metric.h): queries of one scene share a TF and range, so it is computed
  // once per timestep rather than once per batch.
  struct SkipCache {
    SkipCache() = default;
    SkipCache(const SkipCache&) {}  // a copied volume starts with no cache
    SkipCache& operator=(const SkipCache&) { return *this; }
    std::mutex mu;
    std::vector<std::array<float, 4>> tf;
    double lo = 0.0, hi = 0.0;
    std::shared_ptr<const std::vector<uint8_t>> table;
  };
  mutable SkipCache skip_cache;
};

struct EvalControl {
  // Polled between views (and between chunks of a view); true stops the
  // batch with CANCELLED.
  std::function<bool()> cancelled;
  // Called with (views done, views total) as a batch progresses.
  std::function<void(size_t, size_t)> progress;
  // Called between parts of a long call, from the calling thread with no
  // worker running (CPU: after each slab of about kYieldPixels pixels of a
  // render, or of a view's tiles; CUDA: never, a call is one launch): the
  // caller may lend the engine to other work there and return when it is
  // its turn again (core's engine turns). The call's state is kept.
  std::function<void()> yield;
};

// The pixels of work between two EvalControl::yield calls of the CPU engine
// (256^2: about 10 ms on two threads at the defaults). A batch of views of
// at most kWholeViewPixels pixels each (512^2) goes whole views to the
// workers, never yielding (its turn is its views: core's turn_views).
inline constexpr size_t kYieldPixels = size_t{1} << 16;
inline constexpr size_t kWholeViewPixels = size_t{1} << 18;

struct MemoryInfo {
  size_t total_bytes = 0;
  size_t free_bytes = 0;
  size_t resident_bytes = 0;  // held by this engine's volumes
};

enum class EngineKind { kAuto, kCpu, kCuda };
const char* ToString(EngineKind k);
StatusOr<EngineKind> ParseEngineKind(const std::string& s);

struct EngineOptions {
  int threads = 0;     // CPU: 0 = every hardware thread
  int device = 0;      // CUDA: device index
};

class Engine {
 public:
  virtual ~Engine() = default;

  virtual EngineKind kind() const = 0;
  // "cpu (2 threads)", "cuda:0 NVIDIA H100 80GB HBM3".
  virtual std::string description() const = 0;

  // Validates (NaN policy, finiteness, dimensions) and makes the volume
  // resident. Errors: INVALID_ARGUMENT for bad data, RESOURCE_EXHAUSTED
  // when it does not fit.
  virtual StatusOr<std::shared_ptr<const ResidentVolume>> Upload(const Volume& volume,
                                                                 NanPolicy nan_policy) = 0;

  // Same, but may take the volume's storage instead of copying it (the CPU
  // engine keeps volumes in host memory: a push then costs no copy). The
  // volume is left valid but unspecified.
  virtual StatusOr<std::shared_ptr<const ResidentVolume>> UploadOwned(Volume&& volume,
                                                                      NanPolicy nan_policy) {
    return Upload(volume, nan_policy);
  }

  // Hands back the host storage of a volume that nobody else holds any more
  // (the CPU engine's data), so a caller pushing timesteps of one size reuses
  // it instead of faulting in fresh memory for every push (buffers this large
  // bypass malloc's free lists). Empty when the engine keeps volumes
  // elsewhere or others still hold this one; the volume is released either way.
  virtual std::vector<float> ReclaimStorage(std::shared_ptr<const ResidentVolume>&& volume) {
    volume.reset();
    return {};
  }

  // Evaluates the metric of every pose (one batch). Results in pose order,
  // poses reported canonical.
  virtual StatusOr<std::vector<ViewResult>> EvaluateViews(const ResidentVolume& volume,
                                                          const ViewConfig& config,
                                                          std::span<const Pose> poses,
                                                          const EvalControl& control = {}) = 0;

  // The joint histogram of one view (tests, studies); fills *result too.
  virtual StatusOr<JointHistogram> ViewHistogram(const ResidentVolume& volume,
                                                 const ViewConfig& config, Pose pose,
                                                 ViewResult* result) = 0;

  // The rendered image of one pose (premultiplied colour over black).
  // control.cancelled is polled as the image is made (CPU: every band of
  // rows, a few ms of work; CUDA: before the launch and after it); true
  // gives CANCELLED. control.progress is not called.
  virtual StatusOr<Image> Render(const ResidentVolume& volume, const ViewConfig& config,
                                 Pose pose, const EvalControl& control = {}) = 0;

  virtual MemoryInfo Memory() const = 0;
};

// CPU: always available. CUDA: UNIMPLEMENTED when built without CUDA,
// UNAVAILABLE when no device is present. AUTO: CUDA when it can be had,
// else CPU (the fallback reason goes to *note when given).
StatusOr<std::unique_ptr<Engine>> CreateEngine(EngineKind kind, const EngineOptions& options = {},
                                               std::string* note = nullptr);

// True when this build contains the CUDA engine.
bool CudaCompiledIn();

}  // namespace vopt::engine
