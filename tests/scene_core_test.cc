// The scene core on its own (no transport): scenes and timesteps, identical
// pushes, the automatic search only while watched, the min_change trigger,
// the view cache, steering continuity, and the scheduling order across
// scenes (checked by the order of engine calls, not by timing).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <numbers>
#include <thread>

#include "../core/src/detail/engine_turns.h"
#include "status_matchers.h"
#include "scene_fixtures.h"
#include "scene_test_engine.h"
#include "synthetic.h"
#include "vopt/core/scene_core.h"
#include "vopt/core/steering.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/view_sets.h"

namespace vopt::core {
namespace {

using engine::Pose;
using engine::StatusCode;

constexpr double kDeg = std::numbers::pi / 180.0;

SceneSettings Small(AutoSearch a = AutoSearch::kNever) { return testing::SmallSettings(a); }
TimestepMeta Meta(int64_t step, uint32_t crc) { return testing::MetaOf(step, crc); }

struct Fixture {
  explicit Fixture(std::chrono::milliseconds delay = std::chrono::milliseconds(0)) {
    auto e = std::make_unique<LoggingEngine>(delay);
    engine = e.get();
    core = std::make_unique<SceneCore>(std::move(e), CoreOptions{});
  }
  LoggingEngine* engine;
  std::unique_ptr<SceneCore> core;
};

TEST(SceneCoreTest, ScenesTimestepsAndQueries) {
  Fixture f;
  ASSERT_OK(f.core->CreateScene("a", Small()).status());
  EXPECT_EQ(f.core->CreateScene("a", Small()).status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(EvaluateNow(*f.core, "a", {{0, 0}}).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(EvaluateNow(*f.core, "zz", {{0, 0}}).status().code(), StatusCode::kNotFound);
  engine::Volume v = testing::MakeBlobs(16);
  v.ox = 5;
  ASSERT_OK_AND_ASSIGN(LandReply land, LandNow(*f.core, "a", v, Meta(3, 1)));
  EXPECT_FALSE(land.identical);
  EXPECT_EQ(land.info.meta.step, 3);
  EXPECT_EQ(land.info.origin[0], 5);
  ASSERT_OK_AND_ASSIGN(EvaluateReply ev, EvaluateNow(*f.core, "a", {{0.1, 0.2}, {1, -0.3}}));
  ASSERT_EQ(ev.views.size(), 2u);
  ASSERT_TRUE(ev.views[0].camera.has_value());
  EXPECT_EQ(ev.step, 3);
  ASSERT_OK_AND_ASSIGN(BestViewReply best, BestViewNow(*f.core, "a", {}));
  EXPECT_FALSE(best.warm_started);
  EXPECT_GT(best.evaluations, 0);
  ASSERT_OK_AND_ASSIGN(SceneView view, f.core->GetScene("a"));
  ASSERT_EQ(view.history.size(), 1u);
  EXPECT_EQ(view.history[0].step, 3);
  EXPECT_DOUBLE_EQ(view.history[0].mi_bits, best.best.mi.mi_bits);
  ASSERT_OK(f.core->DeleteScene("a"));
  EXPECT_EQ(f.core->GetScene("a").status().code(), StatusCode::kNotFound);
}

TEST(SceneCoreTest, IdenticalPushKeepsTheResultWithoutUploadOrSearch) {
  Fixture f;
  ASSERT_OK(f.core->CreateScene("a", Small(AutoSearch::kAlways)).status());
  auto sink = std::make_shared<Collect>();
  ASSERT_OK(f.core->Watch("a", sink, false));
  const engine::Volume v = testing::MakeBlobs(16);
  ASSERT_OK(LandNow(*f.core, "a", v, Meta(0, 77)).status());
  ASSERT_TRUE(sink->WaitFor(1));
  const size_t views_before = f.engine->views();
  ASSERT_OK_AND_ASSIGN(LandReply again, LandNow(*f.core, "a", v, Meta(1, 77)));
  EXPECT_TRUE(again.identical);
  EXPECT_EQ(again.info.meta.step, 1);
  ASSERT_TRUE(sink->WaitFor(2));
  EXPECT_FALSE(sink->got[1].move.searched);
  EXPECT_EQ(sink->got[1].step, 1);
  EXPECT_EQ(sink->got[1].pose.theta, sink->got[0].pose.theta);
  EXPECT_EQ(f.engine->views(), views_before);
  const auto log = f.engine->log();
  EXPECT_EQ(std::count(log.begin(), log.end(), "upload"), 1);
  // A different checksum is a new timestep.
  ASSERT_OK_AND_ASSIGN(LandReply other, LandNow(*f.core, "a", v, Meta(2, 78)));
  EXPECT_FALSE(other.identical);
}

TEST(SceneCoreTest, AutomaticSearchRunsOnlyWhileWatched) {
  Fixture f;
  ASSERT_OK(f.core->CreateScene("a", Small(AutoSearch::kWhenWatched)).status());
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(0, 1)).status());
  ASSERT_TRUE(f.core->WaitIdle(std::chrono::seconds(60)));
  EXPECT_EQ(f.core->counters().auto_searches, 0u);
  EXPECT_EQ(f.engine->views(), 0u);
  // The first watcher's arrival searches the timestep that landed unwatched.
  auto sink = std::make_shared<Collect>();
  ASSERT_OK(f.core->Watch("a", sink, false));
  ASSERT_TRUE(sink->WaitFor(1));
  EXPECT_EQ(sink->got[0].step, 0);
  EXPECT_TRUE(sink->got[0].move.searched);
  // A second watcher of a timestep already published searches nothing more.
  auto second = std::make_shared<Collect>();
  ASSERT_OK(f.core->Watch("a", second, false));
  ASSERT_TRUE(f.core->WaitIdle(std::chrono::seconds(60)));
  EXPECT_EQ(f.core->counters().auto_searches, 1u);
  {
    std::lock_guard<std::mutex> lock(second->mu);
    EXPECT_TRUE(second->got.empty());
  }
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(1, 2)).status());
  ASSERT_TRUE(sink->WaitFor(2));
  EXPECT_EQ(sink->got[1].step, 1);
  EXPECT_TRUE(sink->got[1].move.searched);
  EXPECT_EQ(f.core->counters().auto_searches, 2u);
  ASSERT_OK(f.core->DeleteScene("a"));
  EXPECT_TRUE(sink->ended);
}

TEST(SceneCoreTest, AWatcherAfterAnExplicitBestViewSearchesNothingMore) {
  Fixture f;
  ASSERT_OK(f.core->CreateScene("a", Small(AutoSearch::kWhenWatched)).status());
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(0, 1)).status());
  ASSERT_OK(BestViewNow(*f.core, "a", {}).status());  // the timestep's steering pose
  auto sink = std::make_shared<Collect>();
  ASSERT_OK(f.core->Watch("a", sink, /*send_latest=*/true));
  ASSERT_TRUE(sink->WaitFor(1));  // the explicit pose, sent as the latest
  ASSERT_TRUE(f.core->WaitIdle(std::chrono::seconds(60)));
  EXPECT_EQ(f.core->counters().auto_searches, 0u);
  std::lock_guard<std::mutex> lock(sink->mu);
  EXPECT_EQ(sink->got.size(), 1u);
}

TEST(SceneCoreTest, MinChangeKeepsThePoseWhenTheDataBarelyMoved) {
  Fixture f;
  SceneSettings s = Small(AutoSearch::kAlways);
  s.steering.min_change = 0.05;
  ASSERT_OK(f.core->CreateScene("a", s).status());
  auto sink = std::make_shared<Collect>();
  ASSERT_OK(f.core->Watch("a", sink, false));
  engine::Volume v = testing::MakeBlobs(16);
  ASSERT_OK(LandNow(*f.core, "a", v, Meta(0, 1)).status());
  ASSERT_TRUE(sink->WaitFor(1));
  for (size_t i = 0; i < v.data.size(); i += 97) v.data[i] *= 1.001f;  // a tiny change
  ASSERT_OK(LandNow(*f.core, "a", v, Meta(1, 2)).status());
  ASSERT_TRUE(sink->WaitFor(2));
  EXPECT_FALSE(sink->got[1].move.searched);
  EXPECT_NE(sink->got[1].move.reason.find("unchanged"), std::string::npos) << sink->got[1].move.reason;
  EXPECT_EQ(sink->got[1].evaluations, 1);
  // A real change searches again.
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeNoisy(16), Meta(2, 3)).status());
  ASSERT_TRUE(sink->WaitFor(3));
  EXPECT_TRUE(sink->got[2].move.searched);
}

TEST(SceneCoreTest, RepeatedQueriesComeFromTheCache) {
  Fixture f;
  ASSERT_OK(f.core->CreateScene("a", Small()).status());
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(0, 1)).status());
  const auto poses = engine::FibonacciViews(40);
  ASSERT_OK_AND_ASSIGN(MapReply first, MapNow(*f.core, "a", poses));
  const size_t views = f.engine->views();
  ASSERT_OK_AND_ASSIGN(MapReply second, MapNow(*f.core, "a", poses));
  EXPECT_EQ(f.engine->views(), views);
  ASSERT_EQ(second.map.views.size(), first.map.views.size());
  for (size_t i = 0; i < poses.size(); ++i) EXPECT_EQ(second.map.views[i].mi.mi_bits, first.map.views[i].mi.mi_bits);
  ASSERT_OK_AND_ASSIGN(EvaluateReply ev, EvaluateNow(*f.core, "a", {poses[3], {0.123, 0.456}}));
  EXPECT_EQ(ev.cached, 1);
  EXPECT_EQ(f.engine->views(), views + 1);
  // A config change is a new key.
  SceneSettings s = Small();
  s.view.metric.value_bins = 32;
  ASSERT_OK(f.core->UpdateScene("a", s).status());
  ASSERT_OK_AND_ASSIGN(EvaluateReply after, EvaluateNow(*f.core, "a", {poses[3]}));
  EXPECT_EQ(after.cached, 0);
}

TEST(SceneCoreTest, APushToOneSceneLandsWithinOneBatchOfAnotherScenesMap) {
  Fixture f(std::chrono::milliseconds(50));
  ASSERT_OK(f.core->CreateScene("big", Small()).status());
  ASSERT_OK(f.core->CreateScene("small", Small()).status());
  ASSERT_OK(LandNow(*f.core, "big", testing::MakeBlobs(20), Meta(0, 1)).status());
  std::atomic<bool> map_done{false};
  f.core->Map("big", engine::FibonacciViews(64 * 8), nullptr, {}, [&](engine::StatusOr<MapReply> r) {
    EXPECT_TRUE(r.ok());
    map_done = true;
  });
  // Wait for the map's first turn, then push to the other scene.
  while (f.engine->log().size() < 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const auto submitted = static_cast<std::ptrdiff_t>(f.engine->log().size());
  ASSERT_OK(LandNow(*f.core, "small", testing::MakeBlobs(12), Meta(0, 2)).status());
  ASSERT_OK(EvaluateNow(*f.core, "small", {{0, 0}}).status());
  EXPECT_FALSE(map_done.load());
  const auto log = f.engine->log();
  // After the push was submitted: the map's turn in progress, perhaps one
  // more begun before the landing thread asked (scheduling), then
  // upload(small); small's query then waits for at most the turn in progress.
  auto up = std::find(log.begin() + 1, log.end(), "upload");
  ASSERT_NE(up, log.end());
  EXPECT_LE(up - log.begin(), submitted + 1) << "the push waited more than one turn";
  auto ev = std::find(up, log.end(), "eval:12:1");
  ASSERT_NE(ev, log.end());
  EXPECT_LE(ev - up, 3) << "the small scene's query waited more than one turn";
  ASSERT_TRUE(f.core->WaitIdle(std::chrono::seconds(60)));
  EXPECT_TRUE(map_done.load());
}

TEST(SceneCoreTest, AnExplicitQueryPreemptsTheAutomaticSearch) {
  Fixture f(std::chrono::milliseconds(20));
  ASSERT_OK(f.core->CreateScene("a", Small(AutoSearch::kAlways)).status());
  auto sink = std::make_shared<Collect>();
  ASSERT_OK(f.core->Watch("a", sink, false));
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(0, 1)).status());
  while (f.engine->log().size() < 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const size_t before = f.engine->log().size();
  ASSERT_OK(EvaluateNow(*f.core, "a", {{0.777, 0.1}}).status());
  // The query ran after at most the batch in progress (and no search ran
  // to the end first: the sink has nothing yet).
  EXPECT_LE(f.engine->log().size(), before + 2);
  EXPECT_TRUE(sink->got.empty());
  ASSERT_TRUE(sink->WaitFor(1));  // the search ran again afterwards
  EXPECT_EQ(sink->got[0].step, 0);
}

TEST(SceneCoreTest, DeletingASceneEndsItsQueuedWork) {
  Fixture f(std::chrono::milliseconds(20));
  ASSERT_OK(f.core->CreateScene("a", Small()).status());
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(0, 1)).status());
  std::atomic<int> not_found{0}, done{0};
  for (int i = 0; i < 4; ++i) {
    f.core->Map("a", engine::FibonacciViews(128), nullptr, {}, [&](engine::StatusOr<MapReply> r) {
      if (!r.ok() && r.status().code() == StatusCode::kNotFound) ++not_found;
      ++done;
    });
  }
  ASSERT_OK(f.core->DeleteScene("a"));
  while (done < 4) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_GE(not_found.load(), 3);
}

TEST(SceneCoreTest, DeadlineAndCancelEndAQueryBetweenBatches) {
  Fixture f(std::chrono::milliseconds(20));
  ASSERT_OK(f.core->CreateScene("a", Small()).status());
  ASSERT_OK(LandNow(*f.core, "a", testing::MakeBlobs(16), Meta(0, 1)).status());
  QueryControl c;
  c.deadline = std::chrono::system_clock::now() + std::chrono::milliseconds(50);
  auto r = MapNow(*f.core, "a", engine::FibonacciViews(64 * 20), nullptr, c);
  EXPECT_EQ(r.status().code(), StatusCode::kDeadlineExceeded) << r.status().message();
  QueryControl stop;
  stop.cancelled = [] { return true; };
  EXPECT_EQ(EvaluateNow(*f.core, "a", {{0, 0}}, stop).status().code(), StatusCode::kCancelled);
}

TEST(SceneCoreTest, QueueBoundIsResourceExhausted) {
  auto e = std::make_unique<LoggingEngine>(std::chrono::milliseconds(30));
  CoreOptions o;
  o.max_queued_queries = 2;
  SceneCore core(std::move(e), o);
  ASSERT_OK(core.CreateScene("a", Small()).status());
  ASSERT_OK(LandNow(core, "a", testing::MakeBlobs(12), Meta(0, 1)).status());
  std::atomic<int> exhausted{0}, done{0};
  for (int i = 0; i < 5; ++i) {
    core.Map("a", engine::FibonacciViews(64 + i), nullptr, {}, [&](engine::StatusOr<MapReply> r) {
      if (!r.ok() && r.status().code() == StatusCode::kResourceExhausted) ++exhausted;
      ++done;
    });
  }
  while (done < 5) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_EQ(exhausted.load(), 3);
}

// Pushes and queries alternate on the engine (docs/design.md
// "Scheduling"): a priority turn (a landing) goes before ordinary ones,
// except right after a priority turn, when a waiting ordinary one goes first.
TEST(EngineTurnsTest, AfterALandingAWaitingQueryGoesFirst) {
  core::detail::EngineTurns turns;
  std::mutex mu;
  std::vector<std::string> order;
  auto take = [&](const std::string& who, bool priority) {
    return std::thread([&, who, priority] {
      auto t = turns.Take(priority);
      {
        std::lock_guard<std::mutex> lock(mu);
        order.push_back(who);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
    });
  };
  std::vector<std::thread> threads;
  {
    auto held = turns.Take(false);  // a query's turn holds the engine
    threads.push_back(take("push1", true));
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    threads.push_back(take("query", false));
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    threads.push_back(take("push2", true));
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
  }
  for (auto& t : threads) t.join();
  // push1 first (pushes before queries), then the query (it waited through
  // a push's turn) before push2.
  EXPECT_EQ(order, (std::vector<std::string>{"push1", "query", "push2"}));
}

// Ordinary turns rotate over keys (clients): the oldest ticket of the key
// served least recently goes next, so a client with three scenes busy
// (three tickets) does not keep another client's one waiting behind them.
TEST(EngineTurnsTest, OrdinaryTurnsRotateOverClients) {
  core::detail::EngineTurns turns;
  std::mutex mu;
  std::vector<std::string> order;
  std::vector<std::thread> threads;
  {
    auto held = turns.Take(false, "x");
    for (const char* who : {"a1", "a2", "b1", "b2", "c1"}) {
      const std::string key(1, who[0]);
      threads.emplace_back([&, who, key] {
        auto t = turns.Take(false, key);
        std::lock_guard<std::mutex> lock(mu);
        order.push_back(who);
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(40));  // queued in this order
    }
  }
  for (auto& t : threads) t.join();
  // FIFO would be a1 a2 b1 b2 c1.
  EXPECT_EQ(order, (std::vector<std::string>{"a1", "b1", "c1", "a2", "b2"}));
}

// A long call lends the engine mid-call (Turn::Yield): with another turn
// waiting it goes first and the yielder resumes after it; with none
// waiting the yield keeps the turn.
TEST(EngineTurnsTest, AYieldLetsAWaitingTurnGoFirst) {
  core::detail::EngineTurns turns;
  std::mutex mu;
  std::vector<std::string> order;
  auto note = [&](const std::string& what) {
    std::lock_guard<std::mutex> lock(mu);
    order.push_back(what);
  };
  auto render = turns.Take(false);
  render.Yield();  // no one waits
  note("render, first half");
  std::thread other([&] {
    auto t = turns.Take(false);
    note("other scene's eval");
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(60));  // it waits for the engine
  render.Yield();
  note("render, second half");
  other.join();
  EXPECT_EQ(order, (std::vector<std::string>{"render, first half", "other scene's eval", "render, second half"}));
}

// Fair shares (docs/service.md "Execution"): a client's own cap, and the
// total that never refuses a client with nothing waiting or running.
TEST(SceneCoreTest, QueueSharesArePerClient) {
  auto e = std::make_unique<LoggingEngine>(std::chrono::milliseconds(30));
  CoreOptions o;
  o.max_queued_queries = 3;
  o.max_client_queries = 2;
  SceneCore core(std::move(e), o);
  ASSERT_OK(core.CreateScene("a", Small()).status());
  ASSERT_OK(LandNow(core, "a", testing::MakeBlobs(12), Meta(0, 1)).status());
  std::mutex mu;
  std::map<std::string, std::vector<std::string>> refused;  // client -> messages
  std::atomic<int> done{0};
  auto submit = [&](const std::string& client, int views) {
    QueryControl c;
    c.client = client;
    core.Map("a", engine::FibonacciViews(views), nullptr, c, [&, client](engine::StatusOr<MapReply> r) {
      if (!r.ok()) {
        EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted) << r.status().message();
        std::lock_guard<std::mutex> lock(mu);
        refused[client].push_back(r.status().message());
      }
      ++done;
    });
  };
  for (int i = 0; i < 3; ++i) submit("x", 64 + i);  // x's third: past its own cap
  submit("y", 70);                                  // total 3: y's first gets in
  submit("z", 71);                                  // as does z's (total 4)
  submit("y", 72);                                  // y's second: past the total
  while (done < 6) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_EQ(refused["x"].size(), 1u);
  EXPECT_NE(refused["x"][0].find("client x already has 2 queries waiting or running (--max-client-queries 2)"),
            std::string::npos)
      << refused["x"][0];
  EXPECT_EQ(refused["z"].size(), 0u);
  ASSERT_EQ(refused["y"].size(), 1u);
  EXPECT_NE(refused["y"][0].find("(--max-concurrent-queries 3), 1 of them from client y"), std::string::npos)
      << refused["y"][0];
  EXPECT_EQ(core.counters().queued, 0);
}

TEST(SceneCoreTest, ResidentBudgetRefusesAPushAndKeepsWhatWasAccepted) {
  CoreOptions o;
  o.max_resident_bytes = 40 * 40 * 40 * 4 + 100;  // one 40^3 timestep, not two
  SceneCore core(std::make_unique<LoggingEngine>(), o);
  ASSERT_OK(core.CreateScene("a", Small()).status());
  ASSERT_OK(core.CreateScene("b", Small()).status());
  ASSERT_OK(LandNow(core, "a", testing::MakeBlobs(40), Meta(0, 1)).status());
  // Replacing a's own timestep fits (its current one is not counted twice).
  ASSERT_OK(LandNow(core, "a", testing::MakeNoisy(40), Meta(1, 2)).status());
  auto refused = LandNow(core, "b", testing::MakeBlobs(40), Meta(0, 3));
  ASSERT_EQ(refused.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(refused.status().message().find("--max-resident-bytes"), std::string::npos) << refused.status().message();
  ASSERT_OK_AND_ASSIGN(SceneView a, core.GetScene("a"));
  EXPECT_EQ(a.current.meta.step, 1);
  ASSERT_OK_AND_ASSIGN(SceneView b, core.GetScene("b"));
  EXPECT_FALSE(b.has_timestep);
  // Once a is gone, b fits.
  ASSERT_OK(core.DeleteScene("a"));
  ASSERT_OK(LandNow(core, "b", testing::MakeBlobs(40), Meta(0, 3)).status());
}

// ------------------------------------------------------------ steering

TEST(SteeringTest, SlerpAndPathStayOnTheGreatCircle) {
  const Pose a{0.2, 0.1}, b{2.0, -0.4};
  const double total = engine::GreatCircleAngle(a, b);
  const Pose mid = Slerp(a, b, 0.5);
  EXPECT_NEAR(engine::GreatCircleAngle(a, mid), total / 2, 1e-9);
  EXPECT_NEAR(engine::GreatCircleAngle(mid, b), total / 2, 1e-9);
  const auto path = GreatCirclePath(a, b, 3);
  ASSERT_EQ(path.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(engine::GreatCircleAngle(a, path[i]), total * (i + 1) / 4, 1e-9);
  // Antipodal poses still get a path of the right length.
  const Pose c{0.3, 0.0}, d{0.3 + std::numbers::pi, 0.0};
  EXPECT_NEAR(engine::GreatCircleAngle(c, Slerp(c, d, 0.5)), std::numbers::pi / 2, 1e-6);
}

TEST(SteeringTest, ValidationNamesTheField) {
  SteeringOptions s;
  s.switch_margin = -0.1;
  auto st = ValidateSteeringOptions(s, "config.steering");
  EXPECT_NE(st.message().find("config.steering.switch_margin -0.1"), std::string::npos) << st.message();
  s = {};
  s.path_points = 65;
  EXPECT_NE(ValidateSteeringOptions(s, "x").message().find("x.path_points 65"), std::string::npos);
  s = {};
  s.max_turn_deg = 200;
  EXPECT_FALSE(ValidateSteeringOptions(s, "x").ok());
}

// A synthetic objective with two equal peaks, front (theta 0) and back
// (theta pi): the steering pose stays on the side it started from, and
// switches only for a clearly better basin.
engine::BatchEvaluator TwoPeaks(double back_height) {
  return [back_height](std::span<const Pose> poses) -> engine::StatusOr<std::vector<engine::ViewResult>> {
    std::vector<engine::ViewResult> out;
    for (Pose p : poses) {
      engine::ViewResult v;
      v.pose = engine::CanonicalPose(p);
      const double front = engine::GreatCircleAngle(p, {0, 0}), back = engine::GreatCircleAngle(p, {std::numbers::pi, 0});
      v.mi.mi_bits = 0.5 + 0.2 * std::exp(-front * front / 0.2) + back_height * std::exp(-back * back / 0.2);
      out.push_back(v);
    }
    return out;
  };
}

TEST(SteeringTest, KeepsTheBasinAmongEqualPeaksAndSwitchesForABetterOne) {
  engine::OptimiserOptions o;
  SteeringOptions s;
  s.switch_margin = 0.05;
  // Equal peaks: from near the back, the back is kept.
  ASSERT_OK_AND_ASSIGN(SteeringAnswer kept, SteerBestView(TwoPeaks(0.2), o, Pose{3.0, 0.1}, true, s));
  EXPECT_FALSE(kept.move.switched_basin) << kept.move.reason;
  EXPECT_LT(engine::GreatCircleAngle(kept.pose, {std::numbers::pi, 0}), 5 * kDeg);
  EXPECT_LT(kept.move.moved_deg, 15);
  // A back peak clearly lower: from near the back, it switches to the front.
  ASSERT_OK_AND_ASSIGN(SteeringAnswer moved, SteerBestView(TwoPeaks(0.1), o, Pose{3.0, 0.1}, true, s));
  EXPECT_TRUE(moved.move.switched_basin) << moved.move.reason;
  EXPECT_LT(engine::GreatCircleAngle(moved.pose, {0, 0}), 3 * kDeg);
  // The turn limit holds it back: the best view within 30 deg (here the
  // back peak's, not the point 30 deg along the way to the front).
  s.max_turn_deg = 30;
  s.path_points = 2;
  ASSERT_OK_AND_ASSIGN(SteeringAnswer held, SteerBestView(TwoPeaks(0.1), o, Pose{3.0, 0.1}, true, s));
  EXPECT_TRUE(held.move.turn_limited) << held.move.reason;
  EXPECT_LE(held.move.moved_deg, 30.0 + 1e-9);
  EXPECT_LT(engine::GreatCircleAngle(held.pose, {std::numbers::pi, 0}), 5 * kDeg);
  const Pose along = Slerp(Pose{3.0, 0.1}, moved.pose, 30.0 / moved.move.moved_deg);
  ASSERT_OK_AND_ASSIGN(auto at_along, TwoPeaks(0.1)(std::span<const Pose>(&along, 1)));
  EXPECT_GT(held.chosen.mi.mi_bits, at_along[0].mi.mi_bits);
  EXPECT_EQ(held.move.path.size(), 2u);
  // Without a previous pose: the global best.
  ASSERT_OK_AND_ASSIGN(SteeringAnswer cold, SteerBestView(TwoPeaks(0.1), o, std::nullopt, true, s));
  EXPECT_FALSE(cold.move.warm);
  EXPECT_LT(engine::GreatCircleAngle(cold.pose, {0, 0}), 3 * kDeg);
}


// Held by the turn limit where the view within it rises towards neither the
// answer nor any view the searches saw: a high peak at the front (the answer)
// and, from the previous pose, a slope rising northwards to a lower peak
// 60 deg away. The pose returned is climbed to the limit's edge towards the
// lower peak (on the robust score), not the best of the views already seen.
TEST(SteeringTest, ATurnLimitedPoseIsClimbedWithinTheLimit) {
  const Pose previous{3.0, 0.1}, north{3.0, 0.1 + 60 * kDeg};
  engine::BatchEvaluator field = [&](std::span<const Pose> poses) -> engine::StatusOr<std::vector<engine::ViewResult>> {
    std::vector<engine::ViewResult> out;
    for (Pose p : poses) {
      engine::ViewResult v;
      v.pose = engine::CanonicalPose(p);
      const double front = engine::GreatCircleAngle(p, {0, 0}), slope = engine::GreatCircleAngle(p, north);
      v.mi.mi_bits = 0.5 + 0.4 * std::exp(-front * front / 0.2) + 0.1 * std::exp(-slope * slope / 0.5);
      out.push_back(v);
    }
    return out;
  };
  SteeringOptions s;
  s.max_turn_deg = 30;
  ASSERT_OK_AND_ASSIGN(SteeringAnswer held, SteerBestView(field, engine::OptimiserOptions{}, previous, true, s));
  ASSERT_TRUE(held.move.turn_limited) << held.move.reason;
  EXPECT_LE(held.move.moved_deg, 30.0 + 1e-9);
  const Pose edge = Slerp(previous, north, 0.5);  // 30 of the 60 deg
  EXPECT_LT(engine::GreatCircleAngle(held.pose, edge), 2 * kDeg)
      << "held at theta " << held.pose.theta / kDeg << " phi " << held.pose.phi / kDeg << ": " << held.move.reason;
}


// The robust climb on its own: from 15 deg off the front peak it ends within
// the stencil's radius of it (the median's best lies off the very top),
// scored higher than where it began; climbed again it never scores lower;
// minimising, it walks off the peak.
TEST(SteeringTest, ClimbRobustScoreClimbsUnderTheObjective) {
  const auto f = TwoPeaks(0.1);
  auto scored = [&](Pose p) -> ScoredView {
    std::vector<Pose> poses{p};
    const auto st = RobustStencil(p);
    poses.insert(poses.end(), st.begin(), st.end());
    auto v = f(poses).value();
    return {v[0], RobustScore(v[0].mi.mi_bits, std::span<const engine::ViewResult>(v).subspan(1))};
  };
  engine::OptimiserOptions o;
  int evaluations = 0;
  const ScoredView from = scored({15 * kDeg, 0});
  ASSERT_OK_AND_ASSIGN(ScoredView up, ClimbRobustScore(f, o, from, &evaluations));
  EXPECT_LT(engine::GreatCircleAngle(up.view.pose, {0, 0}), kRobustDeg * kDeg);
  EXPECT_GT(up.score, from.score);
  EXPECT_GT(evaluations, 5);
  ASSERT_OK_AND_ASSIGN(ScoredView again, ClimbRobustScore(f, o, up, &evaluations));
  EXPECT_GE(again.score, up.score);
  EXPECT_LT(engine::GreatCircleAngle(again.view.pose, {0, 0}), kRobustDeg * kDeg);
  const ScoredView peak = scored({0, 0});
  o.objective = engine::Objective::kMinimize;
  ASSERT_OK_AND_ASSIGN(ScoredView down, ClimbRobustScore(f, o, peak, &evaluations));
  EXPECT_LT(down.score, peak.score);
}

// A broad basin at theta 0 and, higher, a spike 0.5 deg wide at theta 2 and
// a ridge 0.5 deg wide along the meridian theta -pi/2 (the estimator's
// sampling resonances): the steering pose stays in the broad basin, where
// the global search alone may land on the spike or the ridge.
engine::BatchEvaluator BasinSpikeAndRidge() {
  return [](std::span<const Pose> poses) -> engine::StatusOr<std::vector<engine::ViewResult>> {
    std::vector<engine::ViewResult> out;
    for (Pose p : poses) {
      engine::ViewResult v;
      v.pose = engine::CanonicalPose(p);
      const double basin = engine::GreatCircleAngle(p, {0, 0}), spike = engine::GreatCircleAngle(p, {2.0, 0.3});
      const double ridge = std::abs(std::remainder(v.pose.theta + std::numbers::pi / 2, 2 * std::numbers::pi));
      const double w = 0.5 * kDeg;
      v.mi.mi_bits = 0.5 + 0.2 * std::exp(-basin * basin / 0.3) + 0.4 * std::exp(-spike * spike / (w * w)) +
                     0.3 * std::exp(-ridge * ridge / (w * w));
      out.push_back(v);
    }
    return out;
  };
}

TEST(SteeringTest, SpikesAndRidgesNarrowerThanTheStencilDoNotMoveThePose) {
  const auto f = BasinSpikeAndRidge();
  // The score of the spike's and the ridge's centres is their surroundings'.
  for (Pose p : {Pose{2.0, 0.3}, Pose{-std::numbers::pi / 2, 0.4}, Pose{0.0, 0.0}}) {
    const auto stencil = RobustStencil(p);
    ASSERT_EQ(stencil.size(), 4u);
    for (Pose q : stencil) EXPECT_NEAR(engine::GreatCircleAngle(p, q), kRobustDeg * kDeg, 1e-6);
    ASSERT_OK_AND_ASSIGN(auto centre, f(std::span<const Pose>(&p, 1)));
    ASSERT_OK_AND_ASSIGN(auto around, f(std::span<const Pose>(stencil)));
    const double score = RobustScore(centre[0].mi.mi_bits, around);
    EXPECT_LT(score, 0.5 + 0.2 * std::exp(-engine::GreatCircleAngle(p, {0, 0}) * engine::GreatCircleAngle(p, {0, 0}) / 0.3) + 0.01)
        << p.theta << " " << p.phi;
  }
  engine::OptimiserOptions o;
  SteeringOptions s;
  ASSERT_OK_AND_ASSIGN(SteeringAnswer a, SteerBestView(f, o, Pose{0.3, 0.1}, true, s));
  EXPECT_GT(a.move.global_bits, 0.75) << "the global search found neither the spike nor the ridge";
  EXPECT_FALSE(a.move.switched_basin) << a.move.reason;
  EXPECT_LT(engine::GreatCircleAngle(a.pose, {0, 0}), 6 * kDeg) << a.move.reason;
  // Without a previous pose: a camera's first pose is the best-scored basin;
  // BestView without warm start is the global best, spike or not.
  ASSERT_OK_AND_ASSIGN(SteeringAnswer first, SteerBestView(f, o, std::nullopt, true, s));
  EXPECT_LT(engine::GreatCircleAngle(first.pose, {0, 0}), 6 * kDeg) << first.move.reason;
  ASSERT_OK_AND_ASSIGN(SteeringAnswer cold, SteerBestView(f, o, std::nullopt, false, s));
  EXPECT_EQ(cold.chosen.mi.mi_bits, cold.global.search.best.mi.mi_bits);
  EXPECT_GT(cold.chosen.mi.mi_bits, 0.75);
}

}  // namespace
}  // namespace vopt::core
