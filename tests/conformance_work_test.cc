// The conformance suite (conformance_test.cc instantiates it per engine):
// repeated and concurrent calls, Engine::Memory under concurrent work, and
// large renders and views, which go in bands and stop part-way when
// cancelled.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "conformance_fixture.h"

namespace vopt::engine::conformance {
namespace {

TEST_P(Conformance, RunsAreIdenticalAndConcurrentCallsAgree) {
  const auto volumes = RealVolumes();
  ASSERT_FALSE(volumes.empty());
  auto vol = Up(*engine_, volumes[0].volume, NanPolicy::kReject);
  ASSERT_TRUE(vol);
  const ViewConfig c = BaseConfig();
  const auto poses = TestPoses();
  auto a = engine_->EvaluateViews(*vol, c, poses);
  ASSERT_TRUE(a.ok());
  std::vector<StatusOr<std::vector<ViewResult>>> par(3, Status(StatusCode::kUnknown, "not run"));
  std::vector<std::thread> threads;
  for (int t = 0; t < 3; ++t) {
    threads.emplace_back([&, t] { par[t] = engine_->EvaluateViews(*vol, c, poses); });
  }
  for (auto& t : threads) t.join();
  for (const auto& b : par) {
    ASSERT_TRUE(b.ok()) << b.status().ToString();
    for (size_t k = 0; k < poses.size(); ++k) {
      EXPECT_EQ(a.value()[k].mi.mi_bits, b.value()[k].mi.mi_bits);
      EXPECT_EQ(a.value()[k].mi.mi_plugin_bits, b.value()[k].mi.mi_plugin_bits);
      EXPECT_EQ(a.value()[k].mi.samples, b.value()[k].mi.samples);
      EXPECT_EQ(a.value()[k].samples_marched, b.value()[k].samples_marched);
      EXPECT_GE(a.value()[k].mi.mi_bits, 0.0);
      EXPECT_GE(a.value()[k].mi.mi_plugin_bits, a.value()[k].mi.mi_mm_bits);
    }
  }
}

// Engine::Memory is what GetStats calls from RPC threads: read while
// batches run and volumes come and go on other threads, it stays coherent
// (free <= total, resident never below what is held throughout) and the
// batches' answers do not change.
TEST_P(Conformance, MemoryReadDuringConcurrentWorkIsCoherent) {
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  const uint64_t held = engine_->Memory().resident_bytes;
  const ViewConfig c = BaseConfig();
  const auto poses = TestPoses();
  auto a = engine_->EvaluateViews(*vol, c, poses);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  std::atomic<bool> done{false};
  std::atomic<int> readings{0}, incoherent{0};
  std::thread reader([&] {
    while (!done) {
      const MemoryInfo m = engine_->Memory();
      if (m.free_bytes > m.total_bytes || m.resident_bytes < held) ++incoherent;
      ++readings;
    }
  });
  std::thread churn([&] {
    for (int k = 0; k < 5; ++k) Up(*engine_, SyntheticVolume(true), NanPolicy::kEmpty);
  });
  for (int k = 0; k < 3; ++k) {
    auto b = engine_->EvaluateViews(*vol, c, poses);
    ASSERT_TRUE(b.ok()) << b.status().ToString();
    for (size_t i = 0; i < poses.size(); ++i) EXPECT_EQ((*b)[i].mi.mi_bits, (*a)[i].mi.mi_bits);
  }
  churn.join();
  done = true;
  reader.join();
  EXPECT_GT(readings.load(), 0);
  EXPECT_EQ(incoherent.load(), 0);
  EXPECT_EQ(engine_->Memory().resident_bytes, held);
}

// A large render polls its cancellation as it goes (the CUDA engine after
// each band of ~2M pixels, the CPU engine every ~16k pixels a worker), so a
// render past its deadline gives the engine back part-way: cancelled at the
// third poll, an 8M-pixel render stops naming the rows it had done.
TEST_P(Conformance, LargeRenderStopsPartWayWhenCancelled) {
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig c = BaseConfig(2048);
  c.camera.height = 4096;
  int polls = 0;
  EvalControl control;
  control.cancelled = [&] { return ++polls >= 3; };
  auto r = engine_->Render(*vol, c, Pose{0.3, 0.2}, control);
  ASSERT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
  const std::string m(r.status().message());
  const std::string lead = "render cancelled after ";
  const size_t at = m.find(lead);
  ASSERT_NE(at, std::string::npos) << m;
  EXPECT_LT(std::stoi(m.substr(at + lead.size())), 4096) << m;
  EXPECT_NE(m.find(" of 4096 rows"), std::string::npos) << m;
}

// A view of more pixels than one launch marches goes in bands of rows
// whose counts add up: the same MI and samples as the whole view's
// histogram (ViewHistogram: one launch).
TEST_P(Conformance, ViewsLargerThanALaunchAddUpTheirBands) {
  if (GetParam() == EngineKind::kCpu) GTEST_SKIP() << "the cpu engine marches a view in tiles, not launches";
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig c = BaseConfig(4096);
  c.camera.height = 2112;  // 8.65M pixels: bands of 2048 and 64 rows
  const Pose pose{0.4, -0.3};
  ViewResult whole;
  ASSERT_TRUE(engine_->ViewHistogram(*vol, c, pose, &whole).ok());
  auto banded = engine_->EvaluateViews(*vol, c, std::vector<Pose>{pose});
  ASSERT_TRUE(banded.ok()) << banded.status().ToString();
  EXPECT_EQ((*banded)[0].mi.mi_bits, whole.mi.mi_bits);
  EXPECT_EQ((*banded)[0].samples_marched, whole.samples_marched);
  EXPECT_EQ((*banded)[0].samples_skipped, whole.samples_skipped);
}

// A large view polls cancellation as it goes (the CUDA engine between its
// bands of rows, the CPU engine between tiles): cancelled at the third
// poll, a 17M-pixel view stops part-way.
TEST_P(Conformance, LargeViewStopsPartWayWhenCancelled) {
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig c = BaseConfig(4096);
  c.camera.height = 4160;
  std::atomic<int> polls{0};  // the cpu engine's workers poll concurrently
  EvalControl control;
  control.cancelled = [&] { return ++polls >= 3; };
  auto r = engine_->EvaluateViews(*vol, c, std::vector<Pose>{Pose{0.3, 0.2}}, control);
  ASSERT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
  // A map of 2048^2 views, cancelled at the eighth poll or at the first
  // poll after a view is done, whichever comes first: the CPU engine polls
  // every few tiles of a view, the CUDA engine between launches of several
  // views (its first launch marches 2 of them), so both stop part-way. The
  // longest time between polls is printed (the engine's cancellation
  // granularity).
  c.camera.height = c.camera.width = 2048;
  std::mutex mu;
  auto last = std::chrono::steady_clock::now();
  double longest_ms = 0;
  int map_polls = 0;
  size_t views_done = 0;
  control.progress = [&](size_t done, size_t) {
    std::lock_guard<std::mutex> lock(mu);
    views_done = done;
  };
  control.cancelled = [&] {
    std::lock_guard<std::mutex> lock(mu);
    const auto now = std::chrono::steady_clock::now();
    longest_ms = std::max(longest_ms, std::chrono::duration<double, std::milli>(now - last).count());
    last = now;
    return ++map_polls >= 8 || views_done > 0;
  };
  std::vector<Pose> map(64);
  for (size_t k = 0; k < map.size(); ++k) map[k] = Pose{0.1 * static_cast<double>(k), 0.3};
  r = engine_->EvaluateViews(*vol, c, map, control);
  ASSERT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
  const std::string m(r.status().message());
  const std::string lead = "evaluation cancelled after ";
  ASSERT_EQ(m.rfind(lead, 0), 0u) << m;
  EXPECT_LT(std::stoi(m.substr(lead.size())), 64) << m;
  EXPECT_NE(m.find(" of 64 views"), std::string::npos) << m;
  std::printf("[ polls    ] 64 views at 2048^2: longest time between polls %.2f ms (%s)\n", longest_ms,
              std::string(r.status().message()).c_str());
}

}  // namespace
}  // namespace vopt::engine::conformance
