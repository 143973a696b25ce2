// CUDA engine benchmarks (docs/benchmarks.md, "CUDA engine"). No gRPC or
// protobuf: links vopt_engine, vopt_io and the CUDA engine's variants build
// (vopt_engine_cuda_variants: kernel variants by environment, kernel timer;
// docs/gpu.md), runs on a bare GPU machine.
//
//   gpu_bench [--quick] [--min-size N] [--max-size N] [--profile] [--no-search]
//             [--hist run|shared|global] [--block 256|64|32] [--order row|centre]
//             [--binning nearest|linear] [--sample-offset centre|r2] [--bins B]
//   gpu_bench --linear-ab [--linear-sinks run128,run,noflush] [--map-reps N]
//
// For each volume (synthetic N^3 float and the ironprot volume upsampled
// trilinearly to N^3, N = 128, 256, 512, 1024) and image (256^2, 512^2,
// 1024^2), with the default metric and the rainbow TF: kernel ms per view
// (median), G samples/s marched, the histogram kernel's time over the
// render-only variant of the same kernel (NullSink), the fast path's MI
// error, the 36x36 map and the best-view search (default strategy); for
// 256^3 at 512^2 also the kernel variants, small batches and the targets.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "bench_volumes.h"
#include "sample_stats.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/view_sets.h"
#ifdef VOPT_GPU_BENCH_CUDA
#include "cuda/cuda_variants.h"  // the engine's variants build
#endif

namespace {

using vopt::testing::Median;

using namespace vopt::engine;
using vopt::bench::Synthetic;
using vopt::bench::Upsample;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Timing {
  double kernel_ms_per_view = 0.0;
  double wall_ms_per_view = 0.0;
  double gsamples_per_s = 0.0;
  std::vector<ViewResult> results;
};

// Kernel time of the last EvaluateViews batch (all chunks).
double LastKernelMs() {
#ifdef VOPT_GPU_BENCH_CUDA
  return vopt::engine::cuda_variants::LastKernelMs();
#else
  return 0.0;
#endif
}

// The kernel variant the engine (its variants build, cuda_variants.h)
// launches: VOPT_CUDA_HIST, VOPT_CUDA_BLOCK, VOPT_CUDA_ORDER.
struct Kernel {
  std::string hist = "run";  // the engine's defaults
  std::string block = "64";
  std::string order = "centre";
  std::string Name() const { return hist + "/" + block + (order == "row" ? "" : "/" + order); }
};
Kernel g_default_kernel;

void UseKernel(const Kernel& k) {
  setenv("VOPT_CUDA_HIST", k.hist.c_str(), 1);
  setenv("VOPT_CUDA_BLOCK", k.block.c_str(), 1);
  setenv("VOPT_CUDA_ORDER", k.order.c_str(), 1);
}

Timing TimeBatch(Engine& e, const ResidentVolume& v, const ViewConfig& c,
                 const std::vector<Pose>& poses, const char* variant, int reps) {
  Kernel k = g_default_kernel;
  if (std::strcmp(variant, "default") != 0) k.hist = variant;
  UseKernel(k);
  Timing t;
  std::vector<double> kms, wms;
  uint64_t marched = 0;
  for (int r = 0; r < reps + 1; ++r) {  // the first is a warm-up
    const auto a = Clock::now();
    auto res = e.EvaluateViews(v, c, poses);
    const auto b = Clock::now();
    if (!res.ok()) {
      std::fprintf(stderr, "EvaluateViews: %s\n", res.status().ToString().c_str());
      std::exit(1);
    }
    if (r == 0) continue;
    kms.push_back(LastKernelMs() / poses.size());
    wms.push_back(Ms(a, b) / poses.size());
    marched = 0;
    for (const auto& x : res.value()) marched += x.samples_marched;
    t.results = std::move(res.value());
  }
  UseKernel(g_default_kernel);
  t.kernel_ms_per_view = Median(kms);
  t.wall_ms_per_view = Median(wms);
  t.gsamples_per_s = marched / poses.size() / (t.kernel_ms_per_view * 1e6);
  return t;
}

// The 36 x 36 map through one EvaluateViews call: median wall and kernel ms
// of `reps` runs after a warm-up.
struct MapTiming {
  double wall_ms = 0.0, kernel_ms = 0.0;
};
MapTiming TimeMap(Engine& e, const ResidentVolume& v, const ViewConfig& c, int reps) {
  const auto grid = GridViews(36, 36);
  const Timing t = TimeBatch(e, v, c, grid, "default", reps);
  const double n = static_cast<double>(grid.size());
  return {t.wall_ms_per_view * n, t.kernel_ms_per_view * n};
}

// A best-view search with the engine's default search (DefaultSearch: its
// scan at the scan's resolution where it sets one): median wall and kernel
// ms of `reps` searches after a warm-up; rounds are EvaluateViews batches.
struct SearchTiming {
  double wall_ms = 0.0, kernel_ms = 0.0, best_mi = 0.0;
  int evaluations = 0, rounds = 0;
};
SearchTiming TimeSearch(Engine& e, const ResidentVolume& v, const ViewConfig& c, int reps,
                        bool speculate = false) {
  int rounds = 0;
  double round_kernel_ms = 0.0;
  OptimiserOptions o = DefaultSearch(e.kind());
  o.speculate = o.speculate || speculate;
  auto counted = [&](const ViewConfig& config) -> BatchEvaluator {
    return [&, config](std::span<const Pose> ps) {
      auto r = e.EvaluateViews(v, config, ps);
      ++rounds;
      round_kernel_ms += LastKernelMs();
      return r;
    };
  };
  BatchEvaluator eval = counted(c), scan_eval = counted(ScanConfig(c, o));
  SearchTiming t;
  std::vector<double> wall, kernel;
  for (int rep = 0; rep < reps + 1; ++rep) {
    rounds = 0;
    round_kernel_ms = 0.0;
    const auto a = Clock::now();
    auto res = FindBestView(eval, o, scan_eval);
    const auto b = Clock::now();
    if (!res.ok()) {
      std::fprintf(stderr, "best view: %s\n", res.status().ToString().c_str());
      std::exit(1);
    }
    if (rep == 0) continue;
    wall.push_back(Ms(a, b));
    kernel.push_back(round_kernel_ms);
    t.evaluations = res.value().evaluations;
    t.rounds = rounds;
    t.best_mi = res.value().best.mi.mi_bits;
  }
  t.wall_ms = Median(wall);
  t.kernel_ms = Median(kernel);
  return t;
}

// --linear-ab: LINEAR binning's sinks (VOPT_CUDA_LINEAR, march_kernel.h's
// LinearSink) against NEAREST in one process, on synth256 and ironprot-up256
// at 512^2: per estimator and sink the batch's kernel ms per view and its
// ratio to the render-only kernel, one view's kernel ms, the 36 x 36 map and
// the default best view (medians), and whether the batch's MIs equal the
// first sink's bit for bit (`noflush`, a diagnostic, writes no counts).
void LinearAb(Engine& engine, const ViewConfig& base, const std::vector<std::string>& sinks, int map_reps) {
  std::printf("\n| volume | binning / offset | LINEAR sink | hist ms/view | render-only ms/view | ratio | 1 view ms | "
              "map 36x36 wall ms | map kernel ms | best view wall ms | best view kernel ms | evals | rounds | "
              "MI equal to the first sink's |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (const char* name : {"synth256", "ironprot-up256"}) {
    Volume host;
    if (name[0] == 'i') {
      auto src = ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
      if (!src.ok()) continue;
      host = Upsample(src.value(), 256);
    } else {
      host = Synthetic(256);
    }
    auto up = engine.Upload(host, NanPolicy::kReject);
    if (!up.ok()) {
      std::printf("skip %s: %s\n", name, up.status().ToString().c_str());
      continue;
    }
    const auto& vol = *up.value();
    struct Row {
      Binning b;
      SampleOffset o;
      std::string sink;
    };
    std::vector<Row> rows = {{Binning::kNearest, SampleOffset::kCentre, "-"}, {Binning::kNearest, SampleOffset::kR2, "-"}};
    for (const auto& k : sinks) rows.push_back({Binning::kLinear, SampleOffset::kR2, k});
    const auto poses = FibonacciViews(29);
    std::vector<double> run_mi;
    for (const Row& row : rows) {
      ViewConfig c = base;
      c.camera.width = c.camera.height = 512;
      c.metric.binning = row.b;
      c.metric.sample_offset = row.o;
      setenv("VOPT_CUDA_LINEAR", row.sink == "-" ? "run" : row.sink.c_str(), 1);
      const Timing h = TimeBatch(engine, vol, c, poses, "default", 5);
      const Timing r = TimeBatch(engine, vol, c, poses, "none", 5);
      const std::vector<Pose> one(poses.begin(), poses.begin() + 1);
      const Timing s1 = TimeBatch(engine, vol, c, one, "default", 15);
      std::string equal = "-";
      if (row.b == Binning::kLinear) {
        std::vector<double> mi;
        for (const auto& x : h.results) mi.push_back(x.mi.mi_bits);
        if (run_mi.empty()) run_mi = mi;
        equal = mi == run_mi ? "yes" : "NO";
      }
      MapTiming map;
      SearchTiming search;
      const bool diagnostic = row.sink == "noflush";  // its counts are not the histogram
      if (!diagnostic) {
        map = TimeMap(engine, vol, c, map_reps);
        search = TimeSearch(engine, vol, c, 5);
      }
      std::printf("| %s | %s / %s | %s | %.3f | %.3f | %.2f | %.3f | %.0f | %.0f | %.1f | %.1f | %d | %d | %s |\n", name,
                  ToString(row.b), ToString(row.o), row.sink.c_str(), h.kernel_ms_per_view, r.kernel_ms_per_view,
                  h.kernel_ms_per_view / r.kernel_ms_per_view, s1.kernel_ms_per_view, map.wall_ms, map.kernel_ms,
                  search.wall_ms, search.kernel_ms, search.evaluations, search.rounds, equal.c_str());
      std::fflush(stdout);
    }
    unsetenv("VOPT_CUDA_LINEAR");
  }
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  int max_size = 1024, min_size = 128;
  bool profile = false;  // one row (synth256 at 512^2) and exit: for ncu
  bool no_search = false;  // table only: no map or search per row, no target section
  bool linear_ab = false;  // LinearAb only
  std::vector<std::string> linear_sinks = {"run128", "run", "noflush"};
  int map_reps = 3;
  MetricOptions metric;  // --binning, --sample-offset (docs/spec.md §3-4); else the defaults
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    if (std::strcmp(argv[i], "--profile") == 0) profile = quick = true;
    if (std::strcmp(argv[i], "--max-size") == 0 && i + 1 < argc) max_size = std::atoi(argv[++i]);
    if (std::strcmp(argv[i], "--min-size") == 0 && i + 1 < argc) min_size = std::atoi(argv[++i]);
    if (std::strcmp(argv[i], "--hist") == 0 && i + 1 < argc) g_default_kernel.hist = argv[++i];
    if (std::strcmp(argv[i], "--block") == 0 && i + 1 < argc) g_default_kernel.block = argv[++i];
    if (std::strcmp(argv[i], "--order") == 0 && i + 1 < argc) g_default_kernel.order = argv[++i];
    if (std::strcmp(argv[i], "--no-search") == 0) no_search = true;
    if (std::strcmp(argv[i], "--linear-ab") == 0) linear_ab = true;
    if (std::strcmp(argv[i], "--linear-sinks") == 0 && i + 1 < argc) {
      linear_sinks.clear();
      for (std::string list = argv[++i]; !list.empty();) {
        const size_t comma = list.find(',');
        linear_sinks.push_back(list.substr(0, comma));
        list = comma == std::string::npos ? "" : list.substr(comma + 1);
      }
    }
    if (std::strcmp(argv[i], "--map-reps") == 0 && i + 1 < argc) map_reps = std::atoi(argv[++i]);
    if (std::strcmp(argv[i], "--binning") == 0 && i + 1 < argc) {
      metric.binning = std::strcmp(argv[++i], "linear") == 0 ? Binning::kLinear : Binning::kNearest;
    }
    if (std::strcmp(argv[i], "--bins") == 0 && i + 1 < argc) metric.value_bins = std::atoi(argv[++i]);
    if (std::strcmp(argv[i], "--sample-offset") == 0 && i + 1 < argc) {
      metric.sample_offset = std::strcmp(argv[++i], "r2") == 0 ? SampleOffset::kR2 : SampleOffset::kCentre;
    }
  }
  UseKernel(g_default_kernel);
#ifdef VOPT_GPU_BENCH_CUDA
  auto made = vopt::engine::cuda_variants::MakeCudaEngine();
#else
  StatusOr<std::unique_ptr<Engine>> made = Unimplemented("the CUDA engine is not compiled in");
#endif
  if (!made.ok()) {
    std::printf("gpu_bench: %s\n", made.status().ToString().c_str());
    return 0;
  }
  auto& engine = *made.value();
  ViewConfig base;
  base.metric.binning = metric.binning;
  base.metric.sample_offset = metric.sample_offset;
  base.metric.value_bins = metric.value_bins;
  std::printf("# engine: %s; hist kernel %s; binning %s, sample offset %s, %d value bins\n",
              engine.description().c_str(), g_default_kernel.Name().c_str(), ToString(base.metric.binning),
              ToString(base.metric.sample_offset), base.metric.value_bins);

  {
    auto spec = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
    auto tf = BuildTransferFunction(spec.ok() ? spec.value() : DefaultTransferFunctionSpec());
    base.tf = tf.value();
  }
  if (linear_ab) {
    LinearAb(engine, base, linear_sinks, map_reps);
    return 0;
  }

  struct Case {
    std::string name;
    int n;
  };
  std::vector<Case> volumes;
  for (const char* kind : {"synth", "ironprot-up"}) {
    for (int n : {128, 256, 512, 1024}) {
      if (n >= min_size && n <= max_size) volumes.push_back({kind + std::to_string(n), n});
    }
  }
  if (profile) volumes = {{"synth256", 256}};
  const std::vector<int> images = quick ? std::vector<int>{512} : std::vector<int>{256, 512, 1024};

  std::printf("\n| volume | image | views | hist ms/view | render-only ms/view | ratio | G samples/s (hist) | "
              "G samples/s (render-only) | wall ms/view | fast ms/view | max dMI fast (bits) | skipped %% | "
              "map 36x36 ms | best view ms |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  std::vector<std::string> extra;
  for (const auto& vc : volumes) {
    const auto g0 = Clock::now();
    Volume host;
    if (vc.name.rfind("ironprot", 0) == 0) {
      auto src = ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
      if (!src.ok()) {
        std::printf("skip %s: %s\n", vc.name.c_str(), src.status().ToString().c_str());
        continue;
      }
      host = Upsample(src.value(), vc.n);
    } else {
      host = Synthetic(vc.n);
    }
    const auto g1 = Clock::now();
    auto up = engine.Upload(host, NanPolicy::kReject);
    const auto g2 = Clock::now();
    if (!up.ok()) {
      std::printf("skip %s: %s\n", vc.name.c_str(), up.status().ToString().c_str());
      continue;
    }
    host.data.clear();
    host.data.shrink_to_fit();
    extra.push_back("# " + vc.name + ": generated in " + std::to_string(Ms(g0, g1)) + " ms, uploaded in " +
                    std::to_string(Ms(g1, g2)) + " ms");
    const auto& vol = *up.value();
    for (int img : images) {
      ViewConfig c = base;
      c.camera.width = c.camera.height = img;
      const double work = static_cast<double>(vc.n) * img * img;  // ~ samples per view
      int views = static_cast<int>(std::clamp(4.0e10 / work / 20.0, 8.0, 64.0));
      const int reps = quick ? 3 : 5;
      const auto poses = FibonacciViews(views);
      const Timing h = TimeBatch(engine, vol, c, poses, "default", reps);
      const Timing r = TimeBatch(engine, vol, c, poses, "none", reps);
      ViewConfig fc = c;
      fc.metric.sampling = Sampling::kFast;
      const Timing f = TimeBatch(engine, vol, fc, poses, "default", reps);
      double dmi = 0.0;
      uint64_t marched = 0, skipped = 0;
      for (size_t k = 0; k < poses.size(); ++k) {
        dmi = std::max(dmi, std::fabs(h.results[k].mi.mi_bits - f.results[k].mi.mi_bits));
        marched += h.results[k].samples_marched;
        skipped += h.results[k].samples_skipped;
      }
      if (profile) {
        std::printf("| %s | %d² | %d | %.3f | %.3f | %.2f |\n", vc.name.c_str(), img, views, h.kernel_ms_per_view,
                    r.kernel_ms_per_view, h.kernel_ms_per_view / r.kernel_ms_per_view);
        return 0;
      }
      // The map and the search of every case; one map run where it is long.
      MapTiming map;
      SearchTiming search;
      if (!no_search) {
        map = TimeMap(engine, vol, c, h.wall_ms_per_view * 1296 > 1500.0 ? 1 : 3);
        search = TimeSearch(engine, vol, c, 3);
      }
      std::printf("| %s | %d² | %d | %.3f | %.3f | %.2f | %.1f | %.1f | %.3f | %.3f | %.2g | %.0f | %.0f | %.1f |\n",
                  vc.name.c_str(), img, views, h.kernel_ms_per_view, r.kernel_ms_per_view,
                  h.kernel_ms_per_view / r.kernel_ms_per_view, h.gsamples_per_s, r.gsamples_per_s,
                  h.wall_ms_per_view, f.kernel_ms_per_view, dmi,
                  100.0 * skipped / std::max<double>(1.0, marched + skipped), map.wall_ms, search.wall_ms);
      std::fflush(stdout);
      if (vc.n == 256 && img == 512 && !no_search) {
        // Histogram variants and block shapes on the target case, and the
        // kernel time of small batches (a Nelder-Mead round is 1-2 views).
        const std::vector<Kernel> kernels = {
            {"shared", "256", "row"}, {"run", "256", "row"},    {"run", "64", "row"},  {"run", "256", "centre"},
            {"run", "64", "centre"},  {"run", "32", "centre"},  {"none", "64", "centre"}};
        for (const Kernel& k : kernels) {
          const Kernel saved = g_default_kernel;
          g_default_kernel = k;
          const Timing t = TimeBatch(engine, vol, c, poses, "default", reps);
          std::string small;
          for (int batch : {1, 2, 4}) {
            const std::vector<Pose> few(poses.begin(), poses.begin() + batch);
            const Timing s1 = TimeBatch(engine, vol, c, few, "default", 15);
            char b[64];
            std::snprintf(b, sizeof b, " %d:%.3f", batch, s1.kernel_ms_per_view * batch);
            small += b;
          }
          g_default_kernel = saved;
          UseKernel(g_default_kernel);
          char line[320];
          std::snprintf(line, sizeof line,
                        "variant %-10s %s %d²: %.3f ms/view kernel, %.1f G samples/s, ratio %.2f to render-only "
                        "(the table's); batch of n views, kernel ms:%s",
                        k.Name().c_str(), vc.name.c_str(), img, t.kernel_ms_per_view, t.gsamples_per_s,
                        t.kernel_ms_per_view / r.kernel_ms_per_view, small.c_str());
          extra.push_back(line);
        }
      }
      if (vc.n == 256 && img == 512 && !no_search) {
        char line[320];
        const MapTiming m = TimeMap(engine, vol, c, 3);
        std::snprintf(line, sizeof line,
                      "map 36x36 %s %d²: %.1f ms wall (median of 3), kernel %.1f ms, target 500 ms: %s",
                      vc.name.c_str(), img, m.wall_ms, m.kernel_ms, m.wall_ms <= 500.0 ? "met" : "missed");
        extra.push_back(line);
        // Best-view search, default strategy, per kernel variant and path.
        struct Search {
          bool fast;
          Kernel kernel;
          bool speculate = false;
        };
        const Search searches[] = {
            {false, g_default_kernel},          {true, g_default_kernel},           {false, g_default_kernel, true},
            {false, {"shared", "256", "row"}},  {false, {"run", "64", "row"}},      {false, {"run", "256", "centre"}},
            {false, {"run", "32", "centre"}}};
        for (const auto& [fast, kernel, speculate] : searches) {
          UseKernel(kernel);
          ViewConfig bc = c;
          if (fast) bc.metric.sampling = Sampling::kFast;
          const SearchTiming t = TimeSearch(engine, vol, bc, 5, speculate);
          std::snprintf(line, sizeof line,
                        "best view%s%s %s %s %d²: %.1f ms (median of 5; kernel %.1f ms), %d evaluations in %d rounds, "
                        "best MI %.4f bits, target 30 ms: %s",
                        fast ? " (fast)" : "", speculate ? " (speculate)" : "", kernel.Name().c_str(), vc.name.c_str(),
                        img, t.wall_ms, t.kernel_ms, t.evaluations, t.rounds, t.best_mi,
                        t.wall_ms <= 30.0 ? "met" : "missed");
          extra.push_back(line);
        }
        UseKernel(g_default_kernel);
      }
    }
  }
  std::printf("\n");
  for (const auto& s : extra) std::printf("%s\n", s.c_str());
  return 0;
}
