#include "cpu/cpu_engine.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

#include "kernels/march.h"
#include "kernels/view_metrics.h"
#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

class CpuVolume : public ResidentVolume {
 public:
  std::vector<float> data;
};

// A worker's histogram: dense counts plus the list of cells it touched, so
// clearing it and computing MI cost the occupied cells (a few thousand), not
// all bins x levels^3 of them.
struct SparseCounts {
  std::vector<uint64_t> counts;
  std::vector<uint32_t> touched;

  explicit SparseCounts(size_t cells) : counts(cells, 0) {}
  void Add(uint32_t cell, uint64_t n) {
    if (counts[cell] == 0) touched.push_back(cell);
    counts[cell] += n;
  }
  void Clear() {
    for (uint32_t cell : touched) counts[cell] = 0;
    touched.clear();
  }
  // Ascending, as ComputeMi's cell list must be.
  const std::vector<uint32_t>& SortedCells() {
    std::sort(touched.begin(), touched.end());
    return touched;
  }
};

// The counting sinks' target (kernels::WithCountingSink): a worker's sparse
// counts (runs may span rays).
struct CountsTarget {
  SparseCounts* counts;
  void Add(uint32_t cell, uint64_t n) { counts->Add(cell, n); }
};

// docs/spec.md §5 "Other metrics": a view's count array (MetricLayout).
struct ArrayTarget {
  uint64_t* counts;
  void Add(uint32_t i, uint64_t n) { counts[i] += n; }
};

// Per-view constants: the march parameters with host pointers set.
struct Prepared {
  kernels::MarchParams params;
  std::vector<kernels::Rgba> tf;
  std::shared_ptr<const std::vector<uint8_t>> brick_skip;
  kernels::TrilinearSampler sampler;
  int colour_bins = 0;
  size_t cells = 0;
  kernels::MetricLayout layout;
  size_t metric_size = 0;  // 0: data_colour_mi, no count array
};

Prepared Prepare(const CpuVolume& v, const ViewConfig& c) {
  Prepared p;
  p.params = MakeMarchParams(v, c);
  p.tf.reserve(c.tf.table.size());
  for (const auto& e : c.tf.table) p.tf.push_back({e[0], e[1], e[2], e[3]});
  p.params.tf = p.tf.data();
  p.brick_skip = BrickSkipTable(v, c);
  if (p.brick_skip) p.params.brick_skip = p.brick_skip->data();
  p.sampler.volume = {v.data.data(), v.nx, v.ny, v.nz};
  const int l = c.metric.colour_levels;
  p.colour_bins = l * l * l;
  p.cells = static_cast<size_t>(c.metric.value_bins) * p.colour_bins;
  p.layout = {p.colour_bins, c.metric.value_bins};
  p.metric_size = MetricCountsSize(c.metric);
  return p;
}

struct RowStats {
  uint64_t marched = 0, skipped = 0;
};

// Pixels go in square tiles: neighbouring rays in both directions read the
// same cache lines of the volume.
constexpr int kTile = 16;

// A worker marching a whole view polls cancellation every this many tiles
// (16k pixels, well under a millisecond).
constexpr int kTilesPerPoll = 64;

// A view's tiles go to the workers in passes of this many (kYieldPixels
// pixels), the control's yield called between two.
constexpr int kTilesPerPass = static_cast<int>(kYieldPixels / (kTile * kTile));

int TileCount(const kernels::CameraFrame& f) {
  return ((f.width + kTile - 1) / kTile) * ((f.height + kTile - 1) / kTile);
}

// Marches tiles [tile0, tile1) of one view (row-major over the image) into
// the binning's sink, calling pixel(outcome) after each ray.
template <class Sink, class Pixel>
RowStats MarchTilesInto(const Prepared& p, const kernels::CameraFrame& f, int tile0, int tile1,
                        Sink& sink, Pixel&& pixel) {
  RowStats s;
  const int tiles_x = (f.width + kTile - 1) / kTile;
  for (int tile = tile0; tile < tile1; ++tile) {
    const int x0 = (tile % tiles_x) * kTile, y0 = (tile / tiles_x) * kTile;
    const int x1 = std::min(x0 + kTile, f.width), y1 = std::min(y0 + kTile, f.height);
    for (int j = y0; j < y1; ++j) {
      for (int i = x0; i < x1; ++i) {
        const kernels::Ray ray = kernels::PixelSampleRay(f, p.params, i, j);
        const kernels::RayOutcome o = kernels::MarchRay(p.params, p.sampler, ray, sink);
        s.marched += o.marched;
        s.skipped += o.skipped;
        pixel(o);
      }
    }
  }
  return s;
}

// The joint histogram into `counts`; with a count array (metric_counts,
// p.metric_size entries) also each pixel's bins and each visible sample's
// contribution (docs/spec.md §5 "Other metrics").
RowStats MarchTiles(const Prepared& p, const kernels::CameraFrame& f, int tile0, int tile1,
                    SparseCounts* counts, uint64_t* metric_counts) {
  return kernels::WithCountingSink<uint64_t>(p.params, CountsTarget{counts}, p.colour_bins, [&](auto& sink) {
    if (metric_counts == nullptr) return MarchTilesInto(p, f, tile0, tile1, sink, [](const kernels::RayOutcome&) {});
    kernels::ContributionRun<ArrayTarget> run{{metric_counts}, p.layout};
    kernels::ContributingSink<std::remove_reference_t<decltype(sink)>, decltype(run)> both{sink, run};
    const RowStats s = MarchTilesInto(p, f, tile0, tile1, both, [&](const kernels::RayOutcome& o) {
      kernels::CountPixel(p.params, p.layout, o, [&](int i, uint32_t n) { metric_counts[i] += n; });
    });
    run.Flush();
    return s;
  });
}

// A worker's count array for one view (empty under data_colour_mi).
struct MetricCounts {
  std::vector<uint64_t> counts;
  uint64_t* data() { return counts.empty() ? nullptr : counts.data(); }
  void Clear() { std::fill(counts.begin(), counts.end(), 0); }
};

class CpuEngine : public Engine {
 public:
  explicit CpuEngine(const EngineOptions& o) {
    threads_ = o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency());
    threads_ = std::max(1, threads_);
  }

  EngineKind kind() const override { return EngineKind::kCpu; }
  std::string description() const override {
    return "cpu (" + std::to_string(threads_) + " thread" + (threads_ == 1 ? "" : "s") + ")";
  }

  StatusOr<std::shared_ptr<const ResidentVolume>> Upload(const Volume& volume,
                                                         NanPolicy nan_policy) override {
    Volume copy = volume;
    return UploadOwned(std::move(copy), nan_policy);
  }

  StatusOr<std::shared_ptr<const ResidentVolume>> UploadOwned(Volume&& volume,
                                                              NanPolicy nan_policy) override {
    VOPT_RETURN_IF_ERROR(ValidateVolume(volume, nan_policy));
    auto v = std::make_shared<CpuVolume>();
    DescribeVolume(volume, v.get());
    v->data = std::move(volume.data);
    v->device_bytes = v->data.size() * sizeof(float) + 2 * v->bricks.count() * sizeof(float);
    return std::shared_ptr<const ResidentVolume>(std::move(v));
  }

  std::vector<float> ReclaimStorage(std::shared_ptr<const ResidentVolume>&& volume) override {
    std::vector<float> storage;
    // use_count() == 1: ours is the only reference, and no one can make
    // another from it, so taking the data out is safe.
    if (volume && volume.use_count() == 1) {
      if (const auto* v = dynamic_cast<const CpuVolume*>(volume.get())) {
        storage = std::move(const_cast<CpuVolume*>(v)->data);
      }
    }
    volume.reset();
    return storage;
  }

  StatusOr<std::vector<ViewResult>> EvaluateViews(const ResidentVolume& volume,
                                                  const ViewConfig& config,
                                                  std::span<const Pose> poses,
                                                  const EvalControl& control) override {
    VOPT_ASSIGN_OR_RETURN(const CpuVolume* v, AsCpu(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    const Prepared p = Prepare(*v, config);
    std::vector<ViewResult> results(poses.size());
    std::atomic<bool> stop{false};
    std::mutex progress_mu;
    size_t done = 0;
    auto report = [&]() {
      if (!control.progress) return;
      std::lock_guard<std::mutex> lock(progress_mu);
      control.progress(++done, poses.size());
    };
    std::mutex poll_mu;  // the control's callback is not assumed thread-safe
    auto cancelled = [&]() {
      if (stop.load(std::memory_order_relaxed)) return true;
      if (!control.cancelled) return false;
      std::lock_guard<std::mutex> lock(poll_mu);
      if (control.cancelled()) stop = true;
      return stop.load(std::memory_order_relaxed);
    };
    const size_t pixels = static_cast<size_t>(config.camera.width) * config.camera.height;
    if (poses.size() >= 2 * static_cast<size_t>(threads_) && pixels <= kWholeViewPixels) {
      // Many views: each worker takes whole views, so nothing is merged,
      // and polls cancellation every kTilesPerPoll tiles of its view.
      std::atomic<size_t> next{0};
      RunWorkers([&](int) {
        SparseCounts counts(p.cells);
        MetricCounts metric{std::vector<uint64_t>(p.metric_size, 0)};
        for (size_t idx; (idx = next.fetch_add(1)) < poses.size();) {
          if (cancelled()) return;
          const auto t = Clock::now();
          counts.Clear();
          metric.Clear();
          const Pose pose = CanonicalPose(poses[idx]);
          const auto frame = MakeCameraFrame(*v, config.camera, pose);
          const int tiles = TileCount(frame);
          RowStats s;
          for (int t0 = 0; t0 < tiles; t0 += kTilesPerPoll) {
            if (t0 > 0 && cancelled()) return;
            const RowStats part =
                MarchTiles(p, frame, t0, std::min(tiles, t0 + kTilesPerPoll), &counts, metric.data());
            s.marched += part.marched;
            s.skipped += part.skipped;
          }
          results[idx] = Finish(pose, &counts, metric.data(), config, s, MsSince(t));
          report();
        }
      });
    } else {
      for (size_t idx = 0; idx < poses.size(); ++idx) {
        if (cancelled()) break;
        const auto t = Clock::now();
        SparseCounts counts(0);
        MetricCounts metric;
        RowStats s;
        const Status one = OneView(*v, p, config, poses[idx], &counts, &metric, &s, cancelled, control.yield);
        if (stop) break;  // cancelled: said below with the views done
        VOPT_RETURN_IF_ERROR(one);
        results[idx] = Finish(CanonicalPose(poses[idx]), &counts, metric.data(), config, s, MsSince(t));
        report();
      }
    }
    if (stop) return Cancelled("evaluation cancelled after " + std::to_string(done) + " of " +
                               std::to_string(poses.size()) + " views");
    return results;
  }

  StatusOr<JointHistogram> ViewHistogram(const ResidentVolume& volume, const ViewConfig& config,
                                         Pose pose, ViewResult* result) override {
    VOPT_ASSIGN_OR_RETURN(const CpuVolume* v, AsCpu(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    const Prepared p = Prepare(*v, config);
    const auto t = Clock::now();
    JointHistogram h;
    h.value_bins = config.metric.value_bins;
    h.colour_bins = p.colour_bins;
    RowStats s;
    SparseCounts counts(0);
    MetricCounts metric;
    VOPT_RETURN_IF_ERROR(OneView(*v, p, config, pose, &counts, &metric, &s, [] { return false; }, nullptr));
    if (result != nullptr) *result = Finish(CanonicalPose(pose), &counts, metric.data(), config, s, MsSince(t));
    h.counts = std::move(counts.counts);
    return h;
  }

  StatusOr<Image> Render(const ResidentVolume& volume, const ViewConfig& config,
                         Pose pose, const EvalControl& control) override {
    VOPT_ASSIGN_OR_RETURN(const CpuVolume* v, AsCpu(volume));
    VOPT_RETURN_IF_ERROR(ValidateViewConfig(config));
    const Prepared p = Prepare(*v, config);
    if (control.cancelled && control.cancelled()) return Cancelled("render cancelled before it started");
    const auto frame = MakeCameraFrame(*v, config.camera, CanonicalPose(pose));
    Image img;
    img.width = frame.width;
    img.height = frame.height;
    // The image is made in slabs of rows (about kYieldPixels pixels, the
    // control's yield called between two): each slab's memory is
    // touched only when it is reached (first-touch page faults of a 1 GiB
    // 16384^2 image take about a second), and within a slab rows go one at a
    // time to the workers, which poll cancellation every band of ~16k
    // pixels. A render past its deadline stops within milliseconds.
    const size_t total = static_cast<size_t>(img.width) * img.height * 4;
    img.rgba.reserve(total);
    const int slab = std::max(1, static_cast<int>(kYieldPixels) / std::max(1, frame.width));
    const int band = std::max(1, 16384 / std::max(1, frame.width));
    std::atomic<bool> stop{false};
    std::atomic<int> rows_done{0};
    std::mutex poll_mu;  // the control's callback is not assumed thread-safe
    auto poll = [&] {
      if (!control.cancelled) return false;
      std::lock_guard<std::mutex> lock(poll_mu);
      if (control.cancelled()) stop = true;
      return stop.load();
    };
    for (int j0 = 0; j0 < frame.height && !stop; j0 += slab) {
      const int j1 = std::min(frame.height, j0 + slab);
      if (j0 > 0 && control.yield) control.yield();
      if (poll()) break;
      img.rgba.resize(static_cast<size_t>(j1) * frame.width * 4, 255);
      std::atomic<int> next_row{j0};
      RunWorkers([&](int) {
        kernels::NullSink sink;
        int since_poll = 0;
        for (int j; !stop.load(std::memory_order_relaxed) && (j = next_row.fetch_add(1)) < j1;) {
          if (++since_poll >= band) {
            since_poll = 0;
            if (poll()) break;
          }
          for (int i = 0; i < frame.width; ++i) {
            const auto o =
                kernels::MarchRay(p.params, p.sampler, kernels::PixelSampleRay(frame, p.params, i, j), sink);
            PixelRgba8(o.r, o.g, o.b, o.a, config.camera.transparent,
                       &img.rgba[(static_cast<size_t>(j) * frame.width + i) * 4]);
          }
          rows_done.fetch_add(1, std::memory_order_relaxed);
        }
      });
    }
    if (stop) {
      return Cancelled("render cancelled after " + std::to_string(rows_done.load()) + " of " +
                       std::to_string(frame.height) + " rows");
    }
    return img;
  }

  MemoryInfo Memory() const override { return {}; }

 private:
  static StatusOr<const CpuVolume*> AsCpu(const ResidentVolume& volume) {
    const auto* v = dynamic_cast<const CpuVolume*>(&volume);
    if (v == nullptr) return FailedPrecondition("volume was not uploaded to the cpu engine");
    return v;
  }

  template <class F>
  void RunWorkers(F&& body) const {
    if (threads_ == 1) {
      body(0);
      return;
    }
    std::vector<std::thread> pool;
    pool.reserve(threads_);
    for (int w = 0; w < threads_; ++w) pool.emplace_back([&, w] { body(w); });
    for (auto& t : pool) t.join();
  }

  // One view split into tiles over the workers, each with its own
  // histogram, summed at the end (integer sums: order does not matter); the
  // tiles in passes of kTilesPerPass, `yield` (when set) called between two.
  template <class IsCancelled>
  Status OneView(const CpuVolume& v, const Prepared& p, const ViewConfig& config, Pose pose,
                 SparseCounts* counts, MetricCounts* metric, RowStats* stats, IsCancelled&& cancelled,
                 const std::function<void()>& yield) const {
    const auto frame = MakeCameraFrame(v, config.camera, CanonicalPose(pose));
    const int tiles = TileCount(frame);
    std::vector<SparseCounts> partial(threads_, SparseCounts(0));
    std::vector<MetricCounts> partial_metric(threads_, MetricCounts{std::vector<uint64_t>(p.metric_size, 0)});
    std::vector<RowStats> row_stats(threads_);
    std::atomic<bool> stopped{false};
    for (int t0 = 0; t0 < tiles && !stopped; t0 += kTilesPerPass) {
      const int t1 = std::min(tiles, t0 + kTilesPerPass);
      if (t0 > 0 && yield) yield();
      std::atomic<int> next{t0};
      RunWorkers([&](int w) {
        if (t0 == 0) partial[w].counts.assign(p.cells, 0);  // by its worker: first touch
        for (int b; (b = next.fetch_add(1)) < t1;) {
          if (cancelled()) {
            stopped = true;
            return;
          }
          const RowStats s = MarchTiles(p, frame, b, b + 1, &partial[w], partial_metric[w].data());
          row_stats[w].marched += s.marched;
          row_stats[w].skipped += s.skipped;
        }
      });
    }
    if (stopped) return Cancelled("evaluation cancelled");
    *counts = std::move(partial[0]);
    for (int w = 1; w < threads_; ++w) {
      for (uint32_t cell : partial[w].touched) counts->Add(cell, partial[w].counts[cell]);
    }
    *metric = std::move(partial_metric[0]);
    for (int w = 1; w < threads_; ++w) {
      for (size_t i = 0; i < p.metric_size; ++i) metric->counts[i] += partial_metric[w].counts[i];
    }
    for (const auto& s : row_stats) {
      stats->marched += s.marched;
      stats->skipped += s.skipped;
    }
    return Status::Ok();
  }

  static ViewResult Finish(Pose pose, SparseCounts* counts, const uint64_t* metric_counts, const ViewConfig& c,
                           const RowStats& s, double ms) {
    ViewResult r;
    r.pose = pose;
    const int l = c.metric.colour_levels;
    r.mi = ComputeMi(counts->counts.data(), c.metric.value_bins, l * l * l, c.metric,
                     &counts->SortedCells());
    if (metric_counts != nullptr) FinishViewMetrics(metric_counts, c.metric, &r.mi);
    r.samples_marched = s.marched;
    r.samples_skipped = s.skipped;
    r.elapsed_ms = ms;
    return r;
  }

  int threads_ = 1;
};

}  // namespace

std::unique_ptr<Engine> MakeCpuEngine(const EngineOptions& options) {
  return std::make_unique<CpuEngine>(options);
}

}  // namespace vopt::engine
