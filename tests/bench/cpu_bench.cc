// CPU engine benchmark (issue 2 targets): marched samples per second for a
// 256^2 view of a 256^3 float volume with default settings, and empty-space
// skipping against none on ironprot with tf_rainbow. Medians over poses and
// repeats; run by hand, figures go to docs/benchmarks.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "synthetic.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/view_sets.h"

using namespace vopt::engine;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Timing {
  double ms;                 // median per view
  double marched_per_s;      // median rate
  uint64_t marched, skipped;
};

Timing TimeViews(Engine& e, const ResidentVolume& v, const ViewConfig& c, const std::vector<Pose>& poses, int repeats) {
  std::vector<double> ms, rate;
  uint64_t marched = 0, skipped = 0;
  for (int r = 0; r < repeats; ++r) {
    for (const Pose& p : poses) {
      const auto t = std::chrono::steady_clock::now();
      auto res = e.EvaluateViews(v, c, std::span(&p, 1));
      const double dt = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
      if (!res.ok()) {
        std::fprintf(stderr, "%s\n", res.status().ToString().c_str());
        std::exit(1);
      }
      ms.push_back(dt);
      rate.push_back((*res)[0].samples_marched / (dt * 1e-3));
      if (r == 0) {
        marched += (*res)[0].samples_marched;
        skipped += (*res)[0].samples_skipped;
      }
    }
  }
  return {Median(ms), Median(rate), marched, skipped};
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::atoi(argv[1]) : 3;
  const bool with_map = !(argc > 2 && std::string(argv[2]) == "--no-map");
  auto engine = CreateEngine(EngineKind::kCpu).value();
  std::printf("engine: %s\n", engine->description().c_str());
  const std::vector<Pose> poses = {{0.3, 0.2}, {1.9, -0.4}, {-2.4, 0.9}};

  // 1. 256^3 float, 256^2, defaults (skipping on, as shipped).
  {
    auto vol = engine->Upload(vopt::testing::MakeBlobs(256), NanPolicy::kReject).value();
    ViewConfig c;
    c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
    const Timing on = TimeViews(*engine, *vol, c, poses, repeats);
    c.metric.empty_space_skipping = false;
    const Timing off = TimeViews(*engine, *vol, c, poses, repeats);
    std::printf("blobs 256^3 f32, 256^2, defaults:   %8.1f ms/view  %6.1f M marched/s  (skipped %.0f%%)\n", on.ms,
                on.marched_per_s / 1e6, 100.0 * on.skipped / (on.marched + on.skipped));
    std::printf("blobs 256^3 f32, 256^2, no skipping:%8.1f ms/view  %6.1f M marched/s  speed-up from skipping %.2fx\n",
                off.ms, off.marched_per_s / 1e6, off.ms / on.ms);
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
    const Timing on = TimeViews(*engine, *vol, c, poses, repeats * 3);
    c.metric.empty_space_skipping = false;
    const Timing off = TimeViews(*engine, *vol, c, poses, repeats * 3);
    std::printf("ironprot 68^3, 256^2, skipping:     %8.2f ms/view  %6.1f M marched/s  (skipped %.0f%%)\n", on.ms,
                on.marched_per_s / 1e6, 100.0 * on.skipped / (on.marched + on.skipped));
    std::printf("ironprot 68^3, 256^2, no skipping:  %8.2f ms/view  %6.1f M marched/s  speed-up from skipping %.2fx\n",
                off.ms, off.marched_per_s / 1e6, off.ms / on.ms);
    // A 36x36 map at the paper's scale, batched.
    if (!with_map) return 0;
    c.metric.empty_space_skipping = true;
    const auto grid = GridViews(36, 36);
    const auto t = std::chrono::steady_clock::now();
    auto r = engine->EvaluateViews(*vol, c, grid);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    std::printf("ironprot 36x36 map at 256^2:        %8.2f s (%s)\n", s, r.ok() ? "ok" : "failed");
  }
  return 0;
}
