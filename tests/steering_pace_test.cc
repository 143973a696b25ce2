// The automatic search at the simulation's pace (docs/design.md
// "Scheduling"): a search that has started runs to its end on its timestep
// and publishes that pose while newer pushes land; the next search starts
// on the latest timestep. Checked with an engine slowed so that one search
// lasts many pushes.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include "scene_fixtures.h"
#include "scene_test_engine.h"
#include "status_matchers.h"
#include "synthetic.h"
#include "vopt/core/scene_core.h"

namespace vopt::core {
namespace {

using Clock = std::chrono::steady_clock;

int64_t UnixMsNow() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A field that changes a little every step (no identical-push skip).
engine::Volume Step(int64_t k) {
  engine::Volume v = testing::MakeBlobs(16);
  for (size_t i = 0; i < v.data.size(); i += 7) v.data[i] += 0.001f * static_cast<float>(k % 50);
  return v;
}

// Step k's checksum as the push would carry it: distinct per step (equal
// ones make the push identical to the current timestep: kept, no search).
uint32_t Crc(int64_t k) { return static_cast<uint32_t>(1000 + k); }

// A watcher that can hang up.
class ClosingCollect : public Collect {
 public:
  bool closed() const override { return gone.load(); }
  std::atomic<bool> gone{false};
};

// Pushes every 20 ms, each search many times longer (each engine call
// slowed by 5 ms): while the pushes keep coming the watcher gets pose after
// pose (before, each push cancelled the running search and none came until
// the pushes stopped), in order, never repeated, each for a timestep landed
// before the pose was published. (The pace itself, poses a second against
// push rates, is tests/bench's; this asserts no timing.)
TEST(SteeringPace, PushesFasterThanASearchNeverStarveTheWatcher) {
  auto e = std::make_unique<LoggingEngine>(std::chrono::milliseconds(5));
  SceneCore core(std::move(e), CoreOptions{});
  SceneSettings s = testing::SmallSettings(AutoSearch::kAlways);
  ASSERT_OK(core.CreateScene("sim", s).status());
  auto sink = std::make_shared<Collect>();
  ASSERT_OK(core.Watch("sim", sink, false));
  std::map<int64_t, int64_t> landed_ms;
  const auto give_up = Clock::now() + std::chrono::seconds(90);
  constexpr size_t kPoses = 4;
  int64_t k = 0;
  size_t during = 0;  // poses received while pushing
  while (Clock::now() < give_up && during < kPoses) {
    ++k;
    ASSERT_OK(LandNow(core, "sim", Step(k), testing::MetaOf(k, Crc(k))).status());
    landed_ms[k] = UnixMsNow();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::lock_guard<std::mutex> lock(sink->mu);
    during = sink->got.size();
  }
  EXPECT_GE(during, kPoses) << "pushed " << k << " steps";
  // The last timestep's pose comes too, once the pushes stop.
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (Clock::now() < deadline) {
    {
      std::lock_guard<std::mutex> lock(sink->mu);
      if (!sink->got.empty() && sink->got.back().step == k) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::lock_guard<std::mutex> lock(sink->mu);
  ASSERT_FALSE(sink->got.empty());
  EXPECT_EQ(sink->got.back().step, k);
  EXPECT_LT(sink->got.size(), static_cast<size_t>(k)) << "a pose per push: the pushes were not faster than a search";
  for (size_t i = 0; i < sink->got.size(); ++i) {
    const StepResult& r = sink->got[i];
    ASSERT_TRUE(landed_ms.count(r.step)) << r.step;
    EXPECT_LE(landed_ms[r.step], r.unix_ms + 5) << "step " << r.step;  // landed before its pose
    if (i > 0) EXPECT_GT(r.step, sink->got[i - 1].step);          // in order, none repeated
  }
}

// The case: a search of about 200 ms, pushes every 20 ms for 2 s.
// A pose comes every search duration: at least 8 in the 2 s when a search
// takes 200 ms (scaled by the search's measured time where the machine is
// slower), in order, none repeated, each for a timestep that had landed
// when its search began.
TEST(SteeringPace, AWatcherGetsAPoseEverySearchWhilePushesCome) {
  auto e = std::make_unique<LoggingEngine>(std::chrono::milliseconds(2));
  SceneCore core(std::move(e), CoreOptions{});
  SceneSettings s = testing::SmallSettings(AutoSearch::kAlways);
  s.auto_budget_ms = 0;  // the policy alone
  ASSERT_OK(core.CreateScene("sim", s).status());
  ASSERT_OK(LandNow(core, "sim", Step(0), testing::MetaOf(0, Crc(0))).status());
  // One search's duration on a new timestep, warm-started as the automatic one is.
  ASSERT_OK(BestViewNow(core, "sim", BestViewQuery{}).status());
  ASSERT_OK(LandNow(core, "sim", Step(1), testing::MetaOf(1, Crc(1))).status());
  const auto t_solo = Clock::now();
  ASSERT_OK(BestViewNow(core, "sim", BestViewQuery{}).status());
  const double solo_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_solo).count();
  auto sink = std::make_shared<Collect>();
  std::map<int64_t, int64_t> landed_ms = {{0, 0}, {1, 0}};  // before the watch: a pose of step 1 may come
  ASSERT_OK(core.Watch("sim", sink, false));
  const auto t0 = Clock::now();
  int64_t k = 1;
  while (Clock::now() - t0 < std::chrono::seconds(2)) {
    ++k;
    landed_ms[k] = UnixMsNow();  // its push began: no search of it can begin before
    ASSERT_OK(LandNow(core, "sim", Step(k), testing::MetaOf(k, Crc(k))).status());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::vector<StepResult> got;
  {
    std::lock_guard<std::mutex> lock(sink->mu);
    got = sink->got;
  }
  // 10 at 200 ms a search; none owed where one search outlasts the pushes
  // (a sanitizer's build on a loaded machine).
  const double expected = 2000.0 / std::max(solo_ms, 200.0);
  EXPECT_GE(got.size(), static_cast<size_t>(0.8 * expected)) << "search " << solo_ms << " ms, " << k << " pushes";
  std::printf("search %.0f ms, %lld pushes, %zu poses\n", solo_ms, static_cast<long long>(k), got.size());
  EXPECT_LT(got.size(), static_cast<size_t>(k - 1));
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_TRUE(landed_ms.count(got[i].step)) << got[i].step;
    EXPECT_LE(landed_ms[got[i].step], got[i].unix_ms - static_cast<int64_t>(got[i].elapsed_ms) + 5)
        << "step " << got[i].step << "'s search began before its push";
    if (i > 0) EXPECT_GT(got[i].step, got[i - 1].step);
  }
}

// Under its budget the automatic search answers the best pose so far,
// marked budget_limited, in far less time than the search without one.
TEST(SteeringPace, TheAutomaticSearchAnswersWithinItsBudget) {
  auto e = std::make_unique<LoggingEngine>(std::chrono::milliseconds(10));
  SceneCore core(std::move(e), CoreOptions{});
  SceneSettings timed = testing::SmallSettings(AutoSearch::kAlways);
  timed.auto_budget_ms = 100;
  SceneSettings untimed = timed;
  untimed.auto_budget_ms = 0;
  ASSERT_OK(core.CreateScene("timed", timed).status());
  ASSERT_OK(core.CreateScene("untimed", untimed).status());
  auto a = std::make_shared<Collect>(), b = std::make_shared<Collect>();
  ASSERT_OK(core.Watch("timed", a, false));
  ASSERT_OK(core.Watch("untimed", b, false));
  for (int64_t k = 1; k <= 2; ++k) {  // the second pose is a warm steering pose
    ASSERT_OK(LandNow(core, "timed", Step(k), testing::MetaOf(k, Crc(k))).status());
    ASSERT_TRUE(a->WaitFor(static_cast<size_t>(k)));
    ASSERT_OK(LandNow(core, "untimed", Step(k), testing::MetaOf(k, Crc(k))).status());
    ASSERT_TRUE(b->WaitFor(static_cast<size_t>(k)));
  }
  std::lock_guard<std::mutex> la(a->mu), lb(b->mu);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(a->got[i].budget_limited) << i;
    EXPECT_FALSE(b->got[i].budget_limited) << i;
    EXPECT_LT(a->got[i].evaluations, b->got[i].evaluations) << i;
    EXPECT_LT(a->got[i].elapsed_ms, 0.5 * b->got[i].elapsed_ms) << i;
  }
  EXPECT_TRUE(a->got[1].move.warm);
}

// A scene that searches only while watched stops searching when its last
// watcher hangs up, even mid-search.
TEST(SteeringPace, AHungUpWatcherLeavesNoSearchRunning) {
  auto e = std::make_unique<LoggingEngine>(std::chrono::milliseconds(60));  // a search of about a second
  LoggingEngine* engine = e.get();
  SceneCore core(std::move(e), CoreOptions{});
  ASSERT_OK(core.CreateScene("sim", testing::SmallSettings(AutoSearch::kWhenWatched)).status());
  auto sink = std::make_shared<ClosingCollect>();
  ASSERT_OK(core.Watch("sim", sink, false));
  ASSERT_OK(LandNow(core, "sim", Step(1), testing::MetaOf(1, Crc(1))).status());
  ASSERT_TRUE(sink->WaitFor(1));
  ASSERT_OK(LandNow(core, "sim", Step(2), testing::MetaOf(2, Crc(2))).status());
  std::this_thread::sleep_for(std::chrono::milliseconds(40));  // the search on step 2 is running
  sink->gone = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const size_t after = engine->views();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(engine->views(), after) << "the engine still evaluates for nobody";
}

}  // namespace
}  // namespace vopt::core
