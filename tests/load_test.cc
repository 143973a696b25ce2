// Load (issue 15, item 4): many clients mixing pushes and queries on a few
// scenes of one in-process server. Every answer is checked against the
// single-client answer for the timestep it reports; an overload answer
// (RESOURCE_EXHAUSTED or UNAVAILABLE) must come fast; nothing may hang.
//
// VOPT_LOAD_CLIENTS (default 32) and VOPT_LOAD_SECONDS (default 6) size it;
// it prints throughput and latency percentiles (docs/reliability.md "Load").
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "sample_stats.h"
#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/engine/engine.h"
#include "vopt/server/server.h"

namespace {

using vopt::testing::Median;
using vopt::testing::NearestRank;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using vopt::client::Client;
using vopt::client::ClientOptions;
using vopt::engine::DataType;
using vopt::engine::Pose;
using vopt::engine::StatusCode;

constexpr int kScenes = 4;
constexpr int kVolumes = 3;  // timestep s carries volume s % kVolumes

int EnvInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::max(1, std::atoi(v)) : fallback;
}

std::vector<float> Field(int n, int which) {
  std::vector<float> d(static_cast<size_t>(n) * n * n);
  const float cx = 0.3f + 0.2f * which, cy = 0.5f, cz = 0.7f - 0.15f * which;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const float x = i / (n - 1.0f) - cx, y = j / (n - 1.0f) - cy, z = k / (n - 1.0f) - cz;
        d[i + n * (j + n * static_cast<size_t>(k))] =
            std::exp(-12.0f * (x * x + 3 * y * y + 0.5f * z * z)) + 0.2f * std::sin(6.0f * (x + which * z));
      }
    }
  }
  return d;
}

vopt::client::SceneSettings Settings() {
  vopt::client::SceneSettings s;
  s.camera.width = s.camera.height = 24;
  s.metric.value_bins = 64;
  s.optimiser.coarse_views = 8;
  s.optimiser.plane_views = 0;
  s.optimiser.starts = 1;
  s.optimiser.max_evals = 12;
  s.optimiser.evals_per_start = 0;
  s.optimiser.prune_rounds = 0;
  s.optimiser.polish_evals = 0;
  s.auto_search = vopt::core::AutoSearch::kNever;
  return s;
}

TEST(LoadTest, ManyClientsMixingPushesAndQueriesGetTheSingleClientAnswers) {
  const int clients = EnvInt("VOPT_LOAD_CLIENTS", 32);
  const int seconds = EnvInt("VOPT_LOAD_SECONDS", 6);
  vopt::server::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.engine = vopt::engine::EngineKind::kCpu;
  so.engine_options.threads = 2;
  so.max_concurrent_queries = 8;  // below the clients: overload must be answered, not queued forever
  auto server = vopt::server::Server::Start(so);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  ClientOptions co;
  co.address = (*server)->address();
  co.deadline = 60s;
  auto setup = Client::Connect(co);
  ASSERT_TRUE(setup.ok());
  constexpr int n = 14;
  std::vector<std::vector<float>> volumes;
  for (int w = 0; w < kVolumes; ++w) volumes.push_back(Field(n, w));
  const std::vector<Pose> poses = {{0.3, 0.2}, {-1.2, 0.7}, {2.5, -0.4}};

  // The single-client answers, per volume: the views of `poses` and the
  // search without warm start (the same for every scene: same settings).
  std::vector<std::vector<double>> want_views(kVolumes);
  std::vector<Pose> want_pose(kVolumes);
  std::vector<double> want_bits(kVolumes);
  for (int sc = 0; sc < kScenes; ++sc) {
    ASSERT_TRUE((*setup)->CreateScene("s" + std::to_string(sc), Settings()).ok());
  }
  for (int w = 0; w < kVolumes; ++w) {
    ASSERT_TRUE((*setup)->PushTimestep("s0", w, volumes[w].data(), DataType::kF32, {n, n, n}).ok());
    auto v = (*setup)->EvaluateViews("s0", poses);
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    for (const auto& r : *v) want_views[w].push_back(r.mi.mi_bits);
    vopt::client::BestViewRequest q;
    q.warm_start = false;
    q.include_views = false;
    auto b = (*setup)->BestView("s0", q);
    ASSERT_TRUE(b.ok()) << b.status().ToString();
    want_pose[w] = b->pose;
    want_bits[w] = b->best.mi.mi_bits;
  }
  std::atomic<int64_t> next_step{kVolumes};  // s0 is at kVolumes - 1 already
  for (int sc = 1; sc < kScenes; ++sc) {
    ASSERT_TRUE((*setup)->PushTimestep("s" + std::to_string(sc), 0, volumes[0].data(), DataType::kF32, {n, n, n}).ok());
  }

  std::mutex mu;
  std::vector<double> query_ms, push_ms, refused_ms;
  std::vector<std::string> failures;
  std::atomic<int> wrong{0}, hung{0};
  const auto stop = Clock::now() + std::chrono::seconds(seconds);
  std::vector<std::thread> threads;
  for (int t = 0; t < clients; ++t) {
    threads.emplace_back([&, t] {
      auto c = Client::Connect(co);
      if (!c.ok()) {
        std::lock_guard<std::mutex> lock(mu);
        failures.push_back("connect: " + c.status().ToString());
        return;
      }
      std::mt19937 rng(1234 + t);
      while (Clock::now() < stop) {
        const std::string scene = "s" + std::to_string(rng() % kScenes);
        const int op = static_cast<int>(rng() % 10);  // 0-1 push, 2-6 evaluate, 7-9 best view
        const auto t0 = Clock::now();
        vopt::engine::Status st;
        if (op < 2) {
          const int64_t step = next_step.fetch_add(1);
          const auto& vol = volumes[step % kVolumes];
          // Steps come from one counter shared by every client: racing
          // pushes land in any order (replace: a lower step is not refused).
          auto r = (*c)->PushTimestep(scene, step, vol.data(), DataType::kF32, {n, n, n}, {}, {},
                                      vopt::client::PushOptions{.replace = true});
          st = r.status();
        } else if (op < 7) {
          vopt::client::CallInfo info;
          auto r = (*c)->EvaluateViews(scene, poses, &info);
          st = r.status();
          if (r.ok()) {
            const auto& want = want_views[info.step % kVolumes];
            for (size_t i = 0; i < poses.size(); ++i) {
              if ((*r)[i].mi.mi_bits != want[i]) ++wrong;
            }
          }
        } else {
          vopt::client::BestViewRequest q;
          q.warm_start = false;
          q.include_views = false;
          auto r = (*c)->BestView(scene, q);
          st = r.status();
          if (r.ok()) {
            const int w = static_cast<int>(r->info.step % kVolumes);
            if (r->pose.theta != want_pose[w].theta || r->pose.phi != want_pose[w].phi ||
                r->best.mi.mi_bits != want_bits[w]) {
              ++wrong;
            }
          }
        }
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        std::lock_guard<std::mutex> lock(mu);
        if (st.ok()) {
          (op < 2 ? push_ms : query_ms).push_back(ms);
        } else if (st.code() == StatusCode::kResourceExhausted || st.code() == StatusCode::kUnavailable) {
          refused_ms.push_back(ms);
        } else {
          if (st.code() == StatusCode::kDeadlineExceeded) ++hung;
          if (failures.size() < 5) failures.push_back(st.ToString());
        }
      }
    });
  }
  for (auto& th : threads) th.join();

  for (const auto& f : failures) ADD_FAILURE() << f;
  EXPECT_EQ(hung.load(), 0);
  EXPECT_EQ(wrong.load(), 0) << "answers that differ from the single-client answer for their timestep";
  EXPECT_GT(query_ms.size(), 0u);
  EXPECT_GT(push_ms.size(), 0u);
  // Overload is answered at admission, without waiting for the engine: the
  // median within 10 ms (the 99th percentile is printed: a loaded CI
  // machine can deschedule any thread for longer). Under a sanitizer every
  // thread runs several times slower (the ASan build measured 11.2 ms with
  // the server's own refusal at 0.04 ms), so there the times are printed,
  // not checked.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  if (!refused_ms.empty()) EXPECT_LE(Median(refused_ms), 10.0);
#endif
  const double total = static_cast<double>(query_ms.size() + push_ms.size());
  std::printf("load: %d clients, %d s: %.0f answers/s (%zu queries, %zu pushes, %zu refused); "
              "query p50 %.1f ms p99 %.1f ms; push p50 %.1f ms p99 %.1f ms; refused p50 %.2f ms p99 %.2f ms\n",
              clients, seconds, total / seconds, query_ms.size(), push_ms.size(), refused_ms.size(),
              Median(query_ms), NearestRank(query_ms, 99), Median(push_ms),
              NearestRank(push_ms, 99), Median(refused_ms), NearestRank(refused_ms, 99));
}

}  // namespace
