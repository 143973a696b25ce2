// The steering pose through the service: the config's auto_search and
// steering options round trip, an identical push is kept without a search,
// watchers and warm-started BestView get the move, and bad steering options
// are refused naming the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "synthetic.h"
#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/server/server.h"

namespace {

using namespace std::chrono_literals;
using vopt::client::Client;
using vopt::client::SceneSettings;
using vopt::core::AutoSearch;
using vopt::engine::DataType;
using vopt::engine::StatusCode;

std::unique_ptr<vopt::server::Server> Start() {
  vopt::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.engine = vopt::engine::EngineKind::kCpu;
  o.engine_options.threads = 2;
  auto s = vopt::server::Server::Start(o);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

std::unique_ptr<Client> Connect(const vopt::server::Server& s) {
  vopt::client::ClientOptions o;
  o.address = s.address();
  o.deadline = 60s;
  return std::move(Client::Connect(o)).value();
}

SceneSettings Small() {
  SceneSettings s;
  s.camera.width = s.camera.height = 32;
  s.metric.value_bins = 64;
  s.optimiser.coarse_views = 16;
  s.optimiser.max_evals = 24;
  return s;
}

vopt::engine::StatusOr<vopt::client::PushResult> Push(Client& c, const std::string& scene, int64_t step,
                                                      const vopt::engine::Volume& v) {
  return c.PushTimestep(scene, step, v.data.data(), DataType::kF32, {v.nx, v.ny, v.nz});
}

TEST(SteeringServiceTest, OptionsRoundTripAndBadOnesNameTheField) {
  auto server = Start();
  auto c = Connect(*server);
  SceneSettings s = Small();
  s.auto_search = AutoSearch::kAlways;
  s.steering.switch_margin = 0.02;
  s.steering.max_turn_deg = 45;
  s.steering.path_points = 3;
  s.steering.min_change = 0.01;
  auto made = c->CreateScene("a", s);
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  EXPECT_EQ(made->settings.auto_search, AutoSearch::kAlways);
  EXPECT_EQ(made->settings.steering.switch_margin, 0.02);
  EXPECT_EQ(made->settings.steering.max_turn_deg, 45);
  EXPECT_EQ(made->settings.steering.path_points, 3);
  EXPECT_EQ(made->settings.steering.min_change, 0.01);
  SceneSettings d = Small();
  auto dflt = c->CreateScene("b", d);
  ASSERT_TRUE(dflt.ok());
  EXPECT_EQ(dflt->settings.auto_search, AutoSearch::kWhenWatched);
  EXPECT_EQ(dflt->settings.steering.switch_margin, 0.01);
  SceneSettings bad = Small();
  bad.steering.path_points = 100;
  auto refused = c->CreateScene("c", bad);
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("config.steering.path_points 100"), std::string::npos)
      << refused.status().message();
}

TEST(SteeringServiceTest, IdenticalPushIsKeptAndWatchersGetTheMove) {
  auto server = Start();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("s", Small()).ok());
  std::mutex mu;
  std::vector<vopt::client::SteeringPose> got;
  auto watch = c->StartWatch("s", [&](const vopt::client::SteeringPose& p) {
    std::lock_guard<std::mutex> lock(mu);
    got.push_back(p);
  });
  std::this_thread::sleep_for(100ms);  // the watch is open before the push
  // A hang guard, not a timing: 120 s (under ThreadSanitizer on a loaded
  // 2-core machine one warm search took over 30 s).
  auto wait_for = [&](size_t n) {
    for (int i = 0; i < 12000; ++i) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (got.size() >= n) return true;
      }
      std::this_thread::sleep_for(10ms);
    }
    return false;
  };
  const auto v0 = vopt::testing::MakeOrbitingBlobs(20, 0);
  auto p0 = Push(*c, "s", 0, v0);
  ASSERT_TRUE(p0.ok());
  EXPECT_FALSE(p0->identical);
  ASSERT_TRUE(wait_for(1)) << "no pose for the first push (watched: the automatic search runs)";
  auto p1 = Push(*c, "s", 1, v0);
  ASSERT_TRUE(p1.ok());
  EXPECT_TRUE(p1->identical);
  ASSERT_TRUE(wait_for(2));
  auto p2 = Push(*c, "s", 2, vopt::testing::MakeOrbitingBlobs(20, 1));
  ASSERT_TRUE(p2.ok());
  EXPECT_FALSE(p2->identical);
  ASSERT_TRUE(wait_for(3));
  std::lock_guard<std::mutex> lock(mu);
  ASSERT_TRUE(got[0].move.has_value());
  EXPECT_FALSE(got[0].move->warm);
  ASSERT_TRUE(got[1].move.has_value());
  EXPECT_FALSE(got[1].move->searched);
  EXPECT_EQ(got[1].step, 1);
  EXPECT_EQ(got[1].pose.theta, got[0].pose.theta);
  ASSERT_TRUE(got[2].move.has_value());
  EXPECT_TRUE(got[2].move->warm);
  EXPECT_TRUE(got[2].move->searched);
  EXPECT_FALSE(got[2].move->reason.empty());
  EXPECT_NEAR(got[2].move->moved_deg, vopt::engine::GreatCircleAngle(got[1].pose, got[2].pose) * 180 / M_PI, 1e-6);
  // BestView with warm start steers from the latest pose; without, the global best.
  vopt::client::BestViewRequest warm;
  auto b = c->BestView("s", warm);
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE(b->move.has_value());
  EXPECT_TRUE(b->move->warm);
  vopt::client::BestViewRequest cold;
  cold.warm_start = false;
  auto g = c->BestView("s", cold);
  ASSERT_TRUE(g.ok());
  ASSERT_TRUE(g->move.has_value());
  EXPECT_FALSE(g->move->warm);
}

TEST(SteeringServiceTest, NoAutomaticSearchWithoutAWatcher) {
  auto server = Start();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("quiet", Small()).ok());
  ASSERT_TRUE(Push(*c, "quiet", 0, vopt::testing::MakeOrbitingBlobs(20, 0)).ok());
  std::this_thread::sleep_for(300ms);
  auto scene = c->GetScene("quiet");
  ASSERT_TRUE(scene.ok());
  EXPECT_TRUE(scene->history.empty()) << "the scene searched with nobody watching";
  auto stats = c->GetStats();
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->evaluations, 0u);
}

}  // namespace

namespace {

// WatchBestView with a rate: the display track's poses between two
// published ones, and the published ones themselves; a rate out of range
// refused naming rate_hz.
TEST(SteeringServiceTest, AWatchRateGivesTheDisplayTrack) {
  auto server = Start();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("track", Small()).ok());
  const auto bad = c->WatchBestView("track", [](const vopt::client::SteeringPose&) { return false; }, false, 500);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("rate_hz"), std::string::npos) << bad.message();
  std::mutex mu;
  std::vector<vopt::client::SteeringPose> got;
  auto watch = c->StartWatch(
      "track",
      [&](const vopt::client::SteeringPose& p) {
        std::lock_guard<std::mutex> lock(mu);
        got.push_back(p);
      },
      false, 60);
  std::this_thread::sleep_for(100ms);
  auto published = [&] {
    std::lock_guard<std::mutex> lock(mu);
    return std::count_if(got.begin(), got.end(), [](const auto& p) { return !p.interpolated; });
  };
  for (int64_t step = 0; step < 3; ++step) {
    ASSERT_TRUE(Push(*c, "track", step, vopt::testing::MakeOrbitingBlobs(20, static_cast<int>(step))).ok());
    for (int i = 0; i < 12000 && published() <= step; ++i) std::this_thread::sleep_for(10ms);  // a hang guard
    ASSERT_GT(published(), step);
  }
  watch->Stop();
  std::lock_guard<std::mutex> lock(mu);
  ASSERT_FALSE(got.front().interpolated);
  ASSERT_FALSE(got.back().interpolated);
  int between = 0;
  for (const auto& p : got) {
    if (!p.interpolated) continue;
    ++between;
    EXPECT_FALSE(p.move.has_value());
    EXPECT_TRUE(p.camera.has_value());
  }
  EXPECT_GT(between, 0) << "no pose between the published ones at 60 Hz";
}

}  // namespace
