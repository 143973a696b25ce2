// The CUDA engine: docs/spec.md's single pass (ray, box, march, sample, TF,
// opacity, compositing, joint histogram) as one kernel over many views, built
// from the same engine/kernels/ definitions as the CPU engine. See
// docs/gpu.md for the design and the measurements.
#include "cuda/cuda_engine.h"

#include <cuda_runtime.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <mutex>
#include <string>
#include <vector>

#include "kernels/march.h"
#include "kernels/mi.h"
#include "vopt/engine/metric.h"

namespace vopt::engine {

// Kernel time of the last EvaluateViews batch (all chunks), for the
// benchmark's kernel-only ratios. Weak-linked from tests/bench/gpu_bench.cc.
extern "C" double vopt_cuda_last_kernel_ms();
extern "C" const char* vopt_cuda_last_variant();

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

std::atomic<double> g_last_kernel_ms{0.0};
std::atomic<const char*> g_last_variant{"none"};

Status CudaError(cudaError_t e, const char* what) {
  const StatusCode code = e == cudaErrorMemoryAllocation ? StatusCode::kResourceExhausted
                                                         : StatusCode::kInternal;
  return Status(code, std::string("cuda: ") + what + ": " + cudaGetErrorName(e) + " (" +
                          cudaGetErrorString(e) + ")");
}

#define VOPT_CUDA(expr)                                  \
  do {                                                   \
    const cudaError_t vopt_e_ = (expr);                  \
    if (vopt_e_ != cudaSuccess) return CudaError(vopt_e_, #expr); \
  } while (0)

std::string Gib(double bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f GiB", bytes / (1024.0 * 1024.0 * 1024.0));
  return buf;
}

// ---------------------------------------------------------------------------
// Device side.

using kernels::CameraFrame;
using kernels::MarchParams;
using kernels::Ray;
using kernels::RayOutcome;

// Hardware-filtered sampling (docs/spec.md's fast path): texel centres at g + 0.5,
// clamp addressing equals docs/spec.md §1's clamp into the box.
struct TexSampler {
  cudaTextureObject_t tex;
  __host__ __device__ float operator()(float gx, float gy, float gz) const {
#ifdef __CUDA_ARCH__
    return tex3D<float>(tex, gx + 0.5f, gy + 0.5f, gz + 0.5f);
#else
    return 0.0f;
#endif
  }
};

// How counted samples reach the view's global histogram.
enum class Hist : int {
  kNone = 0,    // render-only variant (NullSink): the baseline of the ratio
  kGlobal = 1,  // one 64-bit global atomic per counted sample (naive)
  kRun = 2,     // runs of equal cells along the ray, one global atomic per run
  kShared = 3,  // runs, then a per-block shared-memory hash table, flushed once
};

// Block shapes: 256 threads = a 16 x 16 pixel tile, 64 = 8 x 8, 32 = 8 x 4.
// A warp always covers 8 x 4 pixels. Small blocks let the block scheduler
// balance the tail of a launch of few views (rays differ in length).
constexpr int kBlockThreads = 256;  // the shared-table variant's block
template <int kThreads>
struct TileShape {
  static constexpr int w = TileWidth(kThreads);
  static constexpr int h = kThreads / w;
};
constexpr int kThreadsPerSm = 1024;  // 64 registers per thread
constexpr int kHashSlots = 2048;    // per block: 16 KiB of keys + counts
constexpr int kHashProbes = 32;

struct GlobalSink {
  unsigned long long* counts;
  int colour_bins;
  __device__ void Count(int x, int y) {
    atomicAdd(counts + static_cast<size_t>(x) * colour_bins + y, 1ull);
  }
};

// RunLengthSink targets: the view's global histogram, or the block's table.
struct GlobalTarget {
  unsigned long long* counts;
  __device__ void Add(unsigned cell, unsigned n) {
    atomicAdd(counts + cell, static_cast<unsigned long long>(n));
  }
};

// Open-addressing table of (cell + 1 -> count) in shared memory. Keys only
// ever go from 0 to a cell, so a stale read of 0 is settled by the CAS.
struct SharedTable {
  unsigned* keys;
  unsigned* vals;
  unsigned long long* counts;  // the view's global histogram (overflow, flush)

  __device__ void Add(unsigned cell, unsigned n) {
    const unsigned key = cell + 1u;
    unsigned h = (cell * 2654435761u) >> (32 - 11);  // log2(kHashSlots) = 11
    for (int probe = 0; probe < kHashProbes; ++probe) {
      unsigned k = reinterpret_cast<volatile unsigned*>(keys)[h];
      if (k == 0u) {
        k = atomicCAS(keys + h, 0u, key);
        if (k == 0u) k = key;
      }
      if (k == key) {
        atomicAdd(vals + h, n);
        return;
      }
      h = (h + 1u) & (kHashSlots - 1);
    }
    atomicAdd(counts + cell, static_cast<unsigned long long>(n));  // table full here
  }
};


struct KernelArgs {
  MarchParams params;
  const CameraFrame* frames;     // one per view of the chunk
  unsigned long long* hist;      // views x cells
  size_t cells;
  int colour_bins;
  int tiles_x;
  const int* tile_order;         // tiles nearest the centre first; null: row order
  unsigned long long* stats;     // per view: marched, skipped
  float4* image;                 // Render only: width x height, else null
};

__device__ __forceinline__ unsigned long long WarpSum(unsigned long long v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  return v;
}

template <class Sampler, Hist kHist, int kThreads>
__global__ void __launch_bounds__(kThreads, kThreadsPerSm / kThreads)
    MarchKernel(KernelArgs a, Sampler sampler) {
  static_assert(kHist != Hist::kShared || kThreads == kBlockThreads);
  using Tile = TileShape<kThreads>;
  __shared__ unsigned s_keys[kHist == Hist::kShared ? kHashSlots : 1];
  __shared__ unsigned s_vals[kHist == Hist::kShared ? kHashSlots : 1];
  // Row order: block (x, y) is tile x of view y. Centre-first: the blocks in
  // launch order take every view's first tile, then every view's second...
  int view = blockIdx.y, tile = blockIdx.x;
  if (a.tile_order != nullptr) {
    const size_t linear = static_cast<size_t>(blockIdx.y) * gridDim.x + blockIdx.x;
    view = static_cast<int>(linear % gridDim.y);
    tile = a.tile_order[linear / gridDim.y];
  }
  const CameraFrame& f = a.frames[view];
  unsigned long long* hist = a.hist + static_cast<size_t>(view) * a.cells;
  const int tid = threadIdx.x;
  if constexpr (kHist == Hist::kShared) {
    for (int s = tid; s < kHashSlots; s += kBlockThreads) {
      s_keys[s] = 0u;
      s_vals[s] = 0u;
    }
    __syncthreads();
  }
  // A warp covers 8 x 4 pixels of the tile.
  const int warp = tid >> 5, lane = tid & 31;
  constexpr int kWarpsPerRow = Tile::w / 8;
  const int tx = tile % a.tiles_x, ty = tile / a.tiles_x;
  const int i = tx * Tile::w + (warp % kWarpsPerRow) * 8 + (lane & 7);
  const int j = ty * Tile::h + (warp / kWarpsPerRow) * 4 + (lane >> 3);
  unsigned marched = 0, skipped = 0;
  if (i < f.width && j < f.height) {
    const Ray ray = kernels::PixelRay(f, i, j);
    RayOutcome o;
    if constexpr (kHist == Hist::kNone) {
      kernels::NullSink sink;
      o = kernels::MarchRay(a.params, sampler, ray, sink);
    } else if constexpr (kHist == Hist::kGlobal) {
      GlobalSink sink{hist, a.colour_bins};
      o = kernels::MarchRay(a.params, sampler, ray, sink);
    } else if constexpr (kHist == Hist::kRun) {
      kernels::RunLengthSink<GlobalTarget, unsigned> sink{{hist}, a.colour_bins};
      o = kernels::MarchRay(a.params, sampler, ray, sink);
      sink.Flush();
    } else {
      kernels::RunLengthSink<SharedTable, unsigned> sink{{s_keys, s_vals, hist}, a.colour_bins};
      o = kernels::MarchRay(a.params, sampler, ray, sink);
      sink.Flush();
    }
    marched = o.marched;
    skipped = o.skipped;
    if (a.image != nullptr) a.image[static_cast<size_t>(j) * f.width + i] = make_float4(o.r, o.g, o.b, o.a);
  }
  if constexpr (kHist == Hist::kShared) {
    __syncthreads();
    for (int s = tid; s < kHashSlots; s += kBlockThreads) {
      const unsigned k = s_keys[s];
      if (k != 0u) atomicAdd(hist + (k - 1u), static_cast<unsigned long long>(s_vals[s]));
    }
  }
  const unsigned long long m = WarpSum(marched), k = WarpSum(skipped);
  if (lane == 0 && (m | k) != 0) {
    atomicAdd(a.stats + 2 * view, m);
    atomicAdd(a.stats + 2 * view + 1, k);
  }
}

// MI on the device, in kernels/mi.h's order (so the bits equal the CPU
// engine's): three launches over the chunk's dense histograms, grid
// (column blocks, row tiles, views) for the first two.
constexpr int kMiColumns = 256;   // columns per block of the tile kernels
constexpr int kMiThreads = 256;   // threads of the per-view sums kernel
using kernels::kMiTileRows;

struct MiScratch {
  unsigned long long* jx;      // views x value_bins
  unsigned long long* jy;      // views x colour_bins
  unsigned long long* totals;  // views x {N, Kxy}
  double* mi;                  // views x partials (tile * colour_bins + column)
  double* hxy;
  size_t partials;
};

// Integer marginals, N and Kxy: exact, so atomics in any order are fine.
__global__ void __launch_bounds__(kMiColumns)
    MarginalsKernel(const unsigned long long* __restrict__ hist, int vb, int cb, MiScratch m) {
  const int view = blockIdx.z, x0 = blockIdx.y * kMiTileRows;
  const int y = blockIdx.x * kMiColumns + threadIdx.x;
  const unsigned long long* h = hist + static_cast<size_t>(view) * vb * cb;
  const int warp = threadIdx.x >> 5, lane = threadIdx.x & 31;
  __shared__ unsigned long long row_part[kMiColumns / 32][kMiTileRows];
  unsigned long long column = 0, occupied = 0;
  for (int r = 0; r < kMiTileRows; ++r) {
    const int x = x0 + r;
    const unsigned long long c = (x < vb && y < cb) ? h[static_cast<size_t>(x) * cb + y] : 0ull;
    column += c;
    occupied += c != 0ull;
    unsigned long long row = 0;
    if (__any_sync(0xffffffffu, c != 0ull)) row = WarpSum(c);
    if (lane == 0) row_part[warp][r] = row;
  }
  __syncthreads();
  if (threadIdx.x < kMiTileRows && x0 + static_cast<int>(threadIdx.x) < vb) {
    unsigned long long row = 0;
    for (int w = 0; w < kMiColumns / 32; ++w) row += row_part[w][threadIdx.x];
    if (row != 0ull) atomicAdd(m.jx + static_cast<size_t>(view) * vb + x0 + threadIdx.x, row);
  }
  if (y < cb && column != 0ull) atomicAdd(m.jy + static_cast<size_t>(view) * cb + y, column);
  column = WarpSum(column);
  occupied = WarpSum(occupied);
  if (lane == 0 && column != 0ull) {
    atomicAdd(m.totals + 2 * view, column);
    atomicAdd(m.totals + 2 * view + 1, occupied);
  }
}

// One thread per (tile, column): that column's cell terms in ascending row.
__global__ void __launch_bounds__(kMiColumns)
    CellTermsKernel(const unsigned long long* __restrict__ hist, int vb, int cb, MiScratch m) {
  const int view = blockIdx.z, tile = blockIdx.y, x0 = tile * kMiTileRows;
  const int y = blockIdx.x * kMiColumns + threadIdx.x;
  __shared__ unsigned long long s_jx[kMiTileRows];
  if (threadIdx.x < kMiTileRows) {
    const int x = x0 + threadIdx.x;
    s_jx[threadIdx.x] = x < vb ? m.jx[static_cast<size_t>(view) * vb + x] : 0ull;
  }
  __syncthreads();
  const unsigned long long n = m.totals[2 * view];
  if (y >= cb || n == 0ull) return;
  const unsigned long long* h = hist + static_cast<size_t>(view) * vb * cb;
  const unsigned long long column = m.jy[static_cast<size_t>(view) * cb + y];
  double mi = 0.0, hxy = 0.0;
  if (column != 0ull) {
    const int rows = min(kMiTileRows, vb - x0);
    for (int r = 0; r < rows; ++r) {
      const unsigned long long c = h[static_cast<size_t>(x0 + r) * cb + y];
      if (c == 0ull) continue;
      mi = mi + kernels::MiCellTerm(c, s_jx[r], column, n);
      hxy = hxy + kernels::EntropyTerm(c, n);
    }
  }
  const size_t i = static_cast<size_t>(view) * m.partials + static_cast<size_t>(tile) * cb + y;
  m.mi[i] = mi;
  m.hxy[i] = hxy;
}

// kernels::PairwiseSum of term(0..len-1) across the block: one aligned
// power-of-two run per thread, then a tree across threads.
template <class Term>
__device__ double BlockPairwiseSum(size_t len, Term term, double* red) {
  size_t padded = 1;
  while (padded < len) padded <<= 1;
  const size_t run = padded > kMiThreads ? padded / kMiThreads : 1;
  kernels::PairwiseSum s;
  const size_t first = threadIdx.x * run;
  for (size_t i = first; i < first + run && i < len; ++i) s.Add(term(i));
  red[threadIdx.x] = s.Total();
  __syncthreads();
  for (int stride = 1; stride < kMiThreads; stride *= 2) {
    if ((threadIdx.x & (2 * stride - 1)) == 0) red[threadIdx.x] = red[threadIdx.x] + red[threadIdx.x + stride];
    __syncthreads();
  }
  const double total = red[0];
  __syncthreads();  // red is reused by the next sum
  return total;
}

template <class Pred>
__device__ unsigned long long BlockCount(size_t len, Pred pred, unsigned long long* shared_count) {
  if (threadIdx.x == 0) *shared_count = 0;
  __syncthreads();
  unsigned long long mine = 0;
  for (size_t i = threadIdx.x; i < len; i += kMiThreads) mine += pred(i) ? 1 : 0;
  atomicAdd(shared_count, mine);
  __syncthreads();
  const unsigned long long total = *shared_count;
  __syncthreads();
  return total;
}

// One block per view: the four pairwise sums and Kx, Ky.
__global__ void __launch_bounds__(kMiThreads)
    MiSumsKernel(int vb, int cb, MiScratch m, kernels::MiSums* out) {
  const int view = blockIdx.x;
  __shared__ double red[kMiThreads];
  __shared__ unsigned long long count;
  kernels::MiSums r{};
  r.samples = m.totals[2 * view];
  r.occupied_cells = m.totals[2 * view + 1];
  if (r.samples != 0ull) {
    const unsigned long long n = r.samples;
    const unsigned long long* jx = m.jx + static_cast<size_t>(view) * vb;
    const unsigned long long* jy = m.jy + static_cast<size_t>(view) * cb;
    const double* mi = m.mi + static_cast<size_t>(view) * m.partials;
    const double* hxy = m.hxy + static_cast<size_t>(view) * m.partials;
    r.mi = BlockPairwiseSum(m.partials, [&](size_t i) { return mi[i]; }, red);
    r.h_xy = BlockPairwiseSum(m.partials, [&](size_t i) { return hxy[i]; }, red);
    r.h_x = BlockPairwiseSum(static_cast<size_t>(vb), [&](size_t i) {
      return jx[i] != 0ull ? kernels::EntropyTerm(jx[i], n) : 0.0;
    }, red);
    r.h_y = BlockPairwiseSum(static_cast<size_t>(cb), [&](size_t i) {
      return jy[i] != 0ull ? kernels::EntropyTerm(jy[i], n) : 0.0;
    }, red);
    r.occupied_x = BlockCount(static_cast<size_t>(vb), [&](size_t i) { return jx[i] != 0ull; }, &count);
    r.occupied_y = BlockCount(static_cast<size_t>(cb), [&](size_t i) { return jy[i] != 0ull; }, &count);
  }
  if (threadIdx.x == 0) out[view] = r;
}

// ---------------------------------------------------------------------------
// Host side.

// Device buffers that die with the last volume or engine that uses them.
struct DeviceContext {
  int device = 0;
  std::atomic<size_t> resident_bytes{0};
};

class CudaVolume : public ResidentVolume {
 public:
  ~CudaVolume() override {
    cudaSetDevice(ctx->device);
    if (tex != 0) cudaDestroyTextureObject(tex);
    if (array != nullptr) cudaFreeArray(array);
    if (data != nullptr) cudaFree(data);
    ctx->resident_bytes -= device_bytes + tex_bytes;
  }
  std::shared_ptr<DeviceContext> ctx;
  uint64_t id = 0;
  float* data = nullptr;
  // The fast path's texture, made on first use.
  mutable std::mutex tex_mu;
  mutable cudaArray_t array = nullptr;
  mutable cudaTextureObject_t tex = 0;
  mutable size_t tex_bytes = 0;
};

// A grow-only buffer in device memory or, with kPinned, page-locked host
// memory (the staging side of async copies).
template <class T, bool kPinned>
struct CudaBuffer {
  T* ptr = nullptr;
  size_t n = 0;
  ~CudaBuffer() { Release(); }
  void Release() {
    if (ptr != nullptr) kPinned ? cudaFreeHost(ptr) : cudaFree(ptr);
    ptr = nullptr;
    n = 0;
  }
  Status Reserve(size_t want) {
    if (want <= n) return Status::Ok();
    Release();
    void* p = nullptr;
    if constexpr (kPinned) {
      VOPT_CUDA(cudaMallocHost(&p, want * sizeof(T)));
    } else {
      VOPT_CUDA(cudaMalloc(&p, want * sizeof(T)));
    }
    ptr = static_cast<T*>(p);
    n = want;
    return Status::Ok();
  }
};
template <class T>
using DeviceBuffer = CudaBuffer<T, false>;
template <class T>
using PinnedBuffer = CudaBuffer<T, true>;

std::atomic<uint64_t> g_next_volume_id{1};

// One of `choices` from the diagnostic variable `name`; index 0 (the
// default) when it is unset or empty. Any other value is refused, so a typo
// never measures the default under another name.
StatusOr<int> EnvChoice(const char* name, std::initializer_list<const char*> choices) {
  const char* e = std::getenv(name);
  if (e == nullptr || *e == '\0') return 0;
  std::string allowed;
  int k = 0;
  for (const char* c : choices) {
    if (std::strcmp(e, c) == 0) return k;
    allowed += (k == 0 ? "" : k + 1 == static_cast<int>(choices.size()) ? " or " : ", ") + std::string(c);
    ++k;
  }
  return InvalidArgument(std::string(name) + "=" + e + " invalid: expected " + allowed);
}

// Kernel variants by environment (VOPT_CUDA_HIST, _BLOCK, _ORDER). Defaults
// from run 4 (H100, a5211a1): `run` with 8x8 blocks in centre-first order
// passed the GPU conformance suite and was the fastest at 256^3 / 512^2 in
// batches (0.265 ms per view on synth256 against 0.293 for shared/256/row)
// and in the best-view search (32.5 against 40.4 ms on synth256, 19.7
// against 41.2 on ironprot-up256). The others stay for measurement.
Status VariantFromEnv(Hist* hist, int* block_threads, bool* centre_first) {
  constexpr Hist kHists[] = {Hist::kRun, Hist::kShared, Hist::kGlobal, Hist::kNone};
  VOPT_ASSIGN_OR_RETURN(const int h, EnvChoice("VOPT_CUDA_HIST", {"run", "shared", "global", "none"}));
  constexpr int kBlocks[] = {64, 32, 256};
  VOPT_ASSIGN_OR_RETURN(const int b, EnvChoice("VOPT_CUDA_BLOCK", {"64", "32", "256"}));
  VOPT_ASSIGN_OR_RETURN(const int o, EnvChoice("VOPT_CUDA_ORDER", {"centre", "row"}));
  *hist = kHists[h];
  *block_threads = kBlocks[b];
  *centre_first = o == 0;
  return Status::Ok();
}

const char* VariantName(Hist h) {
  switch (h) {
    case Hist::kNone: return "none";
    case Hist::kGlobal: return "global";
    case Hist::kRun: return "run";
    case Hist::kShared: return "shared";
  }
  return "?";
}

class CudaEngine : public Engine {
 public:
  CudaEngine(std::shared_ptr<DeviceContext> ctx, std::string name)
      : ctx_(std::move(ctx)), name_(std::move(name)) {}

  ~CudaEngine() override {
    cudaSetDevice(ctx_->device);
    if (stream_ != nullptr) cudaStreamDestroy(stream_);
    if (start_ != nullptr) cudaEventDestroy(start_);
    if (stop_ != nullptr) cudaEventDestroy(stop_);
  }

  Status Init() {
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    VOPT_CUDA(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    VOPT_CUDA(cudaEventCreate(&start_));
    VOPT_CUDA(cudaEventCreate(&stop_));
    return Status::Ok();
  }

  EngineKind kind() const override { return EngineKind::kCuda; }
  std::string description() const override {
    return "cuda:" + std::to_string(ctx_->device) + " " + name_;
  }

  StatusOr<std::shared_ptr<const ResidentVolume>> Upload(const Volume& volume,
                                                         NanPolicy nan_policy) override {
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    // Refuse by size before looking at the data: a volume that cannot fit
    // is refused without a pass over it.
    if (volume.nx >= 2 && volume.ny >= 2 && volume.nz >= 2) {
      const size_t need = volume.voxel_count() * sizeof(float);
      size_t free_b = 0, total_b = 0;
      VOPT_CUDA(cudaMemGetInfo(&free_b, &total_b));
      const size_t reserve = 256ull << 20;  // histogram workspace and headroom
      if (need + reserve > free_b) {
        return ResourceExhausted(
            "volume " + std::to_string(volume.nx) + "x" + std::to_string(volume.ny) + "x" +
            std::to_string(volume.nz) + " needs " + Gib(static_cast<double>(need)) +
            " of device memory (plus " + Gib(static_cast<double>(reserve)) +
            " workspace); " + Gib(static_cast<double>(free_b)) + " of " +
            Gib(static_cast<double>(total_b)) + " free on " + description());
      }
    }
    VOPT_RETURN_IF_ERROR(ValidateVolume(volume, nan_policy));
    auto v = std::make_shared<CudaVolume>();
    v->ctx = ctx_;
    v->id = g_next_volume_id.fetch_add(1);
    DescribeVolume(volume, v.get());
    const size_t bytes = volume.voxel_count() * sizeof(float);
    const cudaError_t e = cudaMalloc(&v->data, bytes);
    if (e != cudaSuccess) {
      v->data = nullptr;
      cudaGetLastError();
      return ResourceExhausted("volume of " + Gib(static_cast<double>(bytes)) +
                               " could not be allocated on " + description() + ": " +
                               cudaGetErrorString(e));
    }
    v->device_bytes = bytes;
    ctx_->resident_bytes += bytes;
    VOPT_CUDA(cudaMemcpy(v->data, volume.data.data(), bytes, cudaMemcpyHostToDevice));
    // From pageable memory cudaMemcpy may return before its DMA lands, and
    // the queries' stream does not wait for the legacy stream: wait here.
    VOPT_CUDA(cudaStreamSynchronize(cudaStreamLegacy));
    return std::shared_ptr<const ResidentVolume>(std::move(v));
  }

  StatusOr<std::vector<ViewResult>> EvaluateViews(const ResidentVolume& volume,
                                                  const ViewConfig& config,
                                                  std::span<const Pose> poses,
                                                  const EvalControl& control) override {
    VOPT_ASSIGN_OR_RETURN(const CudaVolume* v, AsCuda(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    std::vector<ViewResult> results(poses.size());
    if (poses.empty()) return results;
    std::lock_guard<std::mutex> lock(mu_);
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    const auto t_start = Clock::now();
    Prepared p;
    VOPT_RETURN_IF_ERROR(Prepare(*v, config, &p));
    std::vector<Pose> canon(poses.size());
    for (size_t k = 0; k < poses.size(); ++k) canon[k] = CanonicalPose(poses[k]);
    const size_t per_chunk = ViewsPerChunk(p.cells);
    double kernel_ms = 0.0;
    for (size_t first = 0; first < poses.size(); first += per_chunk) {
      if (control.cancelled && control.cancelled()) {
        return Cancelled("evaluation cancelled after " + std::to_string(first) + " of " +
                         std::to_string(poses.size()) + " views");
      }
      const size_t n = std::min(per_chunk, poses.size() - first);
      VOPT_RETURN_IF_ERROR(RunChunk(*v, config, p, std::span(canon).subspan(first, n), nullptr));
      VOPT_RETURN_IF_ERROR(Collect(config, p, n, &results[first]));
      float ms = 0.0f;
      VOPT_RETURN_IF_ERROR(KernelMs(&ms));
      kernel_ms += ms;
      for (size_t k = 0; k < n; ++k) results[first + k].pose = canon[first + k];
      if (control.progress) control.progress(first + n, poses.size());
    }
    const double share = MsSince(t_start) / static_cast<double>(poses.size());
    for (auto& r : results) r.elapsed_ms = share;
    g_last_kernel_ms = kernel_ms;
    g_last_variant = VariantName(p.hist);
    return results;
  }

  StatusOr<JointHistogram> ViewHistogram(const ResidentVolume& volume, const ViewConfig& config,
                                         Pose pose, ViewResult* result) override {
    VOPT_ASSIGN_OR_RETURN(const CudaVolume* v, AsCuda(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    std::lock_guard<std::mutex> lock(mu_);
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    const auto t = Clock::now();
    Prepared p;
    VOPT_RETURN_IF_ERROR(Prepare(*v, config, &p));
    if (p.hist == Hist::kNone) p.hist = Hist::kRun;  // this call's point is the counts
    const Pose canon = CanonicalPose(pose);
    VOPT_RETURN_IF_ERROR(RunChunk(*v, config, p, std::span(&canon, 1), nullptr));
    JointHistogram h;
    h.value_bins = config.metric.value_bins;
    h.colour_bins = p.colour_bins;
    h.counts.resize(p.cells);
    VOPT_CUDA(cudaMemcpyAsync(h.counts.data(), hist_.ptr, p.cells * sizeof(uint64_t),
                              cudaMemcpyDeviceToHost, stream_));
    unsigned long long stats[2];
    VOPT_CUDA(cudaMemcpyAsync(stats, stats_.ptr, sizeof stats, cudaMemcpyDeviceToHost, stream_));
    VOPT_CUDA(cudaStreamSynchronize(stream_));
    if (result != nullptr) {
      result->pose = canon;
      result->mi = ComputeMi(h, config.metric.estimator);
      result->samples_marched = stats[0];
      result->samples_skipped = stats[1];
      result->elapsed_ms = MsSince(t);
    }
    return h;
  }

  // One launch for the whole image: cancellation is checked before it and
  // after it (a 16384^2 image is one kernel of ~1 s on a current GPU).
  StatusOr<Image> Render(const ResidentVolume& volume, const ViewConfig& config,
                         Pose pose, const EvalControl& control) override {
    VOPT_ASSIGN_OR_RETURN(const CudaVolume* v, AsCuda(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    if (control.cancelled && control.cancelled()) return Cancelled("render cancelled before the launch");
    std::lock_guard<std::mutex> lock(mu_);
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    Prepared p;
    VOPT_RETURN_IF_ERROR(Prepare(*v, config, &p));
    p.hist = Hist::kNone;
    const Pose canon = CanonicalPose(pose);
    const size_t pixels = static_cast<size_t>(config.camera.width) * config.camera.height;
    VOPT_RETURN_IF_ERROR(image_.Reserve(pixels));
    VOPT_RETURN_IF_ERROR(RunChunk(*v, config, p, std::span(&canon, 1), image_.ptr));
    std::vector<float4> px(pixels);
    VOPT_CUDA(cudaMemcpyAsync(px.data(), image_.ptr, pixels * sizeof(float4),
                              cudaMemcpyDeviceToHost, stream_));
    VOPT_CUDA(cudaStreamSynchronize(stream_));
    if (control.cancelled && control.cancelled()) return Cancelled("render cancelled after the launch");
    Image img;
    img.width = config.camera.width;
    img.height = config.camera.height;
    img.rgba.assign(pixels * 4, 255);
    for (size_t q = 0; q < pixels; ++q) {
      const float c[3] = {px[q].x, px[q].y, px[q].z};
      for (int k = 0; k < 3; ++k) {
        img.rgba[q * 4 + k] = static_cast<uint8_t>(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
      }
    }
    return img;
  }

  MemoryInfo Memory() const override {
    MemoryInfo m;
    cudaSetDevice(ctx_->device);
    size_t free_b = 0, total_b = 0;
    if (cudaMemGetInfo(&free_b, &total_b) == cudaSuccess) {
      m.total_bytes = total_b;
      m.free_bytes = free_b;
    } else {
      cudaGetLastError();
    }
    m.resident_bytes = ctx_->resident_bytes.load();
    return m;
  }

 private:
  struct Prepared {
    MarchParams params;
    int colour_bins = 0;
    size_t cells = 0;
    Hist hist = Hist::kRun;
    int block_threads = 64;
    bool centre_first = true;  // tile order
    bool fast = false;
    cudaTextureObject_t tex = 0;
  };

  static StatusOr<const CudaVolume*> AsCuda(const ResidentVolume& volume) {
    const auto* v = dynamic_cast<const CudaVolume*>(&volume);
    if (v == nullptr) return FailedPrecondition("volume was not uploaded to the cuda engine");
    return v;
  }

  size_t ViewsPerChunk(size_t cells) const {
    const size_t budget = 512ull << 20;  // histogram bytes per launch
    size_t n = std::max<size_t>(1, budget / (cells * sizeof(uint64_t)));
    return std::min<size_t>(n, 65535);
  }

  // Device copies of the TF and the brick flags; march parameters.
  Status Prepare(const CudaVolume& v, const ViewConfig& c, Prepared* p) {
    p->params = MakeMarchParams(v, c);
    const int l = c.metric.colour_levels;
    p->colour_bins = l * l * l;
    p->cells = static_cast<size_t>(c.metric.value_bins) * p->colour_bins;
    VOPT_RETURN_IF_ERROR(VariantFromEnv(&p->hist, &p->block_threads, &p->centre_first));
    // Per-block counts live in 32-bit shared slots: the block's samples
    // must stay below 2^32 (a bound: the box diagonal over the step).
    {
      const double diag = std::sqrt(static_cast<double>(p->params.box_hi.x) * p->params.box_hi.x +
                                    static_cast<double>(p->params.box_hi.y) * p->params.box_hi.y +
                                    static_cast<double>(p->params.box_hi.z) * p->params.box_hi.z);
      const double per_ray = diag / p->params.step + 2.0;
      if (per_ray * kBlockThreads >= 4.0e9 && p->hist == Hist::kShared) p->hist = Hist::kRun;
    }
    // The TF table, uploaded once per TF: a Nelder-Mead round would
    // otherwise pay a pageable copy for the same table.
    if (tf_.ptr == nullptr || tf_table_ != c.tf.table) {
      std::vector<kernels::Rgba> tf;
      tf.reserve(c.tf.table.size());
      for (const auto& e : c.tf.table) tf.push_back({e[0], e[1], e[2], e[3]});
      VOPT_RETURN_IF_ERROR(tf_.Reserve(tf.size()));
      VOPT_CUDA(cudaMemcpyAsync(tf_.ptr, tf.data(), tf.size() * sizeof(kernels::Rgba),
                                cudaMemcpyHostToDevice, stream_));
      tf_table_ = c.tf.table;
    }
    p->params.tf = tf_.ptr;
    // Brick skip distances, cached per (volume, TF, range).
    if (const auto table = BrickSkipTable(v, c)) {
      const ValueRange range = RangeInUse(v, c.metric);
      const bool same = bricks_volume_ == v.id && bricks_tf_ == c.tf.table &&
                        bricks_lo_ == range.lo && bricks_hi_ == range.hi;
      if (!same) {
        const std::vector<uint8_t>& flags = *table;
        VOPT_RETURN_IF_ERROR(bricks_.Reserve(std::max<size_t>(1, flags.size())));
        VOPT_CUDA(cudaMemcpyAsync(bricks_.ptr, flags.data(), flags.size(), cudaMemcpyHostToDevice,
                                  stream_));
        VOPT_CUDA(cudaStreamSynchronize(stream_));  // flags is a host temporary
        bricks_volume_ = v.id;
        bricks_tf_ = c.tf.table;
        bricks_lo_ = range.lo;
        bricks_hi_ = range.hi;
      }
      p->params.brick_skip = bricks_.ptr;
    } else {
      p->params.brick_skip = nullptr;
    }
    // Sampling path. The texture's filter cannot say "a sample with any NaN
    // node is empty" (its 9-bit weights mix NaN differently), so volumes with
    // NaN nodes always take the exact path.
    p->fast = c.metric.sampling == Sampling::kFast && v.nan_nodes == 0;
    if (p->fast) {
      VOPT_RETURN_IF_ERROR(EnsureTexture(v));
      p->tex = v.tex;
    }
    return Status::Ok();
  }

  Status EnsureTexture(const CudaVolume& v) {
    std::lock_guard<std::mutex> lock(v.tex_mu);
    if (v.tex != 0) return Status::Ok();
    const size_t bytes = static_cast<size_t>(v.nx) * v.ny * v.nz * sizeof(float);
    size_t free_b = 0, total_b = 0;
    VOPT_CUDA(cudaMemGetInfo(&free_b, &total_b));
    if (bytes + (128ull << 20) > free_b) {
      return ResourceExhausted("fast sampling needs a " + Gib(static_cast<double>(bytes)) +
                               " texture copy of the volume; " + Gib(static_cast<double>(free_b)) +
                               " free on " + description() + ": use sampling=exact");
    }
    const cudaChannelFormatDesc fmt = cudaCreateChannelDesc<float>();
    const cudaExtent ext = make_cudaExtent(v.nx, v.ny, v.nz);
    VOPT_CUDA(cudaMalloc3DArray(&v.array, &fmt, ext));
    v.tex_bytes = bytes;
    ctx_->resident_bytes += bytes;
    cudaMemcpy3DParms cp{};
    cp.srcPtr = make_cudaPitchedPtr(v.data, v.nx * sizeof(float), v.nx, v.ny);
    cp.dstArray = v.array;
    cp.extent = ext;
    cp.kind = cudaMemcpyDeviceToDevice;
    VOPT_CUDA(cudaMemcpy3D(&cp));
    VOPT_CUDA(cudaStreamSynchronize(cudaStreamLegacy));  // device-to-device copies return at once
    cudaResourceDesc res{};
    res.resType = cudaResourceTypeArray;
    res.res.array.array = v.array;
    cudaTextureDesc td{};
    td.addressMode[0] = td.addressMode[1] = td.addressMode[2] = cudaAddressModeClamp;
    td.filterMode = cudaFilterModeLinear;
    td.readMode = cudaReadModeElementType;
    td.normalizedCoords = 0;
    VOPT_CUDA(cudaCreateTextureObject(&v.tex, &res, &td, nullptr));
    return Status::Ok();
  }

  template <class Sampler, int kThreads>
  Status LaunchShape(Hist h, dim3 grid, const KernelArgs& a, const Sampler& s) {
    switch (h) {
      case Hist::kNone:
        MarchKernel<Sampler, Hist::kNone, kThreads><<<grid, kThreads, 0, stream_>>>(a, s);
        break;
      case Hist::kGlobal:
        MarchKernel<Sampler, Hist::kGlobal, kThreads><<<grid, kThreads, 0, stream_>>>(a, s);
        break;
      case Hist::kRun:
        MarchKernel<Sampler, Hist::kRun, kThreads><<<grid, kThreads, 0, stream_>>>(a, s);
        break;
      case Hist::kShared:
        if constexpr (kThreads == kBlockThreads) {
          MarchKernel<Sampler, Hist::kShared, kThreads><<<grid, kThreads, 0, stream_>>>(a, s);
        } else {
          return Internal("the shared-table kernel needs blocks of " + std::to_string(kBlockThreads) + " threads");
        }
        break;
    }
    VOPT_CUDA(cudaGetLastError());
    return Status::Ok();
  }

  // The grid covers every view's tiles of the block shape `p.block_threads`
  // (256 for the shared table).
  template <class Sampler>
  Status Launch(const Prepared& p, int width, int height, size_t views, KernelArgs a, const Sampler& s) {
    const int threads = p.hist == Hist::kShared ? kBlockThreads : p.block_threads;
    const int tw = TileWidth(threads), th = threads / tw;
    a.tiles_x = (width + tw - 1) / tw;
    const int tiles_y = (height + th - 1) / th;
    a.tile_order = nullptr;
    if (p.centre_first) {
      VOPT_ASSIGN_OR_RETURN(a.tile_order, CentreFirstOrder(a.tiles_x, tiles_y, tw, th));
    }
    const dim3 grid(static_cast<unsigned>(a.tiles_x * tiles_y), static_cast<unsigned>(views));
    if (threads == 32) return LaunchShape<Sampler, 32>(p.hist, grid, a, s);
    if (threads == 64) return LaunchShape<Sampler, 64>(p.hist, grid, a, s);
    return LaunchShape<Sampler, 256>(p.hist, grid, a, s);
  }

  // CentreFirstTileOrder on the device, cached per grid shape.
  StatusOr<const int*> CentreFirstOrder(int tiles_x, int tiles_y, int tile_w, int tile_h) {
    const std::array<int, 4> key = {tiles_x, tiles_y, tile_w, tile_h};
    if (order_key_ != key) {
      const std::vector<int> order = CentreFirstTileOrder(tiles_x, tiles_y, tile_w, tile_h);
      VOPT_RETURN_IF_ERROR(tile_order_.Reserve(order.size()));
      // On the launch's stream, so the kernel sees the whole table.
      VOPT_CUDA(cudaMemcpyAsync(tile_order_.ptr, order.data(), order.size() * sizeof(int), cudaMemcpyHostToDevice,
                                stream_));
      order_key_ = key;
    }
    return static_cast<const int*>(tile_order_.ptr);
  }

  // Zeroes the chunk's histograms and stats and queues the march of every
  // view of it on the stream (KernelMs gives its time after a sync).
  Status RunChunk(const CudaVolume& v, const ViewConfig& c, const Prepared& p,
                  std::span<const Pose> poses, float4* image) {
    const size_t n = poses.size();
    std::vector<CameraFrame> frames(n);
    for (size_t k = 0; k < n; ++k) frames[k] = MakeCameraFrame(v, c.camera, poses[k]);
    VOPT_RETURN_IF_ERROR(frames_.Reserve(n));
    VOPT_RETURN_IF_ERROR(frames_host_.Reserve(n));
    std::memcpy(frames_host_.ptr, frames.data(), n * sizeof(CameraFrame));
    VOPT_CUDA(cudaMemcpyAsync(frames_.ptr, frames_host_.ptr, n * sizeof(CameraFrame),
                              cudaMemcpyHostToDevice, stream_));
    VOPT_RETURN_IF_ERROR(hist_.Reserve(n * p.cells));
    VOPT_RETURN_IF_ERROR(stats_.Reserve(2 * n));
    if (p.hist != Hist::kNone) {
      VOPT_CUDA(cudaMemsetAsync(hist_.ptr, 0, n * p.cells * sizeof(uint64_t), stream_));
    }
    VOPT_CUDA(cudaMemsetAsync(stats_.ptr, 0, 2 * n * sizeof(uint64_t), stream_));
    KernelArgs a{};
    a.params = p.params;
    a.frames = frames_.ptr;
    a.hist = reinterpret_cast<unsigned long long*>(hist_.ptr);
    a.cells = p.cells;
    a.colour_bins = p.colour_bins;
    a.stats = stats_.ptr;
    a.image = image;
    const int w = c.camera.width, h = c.camera.height;
    VOPT_CUDA(cudaEventRecord(start_, stream_));
    if (p.fast) {
      VOPT_RETURN_IF_ERROR(Launch(p, w, h, n, a, TexSampler{p.tex}));
    } else {
      kernels::TrilinearSampler s;
      s.volume = {v.data, v.nx, v.ny, v.nz};
      VOPT_RETURN_IF_ERROR(Launch(p, w, h, n, a, s));
    }
    VOPT_CUDA(cudaEventRecord(stop_, stream_));
    return Status::Ok();
  }

  // The last RunChunk's kernel time; call once the stream has synchronised.
  Status KernelMs(float* ms) {
    VOPT_CUDA(cudaEventElapsedTime(ms, start_, stop_));
    return Status::Ok();
  }

  // MI of every view of the chunk on the device (MarginalsKernel,
  // CellTermsKernel, MiSumsKernel); brings back the sums and the stats only.
  Status Collect(const ViewConfig& c, const Prepared& p, size_t n, ViewResult* out) {
    VOPT_RETURN_IF_ERROR(stats_host_.Reserve(2 * n));
    VOPT_RETURN_IF_ERROR(sums_host_.Reserve(n));
    VOPT_CUDA(cudaMemcpyAsync(stats_host_.ptr, stats_.ptr, 2 * n * sizeof(uint64_t),
                              cudaMemcpyDeviceToHost, stream_));
    const int vb = c.metric.value_bins, cb = p.colour_bins;
    if (p.hist != Hist::kNone) {
      MiScratch m{};
      m.partials = static_cast<size_t>(kernels::MiTiles(vb)) * cb;
      VOPT_RETURN_IF_ERROR(jx_.Reserve(n * vb));
      VOPT_RETURN_IF_ERROR(jy_.Reserve(n * cb));
      VOPT_RETURN_IF_ERROR(totals_.Reserve(2 * n));
      VOPT_RETURN_IF_ERROR(partial_mi_.Reserve(n * m.partials));
      VOPT_RETURN_IF_ERROR(partial_hxy_.Reserve(n * m.partials));
      VOPT_RETURN_IF_ERROR(sums_.Reserve(n));
      m.jx = jx_.ptr;
      m.jy = jy_.ptr;
      m.totals = totals_.ptr;
      m.mi = partial_mi_.ptr;
      m.hxy = partial_hxy_.ptr;
      VOPT_CUDA(cudaMemsetAsync(jx_.ptr, 0, n * vb * sizeof(unsigned long long), stream_));
      VOPT_CUDA(cudaMemsetAsync(jy_.ptr, 0, n * cb * sizeof(unsigned long long), stream_));
      VOPT_CUDA(cudaMemsetAsync(totals_.ptr, 0, 2 * n * sizeof(unsigned long long), stream_));
      const auto* hist = reinterpret_cast<const unsigned long long*>(hist_.ptr);
      const dim3 tiles((cb + kMiColumns - 1) / kMiColumns, kernels::MiTiles(vb), static_cast<unsigned>(n));
      MarginalsKernel<<<tiles, kMiColumns, 0, stream_>>>(hist, vb, cb, m);
      VOPT_CUDA(cudaGetLastError());
      CellTermsKernel<<<tiles, kMiColumns, 0, stream_>>>(hist, vb, cb, m);
      VOPT_CUDA(cudaGetLastError());
      MiSumsKernel<<<static_cast<unsigned>(n), kMiThreads, 0, stream_>>>(vb, cb, m, sums_.ptr);
      VOPT_CUDA(cudaGetLastError());
      VOPT_CUDA(cudaMemcpyAsync(sums_host_.ptr, sums_.ptr, n * sizeof(kernels::MiSums),
                                cudaMemcpyDeviceToHost, stream_));
    } else {
      std::memset(sums_host_.ptr, 0, n * sizeof(kernels::MiSums));  // render-only: empty views
    }
    VOPT_CUDA(cudaStreamSynchronize(stream_));
    for (size_t k = 0; k < n; ++k) {
      out[k].mi = FinishMi(sums_host_.ptr[k], c.metric.estimator);
      out[k].samples_marched = stats_host_.ptr[2 * k];
      out[k].samples_skipped = stats_host_.ptr[2 * k + 1];
    }
    return Status::Ok();
  }

  std::shared_ptr<DeviceContext> ctx_;
  std::string name_;
  std::mutex mu_;  // one batch at a time on the engine's stream
  cudaStream_t stream_ = nullptr;
  cudaEvent_t start_ = nullptr, stop_ = nullptr;
  DeviceBuffer<kernels::Rgba> tf_;
  DeviceBuffer<uint8_t> bricks_;
  uint64_t bricks_volume_ = 0;
  std::vector<std::array<float, 4>> bricks_tf_;
  std::vector<std::array<float, 4>> tf_table_;  // the TF tf_ holds
  double bricks_lo_ = 0.0, bricks_hi_ = 0.0;
  DeviceBuffer<CameraFrame> frames_;
  PinnedBuffer<CameraFrame> frames_host_;
  DeviceBuffer<uint64_t> hist_;
  DeviceBuffer<unsigned long long> stats_;
  PinnedBuffer<unsigned long long> stats_host_;
  DeviceBuffer<unsigned long long> jx_, jy_, totals_;
  DeviceBuffer<double> partial_mi_, partial_hxy_;
  DeviceBuffer<kernels::MiSums> sums_;
  PinnedBuffer<kernels::MiSums> sums_host_;
  DeviceBuffer<float4> image_;
  DeviceBuffer<int> tile_order_;
  std::array<int, 4> order_key_{};  // tiles_x, tiles_y, tile w, tile h
};

}  // namespace

extern "C" double vopt_cuda_last_kernel_ms() { return g_last_kernel_ms.load(); }
extern "C" const char* vopt_cuda_last_variant() { return g_last_variant.load(); }

StatusOr<std::unique_ptr<Engine>> MakeCudaEngine(const EngineOptions& options) {
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess) {
    cudaGetLastError();
    return Unavailable(std::string("no cuda device: ") + cudaGetErrorName(e) + " (" +
                       cudaGetErrorString(e) + ")");
  }
  if (count == 0) return Unavailable("no cuda device: the driver reports 0 devices");
  if (options.device < 0 || options.device >= count) {
    return Unavailable("cuda device " + std::to_string(options.device) + " out of range: " +
                       std::to_string(count) + " device" + (count == 1 ? "" : "s") + " present");
  }
  cudaDeviceProp prop{};
  VOPT_CUDA(cudaGetDeviceProperties(&prop, options.device));
  auto ctx = std::make_shared<DeviceContext>();
  ctx->device = options.device;
  auto engine = std::make_unique<CudaEngine>(ctx, prop.name);
  VOPT_RETURN_IF_ERROR(engine->Init());
  return std::unique_ptr<Engine>(std::move(engine));
}

}  // namespace vopt::engine
