// Scheduling benchmark (issue targets in docs/benchmarks.md):
// 1. A push of a small volume (32^3) to scene B, alone and while scene A
//    runs a 36x36 map: the push must land within its solo time plus one of
//    A's batches (the map's engine time over its batches).
// 2. An explicit BestView right after a push to a watched scene (whose
//    automatic search is then queued): wall time (submit to answer) against
//    the query's own engine time; target <= 1.2x. Also the same query on a
//    scene with no automatic search (its wall: the delay the search adds).
// Medians of --repeats runs.
//
//   scheduling_bench [--engine cpu|cuda] [--size 128] [--image 128] [--repeats 5]
//                    [--turn-views N]  (CoreOptions::turn_views; default the engine's)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "sample_stats.h"
#include "synthetic.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/queries.h"
#include "vopt/engine/view_sets.h"

using namespace vopt;
using Clock = std::chrono::steady_clock;

namespace {

using vopt::testing::Median;

double Ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

class NullSink : public core::SteeringSink {
 public:
  void OnPose(const std::string&, const core::StepResult&) override {}
  void OnEnd(const engine::Status&) override {}
  bool closed() const override { return false; }
};

core::SceneSettings Settings(int img) {
  core::SceneSettings s = core::DefaultSceneSettings();
  s.view.camera.width = s.view.camera.height = img;
  s.auto_search = core::AutoSearch::kWhenWatched;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  std::string engine_name = "cpu";
  int size = 128, img = 128, repeats = 5, turn_views = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--engine") engine_name = v;
    else if (a == "--size") size = std::atoi(v.c_str());
    else if (a == "--image") img = std::atoi(v.c_str());
    else if (a == "--repeats") repeats = std::atoi(v.c_str());
    else if (a == "--turn-views") turn_views = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (turn_views < 0) {
    std::fprintf(stderr, "--turn-views %d: expected a positive count, or 0 for the engine's\n", turn_views);
    return 2;
  }
  auto e = engine::CreateEngine(engine_name == "cuda" ? engine::EngineKind::kCuda : engine::EngineKind::kCpu);
  if (!e.ok()) {
    std::fprintf(stderr, "engine: %s\n", e.status().message().c_str());
    return 1;
  }
  const std::string desc = (*e)->description();
  const size_t per_turn = core::TurnViewsFor(turn_views, (*e)->kind());
  // The map's engine turns, as the core reports them.
  std::mutex turns_mu;
  std::vector<double> map_turns;
  core::CoreOptions options;
  options.turn_views = turn_views;
  options.on_engine_call = [&](core::CoreOptions::Call call, double ms, size_t) {
    if (call != core::CoreOptions::kMap) return;
    std::lock_guard<std::mutex> lock(turns_mu);
    map_turns.push_back(ms);
  };
  core::SceneCore core(std::move(e).value(), std::move(options));
  std::printf("engine: %s; scene A %d^3 at %d^2; median of %d; %zu views a turn\n", desc.c_str(), size, img, repeats,
              per_turn);
  if (!core.CreateScene("A", Settings(img)).ok() || !core.CreateScene("B", Settings(img)).ok()) return 1;
  const engine::Volume big = testing::MakeBlobs(size);
  const engine::Volume small = testing::MakeNoisy(32);
  if (!core::LandNow(core, "A", big, {}).ok()) return 1;

  // 1. Push to B, alone and under A's map.
  std::vector<double> solo, loaded, batch, longest;
  const auto grid = engine::GridViews(36, 36);
  for (int r = 0; r < repeats; ++r) {
    core::TimestepMeta m;
    m.step = 2 * r;
    const auto t0 = Clock::now();
    if (!core::LandNow(core, "B", small, m).ok()) return 1;
    solo.push_back(Ms(t0, Clock::now()));

    // A fresh map each time (the cache keeps a timestep's views): new step for A.
    core::TimestepMeta ma;
    ma.step = r + 1;
    if (!core::LandNow(core, "A", big, ma).ok()) return 1;
    std::promise<double> map_engine;
    std::atomic<int> progress{0};
    core.Map("A", grid, [&](size_t, size_t) { ++progress; }, {}, [&](engine::StatusOr<core::MapReply> rep) {
      map_engine.set_value(rep.ok() ? rep->engine_ms : -1);
    });
    while (progress.load() < 2) std::this_thread::sleep_for(std::chrono::microseconds(200));
    m.step = 2 * r + 1;
    const auto t1 = Clock::now();
    if (!core::LandNow(core, "B", small, m).ok()) return 1;
    loaded.push_back(Ms(t1, Clock::now()));
    map_engine.get_future().get();
    std::lock_guard<std::mutex> lock(turns_mu);
    batch.push_back(Median(map_turns));
    longest.push_back(*std::max_element(map_turns.begin(), map_turns.end()));
    map_turns.clear();
  }
  const double s = Median(solo), l = Median(loaded), b = Median(batch), w = Median(longest);
  std::printf("push 32^3 to B: solo %.2f ms; during A's 36x36 map %.2f ms; the map's engine turns (%zu views): median "
              "%.2f ms, longest %.2f ms; target solo + one turn = %.2f ms (longest turn): %s\n",
              s, l, per_turn, b, w, s + w, l <= s + w ? "met" : "MISSED");

  // 2. BestView right after a push to a watched scene, and the same on a
  // scene with no automatic search (what the query costs with nothing to
  // preempt: it then does the new timestep's first-use work itself).
  auto sink = std::make_shared<NullSink>();
  if (!core.Watch("A", sink, false).ok()) return 1;
  core::SceneSettings quiet = Settings(img);
  quiet.auto_search = core::AutoSearch::kNever;
  if (!core.CreateScene("C", quiet).ok()) return 1;
  std::vector<double> ratio, wall_ms, engine_ms, alone_wall, alone_engine;
  for (int r = 0; r < repeats; ++r) {
    core::TimestepMeta m;
    m.step = 100 + r;
    for (const char* name : {"A", "C"}) {
      engine::Volume v = testing::MakeOrbitingBlobs(size, r);
      if (!core::LandNow(core, name, v, m).ok()) return 1;
      core::BestViewQuery q;
      q.warm_start = false;
      const auto t0 = Clock::now();
      auto rep = core::BestViewNow(core, name, q);
      const double wall = Ms(t0, Clock::now());
      if (!rep.ok()) return 1;
      if (name[0] == 'A') {
        wall_ms.push_back(wall);
        engine_ms.push_back(rep->engine_ms);
        ratio.push_back(wall / rep->engine_ms);
      } else {
        alone_wall.push_back(wall);
        alone_engine.push_back(rep->engine_ms);
      }
      core.WaitIdle(std::chrono::seconds(600));  // the automatic search, resumed after it
    }
  }
  std::printf("BestView right after a push (watched scene, automatic search queued): wall %.1f ms, engine %.1f ms, "
              "ratio %.3f (target <= 1.2: %s); with no automatic search: wall %.1f ms, engine %.1f ms (delay %+.1f ms)\n",
              Median(wall_ms), Median(engine_ms), Median(ratio), Median(ratio) <= 1.2 ? "met" : "MISSED",
              Median(alone_wall), Median(alone_engine), Median(wall_ms) - Median(alone_wall));
  return 0;
}
