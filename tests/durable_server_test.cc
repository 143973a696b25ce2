// Durable timesteps through a crash (docs/service.md "Durable state"): a real
// vopt-server with --state-dir, a client pushing timesteps to three scenes,
// and SIGKILL at random points (seeded): mid-push, between pushes, and while
// the server is still loading its state. After every restart each scene's
// timestep is the last one acknowledged (or the one whose push the kill
// interrupted, if the server had committed it: its acknowledgement was lost
// in flight, never a step not pushed or an older one), bit-exact: its value
// range and MI at two poses equal what an in-process core computes from the
// same values; the scene's settings are the ones it was created with; and
// health reported SERVING only once all of it was back.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include "scene_fixtures.h"
#include "server_process.h"
#include "status_matchers.h"
#include "synthetic.h"
#include "vopt/client/client.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/engine.h"

namespace vopt {
namespace {

namespace fs = std::filesystem;
using engine::Pose;

constexpr int kScenes = 3;
constexpr int kSide = 32;               // 128 KiB of f32 per timestep
constexpr int kRounds = 80;             // server lives, each ended by SIGKILL
constexpr uint64_t kSeed = 20261217;
const Pose kPoses[] = {{0.4, 0.3}, {2.1, -0.6}};

std::string SceneName(int i) { return "scene" + std::to_string(i); }

// The values of a step: the blobs, a step-dependent offset (so each step's
// range is its own) and a step-dependent ripple.
engine::Volume StepVolume(int64_t step) {
  engine::Volume v = testing::MakeBlobs(kSide);
  for (size_t i = 0; i < v.data.size(); ++i) {
    v.data[i] += 0.01f * static_cast<float>(step) + 0.002f * static_cast<float>((i * 2654435761u + step) % 97);
  }
  return v;
}

client::SceneSettings ClientSettings(int scene) {
  client::SceneSettings s;
  s.camera.width = s.camera.height = 32;
  s.metric.value_bins = 64;
  s.optimiser.coarse_views = 16;
  s.optimiser.max_evals = 30;
  s.history_size = 5 + scene;
  s.auto_search = core::AutoSearch::kNever;
  return s;
}

// What a step must look like through the API, from the same values landed
// in an in-process core (the server's code, the same engine and settings).
struct Expected {
  core::TimestepInfo info;
  double mi[2] = {0, 0};
};

class Reference {
 public:
  Reference() {
    engine::EngineOptions eo;
    eo.threads = 1;  // as the server's --engine-threads 1
    core_ = std::make_unique<core::SceneCore>(std::move(engine::CreateEngine(engine::EngineKind::kCpu, eo)).value(),
                                              core::CoreOptions{});
    EXPECT_TRUE(core_->CreateScene("ref", testing::SmallSettings()).ok());  // ClientSettings' view
  }
  const Expected& Of(int64_t step) {
    auto it = cache_.find(step);
    if (it != cache_.end()) return it->second;
    Expected e;
    core::TimestepMeta meta;
    meta.step = step;
    meta.bytes = static_cast<uint64_t>(kSide) * kSide * kSide * 4;
    meta.replace = true;  // the reference lands steps in any order
    auto land = core::LandNow(*core_, "ref", StepVolume(step), meta);
    EXPECT_TRUE(land.ok()) << land.status().message();
    if (land.ok()) e.info = land->info;
    auto ev = core::EvaluateNow(*core_, "ref", {kPoses[0], kPoses[1]});
    EXPECT_TRUE(ev.ok()) << ev.status().message();
    if (ev.ok()) e.mi[0] = ev->views[0].mi.mi_bits, e.mi[1] = ev->views[1].mi.mi_bits;
    return cache_.emplace(step, e).first->second;
  }

 private:
  std::unique_ptr<core::SceneCore> core_;
  std::map<int64_t, Expected> cache_;
};

// True once something accepts TCP connections on the loopback port (the
// server listens, perhaps still loading its state). Polled: gRPC's own
// reconnect backoff would wait up to seconds.
bool Listening(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  close(fd);
  return ok;
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  close(fd);
  return port;
}

// What the client knows: per scene the last step acknowledged (-1: none),
// and the push under way when the server was killed.
struct Ledger {
  int64_t acked[kScenes] = {-1, -1, -1};
  std::optional<std::pair<int, int64_t>> in_flight;
};

struct Tally {
  int kills = 0, kills_mid_push = 0, kills_while_loading = 0;
  int timesteps_checked = 0, in_flight_committed = 0, in_flight_lost = 0, not_serving_seen = 0;
  int pushes_acked = 0;
};

class DurableServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ = testing::MakeTempDir("vopt_durable_");
    ASSERT_NE(work_, "");
    state_ = work_ + "/state";
    log_ = work_ + "/server.log";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);  // kept for a look when it failed
  }

  // Starts a server on a fresh port; the port file is removed first.
  bool Start(testing::ServerProcess& p, int* port) {
    *port = FreePort();
    fs::remove(work_ + "/address");
    std::string error;
    const bool ok = p.Start(VOPT_SERVER_PATH,
                            {"--engine", "cpu", "--engine-threads", "1", "--listen",
                             "127.0.0.1:" + std::to_string(*port), "--port-file", work_ + "/address",
                             "--state-dir", state_, "--log-level", "info"},
                            log_, &error);
    EXPECT_TRUE(ok) << error;
    return ok;
  }

  std::string work_, state_, log_;
};

TEST_F(DurableServerTest, AcknowledgedTimestepsSurviveSigkillAtRandomPoints) {
#ifndef VOPT_SERVER_PATH
  GTEST_SKIP() << "built without the vopt-server executable";
#else
  Reference reference;
  Ledger ledger;
  Tally tally;
  std::mt19937_64 rng(kSeed);
  int64_t next_step = 0;
  const auto t0 = std::chrono::steady_clock::now();

  for (int round = 0; round <= kRounds; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    testing::ServerProcess server;
    int port = 0;
    ASSERT_TRUE(Start(server, &port));
    // Some lives end while the state is still loading (or the process is
    // still starting): nothing may be lost by that either.
    if (round > 0 && round < kRounds && rng() % 8 == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(rng() % 30000));  // the random kill point
      server.Kill();
      ++tally.kills, ++tally.kills_while_loading;
      continue;
    }
    const auto listen_until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!Listening(port)) {
      ASSERT_FALSE(server.Exited()) << "the server exited at start:\n" << testing::LogTail(log_);
      ASSERT_LT(std::chrono::steady_clock::now(), listen_until) << "not listening within 30 s";
      std::this_thread::sleep_for(std::chrono::milliseconds(1));  // polling the port: no event to wait on
    }
    client::ClientOptions co;
    co.address = "127.0.0.1:" + std::to_string(port);
    co.deadline = std::chrono::milliseconds(5000);
    co.push_deadline = std::chrono::milliseconds(10000);
    co.push_resumes = 0;  // a killed server's held bytes die with it: the push just fails
    ASSERT_OK_AND_ASSIGN(auto c, client::Client::Connect(co));

    // Health: SERVING only once everything is loaded; checked the moment it says so.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    for (;;) {
      engine::Status h = c->CheckHealth();
      if (h.ok()) break;
      if (h.message().find("NOT_SERVING") != std::string::npos) ++tally.not_serving_seen;
      ASSERT_FALSE(server.Exited()) << "the server exited at start:\n" << testing::LogTail(log_);
      ASSERT_LT(std::chrono::steady_clock::now(), until) << "no SERVING within 30 s:\n" << testing::LogTail(log_);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));  // polling health: it has no push to await
    }

    // Every scene as the ledger says.
    for (int i = 0; i < kScenes; ++i) {
      SCOPED_TRACE(SceneName(i));
      auto scene = c->GetScene(SceneName(i));
      if (round == 0) {
        ASSERT_EQ(scene.status().code(), engine::StatusCode::kNotFound);
        ASSERT_OK(c->CreateScene(SceneName(i), ClientSettings(i)).status());
        continue;
      }
      ASSERT_OK(scene.status());
      const auto want = ClientSettings(i);
      EXPECT_EQ(scene->settings.history_size, want.history_size);
      EXPECT_EQ(scene->settings.camera.width, want.camera.width);
      EXPECT_EQ(scene->settings.metric.value_bins, want.metric.value_bins);
      EXPECT_EQ(scene->settings.optimiser.max_evals, want.optimiser.max_evals);
      EXPECT_EQ(scene->settings.auto_search, want.auto_search);
      const bool in_flight_here = ledger.in_flight && ledger.in_flight->first == i;
      if (!scene->has_timestep) {
        ASSERT_EQ(ledger.acked[i], -1) << "acknowledged step " << ledger.acked[i] << " lost:\n"
                                       << testing::LogTail(log_);
        if (in_flight_here) ++tally.in_flight_lost;
        continue;
      }
      const int64_t step = scene->current.step;
      if (in_flight_here && step == ledger.in_flight->second) {
        ++tally.in_flight_committed;  // committed, its acknowledgement lost with the process
        ledger.acked[i] = step;
      } else {
        ASSERT_EQ(step, ledger.acked[i]) << "not the last acknowledged step:\n" << testing::LogTail(log_);
        if (in_flight_here) ++tally.in_flight_lost;
      }
      const Expected& e = reference.Of(step);
      EXPECT_EQ(scene->current.dims.nx, kSide);
      EXPECT_EQ(scene->current.bytes, e.info.meta.bytes);
      EXPECT_EQ(scene->current.value_min, e.info.value_min);
      EXPECT_EQ(scene->current.value_max, e.info.value_max);
      ASSERT_OK_AND_ASSIGN(auto views, c->EvaluateViews(SceneName(i), {kPoses[0], kPoses[1]}));
      ASSERT_EQ(views.size(), 2u);
      EXPECT_EQ(views[0].mi.mi_bits, e.mi[0]) << "step " << step << " not bit-exact";
      EXPECT_EQ(views[1].mi.mi_bits, e.mi[1]) << "step " << step << " not bit-exact";
      ++tally.timesteps_checked;
    }
    ledger.in_flight.reset();
    if (round == kRounds) break;  // the last life only checks the previous kill

    // Pushes until the kill; the kill point is drawn from the seeded RNG.
    std::atomic<bool> killing{false};
    std::mutex mu;
    std::string push_error;
    const uint64_t push_seed = rng();
    std::thread pusher([&] {
      std::mt19937_64 r(push_seed);
      for (;;) {
        const int scene = static_cast<int>(r() % kScenes);
        const int64_t step = next_step++;
        const engine::Volume v = StepVolume(step);
        {
          std::lock_guard<std::mutex> lock(mu);
          ledger.in_flight = {scene, step};
        }
        auto pushed = c->PushTimestep(SceneName(scene), step, v.data.data(), engine::DataType::kF32,
                                      {kSide, kSide, kSide});
        std::lock_guard<std::mutex> lock(mu);
        if (!pushed.ok()) {
          if (!killing) push_error = pushed.status().message();
          return;
        }
        ledger.acked[scene] = step;
        ledger.in_flight.reset();
        ++tally.pushes_acked;
        if (killing) return;
      }
    });
    std::this_thread::sleep_for(std::chrono::microseconds(rng() % 150000));  // the random kill point
    killing = true;
    server.Kill();
    pusher.join();
    ASSERT_EQ(push_error, "") << "a push failed before the kill:\n" << testing::LogTail(log_);
    ++tally.kills;
    if (ledger.in_flight) ++tally.kills_mid_push;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "durable: %d kills (%d mid-push, %d while loading), %d pushes acknowledged, %d timesteps checked bit-exact "
      "after restarts, in-flight pushes committed %d / lost %d, NOT_SERVING seen %d times, %.1f s\n",
      tally.kills, tally.kills_mid_push, tally.kills_while_loading, tally.pushes_acked, tally.timesteps_checked,
      tally.in_flight_committed, tally.in_flight_lost, tally.not_serving_seen, s);
  RecordProperty("kills", tally.kills);
  RecordProperty("timesteps_checked", tally.timesteps_checked);
  EXPECT_GE(tally.kills, 50);
  EXPECT_GE(tally.kills_mid_push, 10);  // the kill points do land inside pushes
  EXPECT_GE(tally.timesteps_checked, 100);
#endif
}

}  // namespace
}  // namespace vopt
