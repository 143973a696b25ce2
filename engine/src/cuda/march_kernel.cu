// The march kernel: docs/spec.md's single pass (ray, box, march, sample, TF,
// opacity, compositing, joint histogram) over every ray of every view of a
// chunk, built from the same engine/kernels/ definitions as the CPU engine,
// with the device samplers and histogram sinks. See docs/gpu.md.
#include "cuda/detail/march_kernel.h"

#include <string>

#include "cuda/detail/hist_variants.cuh"
#include "cuda/detail/warp_sum.cuh"
#include "vopt/engine/metric.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {
namespace {

using kernels::CameraFrame;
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

template <int kThreads>
struct TileShape {
  static constexpr int w = TileWidth(kThreads);
  static constexpr int h = kThreads / w;
};
constexpr int kThreadsPerSm = 1024;  // 64 registers per thread

// kLinear: kNearest for NEAREST binning, else the LinearSink of binning =
// LINEAR (a.params.linear_bins). kRun128 (the default) halves the bound's
// threads per SM: 96 registers, no spill; measured 1-10 % faster than kRun's
// 64 registers with 68 bytes spilled (H100, docs/benchmarks.md 2026-12-24
// 23:17 UTC).
constexpr int kNearest = -1;
constexpr int Lin(LinearSink s) { return static_cast<int>(s); }
constexpr int ThreadsPerSm(int linear) { return linear == Lin(LinearSink::kRun128) ? 512 : kThreadsPerSm; }
constexpr int TableSlots(Hist h) { return h == Hist::kShared ? kHashSlots : 1; }

// Marches the ray into `sink`; with kMetrics also each visible sample's
// contribution into the view's count array `mc`, and the pixel's bins.
template <bool kMetrics, class Sampler, class Sink>
__device__ RayOutcome MarchInto(const KernelArgs& a, const Sampler& sampler, const Ray& ray, Sink& sink,
                                unsigned long long* mc) {
  if constexpr (kMetrics) {
    kernels::ContributionRun<GlobalTarget> run{{mc}, a.layout};
    kernels::ContributingSink<Sink, decltype(run)> both{sink, run};
    const RayOutcome o = kernels::MarchRay(a.params, sampler, ray, both);
    run.Flush();
    kernels::CountPixel(a.params, a.layout, o,
                        [&](int i, uint32_t n) { atomicAdd(mc + i, static_cast<unsigned long long>(n)); });
    return o;
  } else {
    return kernels::MarchRay(a.params, sampler, ray, sink);
  }
}

// Marches the ray into kLinear's sink and flushes it.
template <int kLinear, bool kMetrics, class Sampler>
__device__ RayOutcome MarchLinear(const KernelArgs& a, const Sampler& sampler, const Ray& ray,
                                  unsigned long long* hist, unsigned long long* mc) {
  auto go = [&](auto sink) {
    const RayOutcome o = MarchInto<kMetrics>(a, sampler, ray, sink, mc);
    sink.Flush();
    return o;
  };
  if constexpr (kLinear == Lin(LinearSink::kNoFlush)) {
    return go(LeanLinearRunSink<InertTarget>{{hist}, a.colour_bins});
  } else {
    return go(kernels::LinearRunSink<GlobalTarget, unsigned>{{hist}, a.colour_bins});
  }
}

template <class Sampler, Hist kHist, int kThreads, int kLinear, bool kMetrics = false>
__global__ void __launch_bounds__(kThreads, ThreadsPerSm(kLinear) / kThreads)
    MarchKernel(KernelArgs a, Sampler sampler) {
  static_assert(!kMetrics || kHist == Hist::kRun);
  static_assert(kHist != Hist::kShared || kThreads == kBlockThreads);
  using Tile = TileShape<kThreads>;
  constexpr int kSlots = TableSlots(kHist);
  constexpr bool kTable = kSlots > 1;
  __shared__ unsigned s_keys[kSlots];
  __shared__ unsigned s_vals[kSlots];
  // Row order: block (x, y) is tile x of view y. Centre-first: the blocks in
  // launch order take every view's first tile, then every view's second...
  int view = blockIdx.y, tile = a.first_tile + static_cast<int>(blockIdx.x);
  if (a.tile_order != nullptr) {
    const size_t linear = static_cast<size_t>(blockIdx.y) * gridDim.x + blockIdx.x;
    view = static_cast<int>(linear % gridDim.y);
    tile = a.tile_order[linear / gridDim.y];
  }
  const CameraFrame& f = a.frames[view];
  unsigned long long* hist = a.hist + static_cast<size_t>(view) * a.cells;
  unsigned long long* mc = kMetrics ? a.metric_counts + static_cast<size_t>(view) * a.layout.size() : nullptr;
  const int tid = threadIdx.x;
  if constexpr (kTable) {
    for (int s = tid; s < kSlots; s += kThreads) {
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
    const Ray ray = kernels::PixelSampleRay(f, a.params, i, j);
    RayOutcome o;
    if constexpr (kHist == Hist::kNone) {
      kernels::NullSink sink;
      o = kernels::MarchRay(a.params, sampler, ray, sink);
    } else if constexpr (kHist == Hist::kGlobal) {
      GlobalSink sink{hist, a.colour_bins};
      o = kernels::MarchRay(a.params, sampler, ray, sink);
    } else if constexpr (kHist == Hist::kRun && kLinear != kNearest) {
      o = MarchLinear<kLinear, kMetrics>(a, sampler, ray, hist, mc);
    } else if constexpr (kHist == Hist::kRun) {
      kernels::RunLengthSink<GlobalTarget, unsigned> sink{{hist}, a.colour_bins};
      o = MarchInto<kMetrics>(a, sampler, ray, sink, mc);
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
  if constexpr (kTable) {
    __syncthreads();
    for (int s = tid; s < kSlots; s += kThreads) {
      const unsigned k = s_keys[s], n = s_vals[s];
      if (k != 0u && n != 0u) atomicAdd(hist + (k - 1u), static_cast<unsigned long long>(n));
    }
  }
  const unsigned long long m = WarpSum(marched), k = WarpSum(skipped);
  if (lane == 0 && (m | k) != 0) {
    atomicAdd(a.stats + 2 * view, m);
    atomicAdd(a.stats + 2 * view + 1, k);
  }
}

template <class Sampler, int kThreads, int kLinear>
Status LaunchRun(dim3 grid, const KernelArgs& a, const Sampler& s, cudaStream_t stream) {
  MarchKernel<Sampler, Hist::kRun, kThreads, kLinear><<<grid, kThreads, 0, stream>>>(a, s);
  return Status::Ok();
}

// binning = LINEAR's kernel under kRun: the production engine has
// kDefaultLinearSink's only.
template <class Sampler, int kThreads>
Status LaunchLinear(LinearSink l, dim3 grid, const KernelArgs& a, const Sampler& s, cudaStream_t stream) {
#if VOPT_CUDA_VARIANTS
  switch (l) {
    case LinearSink::kRun128: return LaunchRun<Sampler, kThreads, Lin(LinearSink::kRun128)>(grid, a, s, stream);
    case LinearSink::kRun: return LaunchRun<Sampler, kThreads, Lin(LinearSink::kRun)>(grid, a, s, stream);
    case LinearSink::kNoFlush: return LaunchRun<Sampler, kThreads, Lin(LinearSink::kNoFlush)>(grid, a, s, stream);
  }
#else
  if (l == kDefaultLinearSink) return LaunchRun<Sampler, kThreads, Lin(kDefaultLinearSink)>(grid, a, s, stream);
#endif
  return Internal("LINEAR sink " + std::to_string(static_cast<int>(l)) + " is not in this build for blocks of " +
                  std::to_string(kThreads) + " threads");
}

// The view metrics' kernel: kRun with the default LINEAR sink, blocks of 64.
template <class Sampler>
Status LaunchMetrics(dim3 grid, const KernelArgs& a, const Sampler& s, cudaStream_t stream) {
  if (a.params.linear_bins) {
    MarchKernel<Sampler, Hist::kRun, 64, Lin(kDefaultLinearSink), true><<<grid, 64, 0, stream>>>(a, s);
  } else {
    MarchKernel<Sampler, Hist::kRun, 64, kNearest, true><<<grid, 64, 0, stream>>>(a, s);
  }
  VOPT_CUDA(cudaGetLastError());
  return Status::Ok();
}

// The production engine instantiates kRun and kNone only; the variants
// build every sink.
template <class Sampler, int kThreads>
Status LaunchShape(const MarchShape& shape, dim3 grid, const KernelArgs& a, const Sampler& s, cudaStream_t stream) {
  switch (shape.hist) {
    case Hist::kNone:
      MarchKernel<Sampler, Hist::kNone, kThreads, kNearest><<<grid, kThreads, 0, stream>>>(a, s);
      break;
    case Hist::kRun:
      if (a.params.linear_bins) {
        const Status st = LaunchLinear<Sampler, kThreads>(shape.linear, grid, a, s, stream);
        if (!st.ok()) return st;
      } else {
        MarchKernel<Sampler, Hist::kRun, kThreads, kNearest><<<grid, kThreads, 0, stream>>>(a, s);
      }
      break;
#if VOPT_CUDA_VARIANTS
    case Hist::kGlobal:
      MarchKernel<Sampler, Hist::kGlobal, kThreads, kNearest><<<grid, kThreads, 0, stream>>>(a, s);
      break;
    case Hist::kShared:
      // The table's 32-bit counts would overflow with LINEAR's 2^24 a sample.
      if (a.params.linear_bins) return Internal("the shared-table kernel counts NEAREST binning only");
      if constexpr (kThreads == kBlockThreads) {
        MarchKernel<Sampler, Hist::kShared, kThreads, kNearest><<<grid, kThreads, 0, stream>>>(a, s);
      } else {
        return Internal("the shared-table kernel needs blocks of " + std::to_string(kBlockThreads) + " threads");
      }
      break;
#endif
    default:
      return Internal("histogram variant " + std::to_string(static_cast<int>(shape.hist)) +
                      " is not in the production engine (gpu_bench's variants build has it)");
  }
  VOPT_CUDA(cudaGetLastError());
  return Status::Ok();
}

// Block shapes: the production engine's 64 threads; the variants build's 32,
// 64 or (otherwise) 256.
template <class Sampler>
Status LaunchSampler(const MarchShape& shape, dim3 grid, const KernelArgs& a, const Sampler& s,
                     cudaStream_t stream) {
  const int threads = shape.threads();
  if (a.metric_counts != nullptr) {
    if (threads != 64) {
      return Internal("the view metrics' kernel has blocks of 64 threads only, not " + std::to_string(threads));
    }
    return LaunchMetrics(grid, a, s, stream);
  }
#if VOPT_CUDA_VARIANTS
  if (threads == 32) return LaunchShape<Sampler, 32>(shape, grid, a, s, stream);
  if (threads == 64) return LaunchShape<Sampler, 64>(shape, grid, a, s, stream);
  return LaunchShape<Sampler, 256>(shape, grid, a, s, stream);
#else
  if (threads == 64) return LaunchShape<Sampler, 64>(shape, grid, a, s, stream);
  return Internal("blocks of " + std::to_string(threads) +
                  " threads are not in the production engine (gpu_bench's variants build has them)");
#endif
}

}  // namespace

Status LaunchMarch(const MarchShape& shape, dim3 grid, const KernelArgs& a, const MarchSampling& s,
                   cudaStream_t stream) {
  if (s.fast) return LaunchSampler(shape, grid, a, TexSampler{s.tex}, stream);
  return LaunchSampler(shape, grid, a, s.exact, stream);
}

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
