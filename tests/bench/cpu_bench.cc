// CPU engine benchmark (issue 2 targets): marched samples per second for a
// 256^2 view of a 256^3 float volume with default settings, and empty-space
// skipping against none on ironprot with tf_rainbow. Medians over poses and
// repeats; run by hand, figures go to docs/benchmarks.md.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "sample_stats.h"
#include "synthetic.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/view_sets.h"

using namespace vopt::engine;

namespace {

using vopt::testing::Median;

int g_threads = 1;

// Process CPU seconds: robust against other load on this shared machine
// (wall time is reported too; CPU time / threads is what an idle machine
// would show).
double CpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct Timing {
  double ms;                 // median wall time per view
  double marched_per_s;      // median wall rate
  double cpu_ms;             // median CPU time per view / threads
  uint64_t marched, skipped;
};

// Times two configurations alternately, view by view, so that load from
// other work on this shared machine hits both alike.
std::pair<Timing, Timing> TimePair(Engine& e, const ResidentVolume& v, const ViewConfig& a, const ViewConfig& b,
                                   const std::vector<Pose>& poses, int repeats) {
  std::vector<double> ms[2], rate[2], cpu[2];
  uint64_t marched[2] = {0, 0}, skipped[2] = {0, 0};
  for (int r = 0; r < repeats; ++r) {
    for (const Pose& p : poses) {
      for (int which = 0; which < 2; ++which) {
        const ViewConfig& c = which == 0 ? a : b;
        const double c0 = CpuSeconds();
        const auto t = std::chrono::steady_clock::now();
        auto res = e.EvaluateViews(v, c, std::span(&p, 1));
        const double dt = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
        if (!res.ok()) {
          std::fprintf(stderr, "%s\n", res.status().ToString().c_str());
          std::exit(1);
        }
        ms[which].push_back(dt);
        cpu[which].push_back((CpuSeconds() - c0) * 1e3 / g_threads);
        rate[which].push_back((*res)[0].samples_marched / (dt * 1e-3));
        if (r == 0) {
          marched[which] += (*res)[0].samples_marched;
          skipped[which] += (*res)[0].samples_skipped;
        }
      }
    }
  }
  auto make = [&](int w) { return Timing{Median(ms[w]), Median(rate[w]), Median(cpu[w]), marched[w], skipped[w]}; };
  return {make(0), make(1)};
}

// One line: wall and CPU-normalised medians; marched and total (marched +
// skipped) samples per second; the no-skipping line also gives the speed-up.
void Report(const char* name, const Timing& t, const Timing& skipping) {
  const double total = static_cast<double>(t.marched + t.skipped) / 3.0;  // per view (3 poses)
  const double marched = static_cast<double>(t.marched) / 3.0;
  std::printf("%-38s wall %7.1f ms  cpu/threads %7.1f ms  marched %6.1f M/s  all samples %6.1f M/s  skipped %3.0f%%",
              name, t.ms, t.cpu_ms, marched / (t.cpu_ms * 1e3), total / (t.cpu_ms * 1e3),
              100.0 * t.skipped / std::max<uint64_t>(1, t.marched + t.skipped));
  if (&t != &skipping) std::printf("  skipping speed-up %.2fx (cpu) %.2fx (wall)", t.cpu_ms / skipping.cpu_ms, t.ms / skipping.ms);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 3;
  const bool with_map = !(argc > 2 && std::string(argv[2]) == "--no-map");
  auto engine = CreateEngine(EngineKind::kCpu).value();
  g_threads = static_cast<int>(std::thread::hardware_concurrency());
  std::printf("engine: %s\n", engine->description().c_str());
  const std::vector<Pose> poses = {{0.3, 0.2}, {1.9, -0.4}, {-2.4, 0.9}};

  // 1. 256^3 float, 256^2, defaults (skipping on, as shipped).
  {
    auto vol = engine->Upload(vopt::testing::MakeBlobs(256), NanPolicy::kReject).value();
    ViewConfig c;
    c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
    ViewConfig no_skip = c;
    no_skip.metric.empty_space_skipping = false;
    const auto [on, off] = TimePair(*engine, *vol, c, no_skip, poses, repeats);
    Report("blobs 256^3 f32, 256^2, skipping", on, on);
    Report("blobs 256^3 f32, 256^2, no skipping", off, on);
  }
  // 2. ironprot + tf_rainbow: skipping against none.
  {
    auto vol_or = ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
    auto tf_or = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
    if (!vol_or.ok() || !tf_or.ok()) {
      std::fprintf(stderr, "cannot read test data: %s %s\n", vol_or.status().ToString().c_str(),
                   tf_or.status().ToString().c_str());
      return 1;
    }
    auto vol = engine->Upload(*vol_or, NanPolicy::kReject).value();
    ViewConfig c;
    c.tf = BuildTransferFunction(*tf_or).value();
    ViewConfig no_skip = c;
    no_skip.metric.empty_space_skipping = false;
    const auto [on, off] = TimePair(*engine, *vol, c, no_skip, poses, repeats * 3);
    Report("ironprot 68^3, 256^2, skipping", on, on);
    Report("ironprot 68^3, 256^2, no skipping", off, on);
    // What the 512x512 joint histogram costs: the same views into 64x64.
    ViewConfig small = c;
    small.metric.value_bins = 64;
    small.metric.colour_levels = 4;
    const auto [big_h, small_h] = TimePair(*engine, *vol, c, small, poses, repeats * 3);
    Report("ironprot 68^3, 256^2, skipping, 512x512", big_h, big_h);
    Report("ironprot 68^3, 256^2, skipping, 64x64", small_h, small_h);
    // A 36x36 map at the paper's scale, batched.
    if (!with_map) return 0;
    const auto grid = GridViews(36, 36);
    const auto t = std::chrono::steady_clock::now();
    auto r = engine->EvaluateViews(*vol, c, grid);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    std::printf("ironprot 36x36 map at 256^2:        %8.2f s (%s)\n", s, r.ok() ? "ok" : "failed");
  }
  return 0;
}
