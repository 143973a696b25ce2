// The CUDA engine: the Engine interface over the device (docs/gpu.md).
// Uploads, chunks of views, the device copies of TF, bricks and tile order;
// the march (march_kernel.cu) and the MI reduction (mi_kernels.cu) on the
// engine's stream. Compiled twice (cuda/detail/cuda_common.h): the production
// engine launches one kernel shape; the variants build (VOPT_CUDA_VARIANTS)
// also reads the shape from the environment and times the kernels.
#include "cuda/cuda_engine.h"

#include <cuda_runtime.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "cuda/detail/cuda_common.h"
#include "cuda/detail/device_buffers.h"
#include "cuda/detail/march_kernel.h"
#include "cuda/detail/mi_kernels.h"
#include "kernels/march.h"
#include "kernels/mi.h"
#include "vopt/engine/metric.h"
#if VOPT_CUDA_VARIANTS
#include "cuda/cuda_variants.h"
#include "cuda/detail/variants.h"
#endif

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

using kernels::CameraFrame;
using kernels::MarchParams;

std::atomic<uint64_t> g_next_volume_id{1};

// Pixels a render launch marches at most: ~2M, a few ms on a current GPU,
// so a cancelled render stops well within 50 ms.
constexpr size_t kRenderBandPixels = size_t{1} << 21;
// EvaluateViews polls cancellation between launches, and sizes them so a
// launch takes about kChunkTargetMs: the first marches at most
// kFirstChunkPixels (views of an image larger than that go in bands of
// rows, their histograms accumulating), each next one as many views as the
// last one's time per view fits in the target (and the histogram budget).
constexpr size_t kFirstChunkPixels = size_t{1} << 23;
constexpr double kChunkTargetMs = 20.0;

// Whole rows of 64 (a multiple of every block shape's tile height) making
// about `pixels` pixels of an image `width` wide, at least 64.
int BandRows(int width, size_t pixels) {
  return std::max(64, static_cast<int>(pixels / static_cast<size_t>(width)) / 64 * 64);
}

class CudaEngine : public Engine {
 public:
  CudaEngine(std::shared_ptr<DeviceContext> ctx, std::string name)
      : ctx_(std::move(ctx)), name_(std::move(name)) {}

  // The members' buffers (and the variants' timer) are freed after this,
  // on the same device.
  ~CudaEngine() override {
    cudaSetDevice(ctx_->device);
    if (stream_ != nullptr) cudaStreamDestroy(stream_);
  }

  Status Init() {
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    VOPT_CUDA(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
#if VOPT_CUDA_VARIANTS
    VOPT_RETURN_IF_ERROR(timer_.Init());
#endif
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
    Clock::time_point chunk_start;
    const size_t max_views = ViewsPerChunk(p.cells);
    const int width = config.camera.width, height = config.camera.height;
    const size_t pixels = static_cast<size_t>(width) * height;
    // A view larger than kFirstChunkPixels goes alone, in bands of rows.
    const int band = pixels > kFirstChunkPixels ? BandRows(width, kFirstChunkPixels) : height;
    size_t per_chunk = std::clamp<size_t>(kFirstChunkPixels / pixels, 1, max_views);
#if VOPT_CUDA_VARIANTS
    double kernel_ms = 0.0;
#endif
    for (size_t first = 0; first < poses.size(); first += per_chunk) {
      auto cancelled = [&](const std::string& where) {
        return Cancelled("evaluation cancelled after " + std::to_string(first) + " of " +
                         std::to_string(poses.size()) + " views" + where);
      };
      if (control.cancelled && control.cancelled()) return cancelled("");
      if (first > 0 && band == height) {
        // The last chunk's time per view (Collect synchronised) sizes this one.
        const double per_view_ms = std::max(1e-3, MsSince(chunk_start) / static_cast<double>(per_chunk));
        per_chunk = std::clamp<size_t>(static_cast<size_t>(kChunkTargetMs / per_view_ms), 1, max_views);
      }
      chunk_start = Clock::now();
      const size_t n = std::min(per_chunk, poses.size() - first);
      for (int row0 = 0; row0 < height; row0 += band) {
        const int row1 = std::min(height, row0 + band);
        VOPT_RETURN_IF_ERROR(RunChunk(*v, config, p, std::span(canon).subspan(first, n), nullptr, row0, row1));
        if (row1 < height) {
          VOPT_CUDA(cudaStreamSynchronize(stream_));
          if (control.cancelled && control.cancelled()) {
            return cancelled(" (in row " + std::to_string(row1) + " of " + std::to_string(height) + ")");
          }
        }
      }
      VOPT_RETURN_IF_ERROR(Collect(config, p, n, &results[first]));
#if VOPT_CUDA_VARIANTS
      float ms = 0.0f;
      VOPT_RETURN_IF_ERROR(timer_.ElapsedMs(&ms));  // Collect synchronised the stream
      kernel_ms += ms;
#endif
      for (size_t k = 0; k < n; ++k) results[first + k].pose = canon[first + k];
      if (control.progress) control.progress(first + n, poses.size());
    }
    const double share = MsSince(t_start) / static_cast<double>(poses.size());
    for (auto& r : results) r.elapsed_ms = share;
#if VOPT_CUDA_VARIANTS
    RecordBatchKernelMs(kernel_ms);
#endif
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
    if (p.shape.hist == Hist::kNone) p.shape.hist = Hist::kRun;  // this call's point is the counts
    const Pose canon = CanonicalPose(pose);
    VOPT_RETURN_IF_ERROR(RunChunk(*v, config, p, std::span(&canon, 1), nullptr));
    std::vector<uint64_t> metric(p.metric_size);
    if (p.metric_size > 0) {
      VOPT_CUDA(cudaMemcpyAsync(metric.data(), metric_.ptr, p.metric_size * sizeof(uint64_t),
                                cudaMemcpyDeviceToHost, stream_));
    }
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
      result->mi = ComputeMi(h.counts.data(), h.value_bins, h.colour_bins, config.metric);
      if (p.metric_size > 0) FinishViewMetrics(metric.data(), config.metric, &result->mi);
      result->samples_marched = stats[0];
      result->samples_skipped = stats[1];
      result->elapsed_ms = MsSince(t);
    }
    return h;
  }

  // The image goes in bands of whole tile rows of about kRenderBandPixels
  // pixels, one launch each; cancellation is polled before the first and
  // after each (a 16384^2 image was one kernel of ~1 s on a current GPU).
  StatusOr<Image> Render(const ResidentVolume& volume, const ViewConfig& config,
                         Pose pose, const EvalControl& control) override {
    VOPT_ASSIGN_OR_RETURN(const CudaVolume* v, AsCuda(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    if (control.cancelled && control.cancelled()) return Cancelled("render cancelled before it started");
    std::lock_guard<std::mutex> lock(mu_);
    VOPT_CUDA(cudaSetDevice(ctx_->device));
    Prepared p;
    VOPT_RETURN_IF_ERROR(Prepare(*v, config, &p));
    p.shape.hist = Hist::kNone;
    p.metric_size = 0;  // an image counts nothing
    const Pose canon = CanonicalPose(pose);
    const int width = config.camera.width, height = config.camera.height;
    const size_t pixels = static_cast<size_t>(width) * height;
    VOPT_RETURN_IF_ERROR(image_.Reserve(pixels));
    const int band = BandRows(width, kRenderBandPixels);
    for (int row0 = 0; row0 < height; row0 += band) {
      const int row1 = std::min(height, row0 + band);
      VOPT_RETURN_IF_ERROR(RunChunk(*v, config, p, std::span(&canon, 1), image_.ptr, row0, row1));
      VOPT_CUDA(cudaStreamSynchronize(stream_));
      if (control.cancelled && control.cancelled()) {
        return Cancelled("render cancelled after " + std::to_string(row1) + " of " + std::to_string(height) +
                         " rows");
      }
    }
    std::vector<float4> px(pixels);
    VOPT_CUDA(cudaMemcpyAsync(px.data(), image_.ptr, pixels * sizeof(float4),
                              cudaMemcpyDeviceToHost, stream_));
    VOPT_CUDA(cudaStreamSynchronize(stream_));
    Image img;
    img.width = config.camera.width;
    img.height = config.camera.height;
    img.rgba.assign(pixels * 4, 255);
    for (size_t q = 0; q < pixels; ++q) {
      PixelRgba8(px[q].x, px[q].y, px[q].z, px[q].w, config.camera.transparent, &img.rgba[q * 4]);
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
    MarchShape shape;  // the production engine's: the default
    kernels::MetricLayout layout;
    size_t metric_size = 0;  // per view; 0 under data_colour_mi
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
    p->layout = {p->colour_bins, c.metric.value_bins};
    p->metric_size = MetricCountsSize(c.metric);
#if VOPT_CUDA_VARIANTS
    VOPT_RETURN_IF_ERROR(ShapeFromEnv(p->params, &p->shape));
#endif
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
      VOPT_RETURN_IF_ERROR(EnsureTexture(v, *ctx_, description()));
      p->tex = v.tex;
    }
    return Status::Ok();
  }

  // The grid covers every view's tiles of the block shape
  // `p.shape.threads()`.
  // Rows [row0, row1) of the image (row1 < 0: to the end); a band that is
  // not the whole image goes in row order from a whole row of tiles.
  Status Launch(const Prepared& p, int width, int height, size_t views, KernelArgs a, const MarchSampling& s,
                int row0 = 0, int row1 = -1) {
    const int threads = p.shape.threads();
    const int tw = TileWidth(threads), th = threads / tw;
    if (row1 < 0) row1 = height;
    a.tiles_x = (width + tw - 1) / tw;
    const int tiles_y = (height + th - 1) / th;
    const bool whole = row0 == 0 && row1 == height;
    if (!whole && (row0 % th != 0 || row0 >= row1 || row1 > height)) {
      return Internal("band rows [" + std::to_string(row0) + ", " + std::to_string(row1) +
                      ") are not whole tile rows of " + std::to_string(th) + " of " + std::to_string(height));
    }
    a.tile_order = nullptr;
    a.first_tile = (row0 / th) * a.tiles_x;
    if (p.shape.centre_first && whole) {
      VOPT_ASSIGN_OR_RETURN(a.tile_order, CentreFirstOrder(a.tiles_x, tiles_y, tw, th));
    }
    const int band_tiles = ((row1 + th - 1) / th - row0 / th) * a.tiles_x;
    const dim3 grid(static_cast<unsigned>(band_tiles), static_cast<unsigned>(views));
    return LaunchMarch(p.shape, grid, a, s, stream_);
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

  // Zeroes the chunk's histograms and stats (at its first band of rows)
  // and queues the march of rows [row0, row1) of every view of it on the
  // stream (the variants' timer_ gives its time after a sync).
  Status RunChunk(const CudaVolume& v, const ViewConfig& c, const Prepared& p,
                  std::span<const Pose> poses, float4* image, int row0 = 0, int row1 = -1) {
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
    if (row0 == 0) {  // a later band of rows adds to the first's counts
      if (p.shape.hist != Hist::kNone) {
        VOPT_CUDA(cudaMemsetAsync(hist_.ptr, 0, n * p.cells * sizeof(uint64_t), stream_));
      }
      VOPT_CUDA(cudaMemsetAsync(stats_.ptr, 0, 2 * n * sizeof(uint64_t), stream_));
    }
    if (p.metric_size > 0) {
      VOPT_RETURN_IF_ERROR(metric_.Reserve(n * p.metric_size));
      if (row0 == 0) VOPT_CUDA(cudaMemsetAsync(metric_.ptr, 0, n * p.metric_size * sizeof(uint64_t), stream_));
    }
    KernelArgs a{};
    a.params = p.params;
    a.frames = frames_.ptr;
    a.hist = reinterpret_cast<unsigned long long*>(hist_.ptr);
    a.cells = p.cells;
    a.colour_bins = p.colour_bins;
    a.stats = stats_.ptr;
    a.image = image;
    a.metric_counts = p.metric_size > 0 ? metric_.ptr : nullptr;
    a.layout = p.layout;
    const int w = c.camera.width, h = c.camera.height;
    MarchSampling s;
    s.fast = p.fast;
    if (p.fast) {
      s.tex = p.tex;
    } else {
      s.exact.volume = {v.data, v.nx, v.ny, v.nz};
    }
#if VOPT_CUDA_VARIANTS
    VOPT_RETURN_IF_ERROR(timer_.Start(stream_));
#endif
    VOPT_RETURN_IF_ERROR(Launch(p, w, h, n, a, s, row0, row1));
#if VOPT_CUDA_VARIANTS
    VOPT_RETURN_IF_ERROR(timer_.Stop(stream_));
#endif
    return Status::Ok();
  }

  // MI of every view of the chunk on the device (LaunchMi); brings back the
  // sums and the stats only.
  Status Collect(const ViewConfig& c, const Prepared& p, size_t n, ViewResult* out) {
    VOPT_RETURN_IF_ERROR(stats_host_.Reserve(2 * n));
    VOPT_RETURN_IF_ERROR(sums_host_.Reserve(n));
    VOPT_CUDA(cudaMemcpyAsync(stats_host_.ptr, stats_.ptr, 2 * n * sizeof(uint64_t),
                              cudaMemcpyDeviceToHost, stream_));
    const int vb = c.metric.value_bins, cb = p.colour_bins;
    if (p.shape.hist != Hist::kNone) {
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
      VOPT_RETURN_IF_ERROR(LaunchMi(hist, vb, cb, n, m, sums_.ptr, stream_));
      VOPT_CUDA(cudaMemcpyAsync(sums_host_.ptr, sums_.ptr, n * sizeof(kernels::MiSums),
                                cudaMemcpyDeviceToHost, stream_));
    } else {
      std::memset(sums_host_.ptr, 0, n * sizeof(kernels::MiSums));  // render-only: empty views
    }
    if (p.metric_size > 0) {
      VOPT_RETURN_IF_ERROR(metric_host_.Reserve(n * p.metric_size));
      VOPT_CUDA(cudaMemcpyAsync(metric_host_.ptr, metric_.ptr, n * p.metric_size * sizeof(uint64_t),
                                cudaMemcpyDeviceToHost, stream_));
    }
    VOPT_CUDA(cudaStreamSynchronize(stream_));
    for (size_t k = 0; k < n; ++k) {
      out[k].mi = FinishMi(sums_host_.ptr[k], c.metric);
      if (p.metric_size > 0) {
        FinishViewMetrics(reinterpret_cast<const uint64_t*>(metric_host_.ptr) + k * p.metric_size, c.metric,
                          &out[k].mi);
      }
      out[k].samples_marched = stats_host_.ptr[2 * k];
      out[k].samples_skipped = stats_host_.ptr[2 * k + 1];
    }
    return Status::Ok();
  }

  std::shared_ptr<DeviceContext> ctx_;
  std::string name_;
  std::mutex mu_;  // one batch at a time on the engine's stream
  cudaStream_t stream_ = nullptr;
#if VOPT_CUDA_VARIANTS
  KernelTimer timer_;  // gpu_bench's kernel time
#endif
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
  DeviceBuffer<unsigned long long> metric_;  // the chunk's view metric counts
  PinnedBuffer<unsigned long long> metric_host_;
  DeviceBuffer<int> tile_order_;
  std::array<int, 4> order_key_{};  // tiles_x, tiles_y, tile w, tile h
};

StatusOr<std::unique_ptr<Engine>> MakeEngine(const EngineOptions& options) {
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

}  // namespace
}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail

// Each build's entry point: CreateEngine's (cuda_engine.h) or gpu_bench's
// (cuda_variants.h).
namespace vopt::engine {
#if VOPT_CUDA_VARIANTS
StatusOr<std::unique_ptr<Engine>> cuda_variants::MakeCudaEngine(const EngineOptions& options) {
  return cuda_detail::MakeEngine(options);
}
#else
StatusOr<std::unique_ptr<Engine>> MakeCudaEngine(const EngineOptions& options) {
  return cuda_detail::MakeEngine(options);
}
#endif
}  // namespace vopt::engine
