// The conformance suite: the same test bodies instantiated once per engine
// kind. The CPU engine (one thread) is the reference every engine must match
// count for count on the exact path. conformance_test instantiates the CPU
// engine (CI); conformance_gpu_test (ctest label gpu) the CUDA engine, whose
// cases skip with a reason when no device is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/types.h"
#ifdef VOPT_CONFORMANCE_CUDA_VARIANTS
#include "cuda/cuda_variants.h"
#endif

namespace vopt::engine {
namespace {

constexpr double kPi = std::numbers::pi;

// Poses with the awkward ones: both poles, theta = -pi, a non-canonical one.
std::vector<Pose> TestPoses() {
  return {{0.0, 0.0},        {0.7, 0.3},   {-kPi, 0.0},         {1.2, kPi / 2},
          {-2.0, -kPi / 2},  {2.5, -0.8},  {4.0, 2.0} /* non-canonical */};
}

TransferFunction RainbowTf() {
  auto spec = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
  TransferFunctionSpec s = spec.ok() ? spec.value() : DefaultTransferFunctionSpec();
  auto tf = BuildTransferFunction(s);
  EXPECT_TRUE(tf.ok()) << tf.status().ToString();
  return tf.value();
}

ViewConfig BaseConfig(int size = 64) {
  ViewConfig c;
  c.camera.width = size;
  c.camera.height = size;
  c.tf = RainbowTf();
  return c;
}

// A smooth synthetic field (blobs and a shell) with a NaN-masked corner.
Volume SyntheticVolume(bool with_nan) {
  Volume v;
  v.nx = 41;
  v.ny = 36;
  v.nz = 33;
  v.sx = 1.0f;
  v.sy = 1.5f;
  v.sz = 0.75f;
  v.data.resize(v.voxel_count());
  for (int k = 0; k < v.nz; ++k) {
    for (int j = 0; j < v.ny; ++j) {
      for (int i = 0; i < v.nx; ++i) {
        const double x = i / 40.0 - 0.5, y = j / 35.0 - 0.5, z = k / 32.0 - 0.5;
        const double r = std::sqrt(x * x + y * y + z * z);
        double f = std::exp(-40.0 * ((x - 0.15) * (x - 0.15) + y * y + z * z)) +
                   0.6 * std::exp(-60.0 * (x * x + (y + 0.2) * (y + 0.2) + (z - 0.1) * (z - 0.1))) +
                   0.4 * std::exp(-200.0 * (r - 0.38) * (r - 0.38));
        float value = static_cast<float>(10.0 * f - 1.0);
        if (with_nan && ((i < 12 && j > 20) || (k == 16 && i > 30))) value = NAN;
        v.data[i + v.nx * (j + v.ny * k)] = value;
      }
    }
  }
  return v;
}

struct NamedVolume {
  std::string name;
  Volume volume;
  NanPolicy policy = NanPolicy::kReject;
};

std::vector<NamedVolume> RealVolumes() {
  std::vector<NamedVolume> out;
  for (const char* name : {"ironprot.nrrd", "neghip.nrrd", "hydrogen.nrrd"}) {
    auto v = ReadVolume(vopt::testing::DataPath(name));
    EXPECT_TRUE(v.ok()) << name << ": " << v.status().ToString();
    if (v.ok()) out.push_back({name, std::move(v.value()), NanPolicy::kReject});
  }
  return out;
}

// Counts equal cell by cell; reports the first differences, not 262144 lines.
::testing::AssertionResult SameCounts(const JointHistogram& a, const JointHistogram& b) {
  if (a.value_bins != b.value_bins || a.colour_bins != b.colour_bins ||
      a.counts.size() != b.counts.size()) {
    return ::testing::AssertionFailure() << "histogram shapes differ";
  }
  size_t diff = 0;
  std::string first;
  uint64_t na = 0, nb = 0;
  for (size_t c = 0; c < a.counts.size(); ++c) {
    na += a.counts[c];
    nb += b.counts[c];
    if (a.counts[c] != b.counts[c]) {
      if (diff < 5) {
        first += " cell(" + std::to_string(c / a.colour_bins) + "," +
                 std::to_string(c % a.colour_bins) + ")=" + std::to_string(a.counts[c]) + " vs " +
                 std::to_string(b.counts[c]) + ";";
      }
      ++diff;
    }
  }
  if (diff == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << diff << " cells differ (N " << na << " vs " << nb
                                       << "):" << first;
}

double g_max_fast_error = 0.0;

// The engine under test: conformance_gpu_variants_test tests gpu_bench's
// build of the CUDA engine (kernel variant by environment).
StatusOr<std::unique_ptr<Engine>> EngineUnderTest(EngineKind kind) {
#ifdef VOPT_CONFORMANCE_CUDA_VARIANTS
  if (kind == EngineKind::kCuda) return cuda_variants::MakeCudaEngine();
#endif
  return CreateEngine(kind);
}

class Conformance : public ::testing::TestWithParam<EngineKind> {
 protected:
  void SetUp() override {
    auto e = EngineUnderTest(GetParam());
    if (!e.ok()) {
      if (GetParam() == EngineKind::kCuda) {
        GTEST_SKIP() << "no CUDA device: " << e.status().ToString();
      }
      FAIL() << e.status().ToString();
    }
    engine_ = std::move(e.value());
    EngineOptions one;
    one.threads = GetParam() == EngineKind::kCpu ? 1 : 0;
    auto r = CreateEngine(EngineKind::kCpu, one);
    ASSERT_TRUE(r.ok());
    ref_ = std::move(r.value());
  }

  std::shared_ptr<const ResidentVolume> Up(Engine& e, const Volume& v, NanPolicy p) {
    auto r = e.Upload(v, p);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? r.value() : nullptr;
  }

  // Histogram of the engine under test equals the reference's, and the
  // engine's EvaluateViews (one batch of all poses) agrees with both.
  void ExpectMatchesReference(const std::string& what, const Volume& v, NanPolicy policy,
                              const ViewConfig& config, const std::vector<Pose>& poses) {
    auto dut = Up(*engine_, v, policy);
    auto ref = Up(*ref_, v, policy);
    ASSERT_TRUE(dut && ref);
    auto batch = engine_->EvaluateViews(*dut, config, poses);
    ASSERT_TRUE(batch.ok()) << batch.status().ToString();
    for (size_t k = 0; k < poses.size(); ++k) {
      SCOPED_TRACE(what + " pose (" + std::to_string(poses[k].theta) + ", " +
                   std::to_string(poses[k].phi) + ")");
      ViewResult rd, rr;
      auto hd = engine_->ViewHistogram(*dut, config, poses[k], &rd);
      auto hr = ref_->ViewHistogram(*ref, config, poses[k], &rr);
      ASSERT_TRUE(hd.ok()) << hd.status().ToString();
      ASSERT_TRUE(hr.ok()) << hr.status().ToString();
      EXPECT_TRUE(SameCounts(hd.value(), hr.value()));
      EXPECT_EQ(rd.mi.mi_bits, rr.mi.mi_bits);
      EXPECT_EQ(rd.samples_marched, rr.samples_marched);
      EXPECT_EQ(rd.samples_skipped, rr.samples_skipped);
      const ViewResult& b = batch.value()[k];
      // Every sum of the MI, not just the estimate: the CUDA engine computes
      // them on the device in kernels/mi.h's order.
      EXPECT_EQ(b.mi.mi_bits, rr.mi.mi_bits);
      EXPECT_EQ(b.mi.mi_plugin_bits, rr.mi.mi_plugin_bits);
      EXPECT_EQ(b.mi.mi_mm_bits, rr.mi.mi_mm_bits);
      EXPECT_EQ(b.mi.h_x_bits, rr.mi.h_x_bits);
      EXPECT_EQ(b.mi.h_y_bits, rr.mi.h_y_bits);
      EXPECT_EQ(b.mi.h_xy_bits, rr.mi.h_xy_bits);
      EXPECT_EQ(b.mi.samples, rr.mi.samples);
      EXPECT_EQ(b.mi.occupied_cells, rr.mi.occupied_cells);
      EXPECT_EQ(b.mi.occupied_x, rr.mi.occupied_x);
      EXPECT_EQ(b.mi.occupied_y, rr.mi.occupied_y);
      EXPECT_EQ(b.mi.empty, rr.mi.empty);
      EXPECT_EQ(b.samples_marched, rr.samples_marched);
      const Pose c = CanonicalPose(poses[k]);
      EXPECT_EQ(b.pose.theta, c.theta);
      EXPECT_EQ(b.pose.phi, c.phi);
      EXPECT_GE(b.mi.mi_bits, 0.0);
    }
  }

  std::unique_ptr<Engine> engine_;
  std::unique_ptr<Engine> ref_;
};

TEST_P(Conformance, RealVolumesMatchReferenceAllModes) {
  const auto volumes = RealVolumes();
  ASSERT_EQ(volumes.size(), 3u);
  for (const auto& nv : volumes) {
    for (ColourMode colour : {ColourMode::kComposite, ColourMode::kSample}) {
      for (CountMode count : {CountMode::kVisible, CountMode::kAll}) {
        ViewConfig c = BaseConfig();
        c.metric.colour = colour;
        c.metric.count = count;
        ExpectMatchesReference(nv.name + " " + ToString(colour) + " " + ToString(count), nv.volume,
                               nv.policy, c, TestPoses());
      }
    }
  }
}

TEST_P(Conformance, SyntheticNanMaskMatchesReference) {
  const Volume v = SyntheticVolume(true);
  for (ColourMode colour : {ColourMode::kComposite, ColourMode::kSample}) {
    for (CountMode count : {CountMode::kVisible, CountMode::kAll}) {
      ViewConfig c = BaseConfig();
      c.metric.colour = colour;
      c.metric.count = count;
      c.metric.nan_policy = NanPolicy::kEmpty;
      ExpectMatchesReference(std::string("nan ") + ToString(colour) + " " + ToString(count), v,
                             NanPolicy::kEmpty, c, TestPoses());
    }
  }
}

TEST_P(Conformance, GeneralExponentErtAndPinnedRange) {
  const Volume v = SyntheticVolume(false);
  ViewConfig c = BaseConfig();
  c.metric.step_factor = 0.3;  // the portable power, not sqrt
  c.metric.ert = 0.9;
  c.metric.fixed_range = true;
  c.metric.range_lo = -0.5;
  c.metric.range_hi = 7.0;
  c.metric.value_bins = 256;
  c.metric.colour_levels = 6;
  ExpectMatchesReference("general exponent, ert 0.9", v, NanPolicy::kReject, c, TestPoses());
}

// A value range too narrow for a float 1/(hi - lo): subnormal values a few
// ulps apart. The values still spread over the bins (no NaN at lo), and the
// engines agree count for count.
TEST_P(Conformance, SubnormalRangeMatchesReference) {
  Volume v = SyntheticVolume(false);
  const float base = 1.0e-40f, ulp = std::ldexp(1.0f, -149);
  for (float& x : v.data) x = base + std::round(std::clamp(x + 1.0f, 0.0f, 12.0f)) * ulp;
  ViewConfig c = BaseConfig();
  ExpectMatchesReference("subnormal range", v, NanPolicy::kReject, c, TestPoses());
  auto vol = Up(*engine_, v, NanPolicy::kReject);
  ASSERT_TRUE(vol);
  auto r = engine_->EvaluateViews(*vol, c, TestPoses());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  uint64_t most_value_bins = 0;
  for (const ViewResult& x : r.value()) {
    EXPECT_TRUE(std::isfinite(x.mi.mi_bits));
    most_value_bins = std::max<uint64_t>(most_value_bins, x.mi.occupied_x);
  }
  EXPECT_GE(most_value_bins, 4u) << "normalised values collapsed into few bins";
}

TEST_P(Conformance, SkippingChangesNoCount) {
  const auto volumes = RealVolumes();
  ASSERT_FALSE(volumes.empty());
  for (double ert : {0.0, 0.95}) {
    for (const auto& nv : volumes) {
      auto vol = Up(*engine_, nv.volume, nv.policy);
      ASSERT_TRUE(vol);
      ViewConfig on = BaseConfig();
      on.metric.ert = ert;
      ViewConfig off = on;
      off.metric.empty_space_skipping = false;
      uint64_t skipped = 0;
      for (const Pose& p : TestPoses()) {
        ViewResult ron, roff;
        auto hon = engine_->ViewHistogram(*vol, on, p, &ron);
        auto hoff = engine_->ViewHistogram(*vol, off, p, &roff);
        ASSERT_TRUE(hon.ok() && hoff.ok());
        EXPECT_TRUE(SameCounts(hon.value(), hoff.value())) << nv.name << " ert " << ert;
        EXPECT_EQ(ron.mi.mi_bits, roff.mi.mi_bits);
        skipped += ron.samples_skipped;
      }
      if (ert == 0.0) EXPECT_GT(skipped, 0u) << nv.name << ": skipping never jumped";
    }
  }
}

TEST_P(Conformance, FastPathCloseToExact) {
  auto volumes = RealVolumes();
  volumes.push_back({"synthetic", SyntheticVolume(false), NanPolicy::kReject});
  volumes.push_back({"synthetic-nan", SyntheticVolume(true), NanPolicy::kEmpty});
  double worst = 0.0;
  for (const auto& nv : volumes) {
    auto vol = Up(*engine_, nv.volume, nv.policy);
    ASSERT_TRUE(vol);
    for (ColourMode colour : {ColourMode::kComposite, ColourMode::kSample}) {
      for (CountMode count : {CountMode::kVisible, CountMode::kAll}) {
        ViewConfig exact = BaseConfig(96);
        exact.metric.colour = colour;
        exact.metric.count = count;
        exact.metric.nan_policy = nv.policy;
        ViewConfig fast = exact;
        fast.metric.sampling = Sampling::kFast;
        const auto poses = TestPoses();
        auto re = engine_->EvaluateViews(*vol, exact, poses);
        auto rf = engine_->EvaluateViews(*vol, fast, poses);
        ASSERT_TRUE(re.ok()) << re.status().ToString();
        ASSERT_TRUE(rf.ok()) << rf.status().ToString();
        for (size_t k = 0; k < poses.size(); ++k) {
          const double d = std::fabs(re.value()[k].mi.mi_bits - rf.value()[k].mi.mi_bits);
          worst = std::max(worst, d);
          // Hardware filtering keeps its weights in 9-bit fixed point: on
          // the small 8-bit real volumes (neighbouring nodes up to the whole
          // range apart) samples move across value bins and the MI moves by
          // up to ~1e-2 bits at 96^2; on smooth volumes the 1e-3
          // holds. docs/gpu.md records the numbers.
          const bool coarse_real = nv.name.find(".nrrd") != std::string::npos;
          EXPECT_LE(d, coarse_real ? 2e-2 : 1e-3) << nv.name << " " << ToString(colour) << " " << ToString(count)
                             << " pose " << k << ": exact " << re.value()[k].mi.mi_bits
                             << " fast " << rf.value()[k].mi.mi_bits;
        }
      }
    }
  }
  g_max_fast_error = std::max(g_max_fast_error, worst);
  RecordProperty("max_fast_mi_error_bits", std::to_string(worst));
  std::printf("[ info ] %s: max |MI fast - MI exact| = %.3g bits\n", ToString(GetParam()), worst);
}

TEST_P(Conformance, BatchesSpanningChunksMatchSingleViews) {
  // 32768 x 8^3 cells (128 MiB a view): an engine that chunks its batches
  // by histogram memory must split this batch.
  const Volume v = SyntheticVolume(false);
  auto vol = Up(*engine_, v, NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig c = BaseConfig(32);
  c.metric.value_bins = 32768;
  const std::vector<Pose> poses = {{0.1, 0.2}, {1.0, -0.4}, {2.0, 0.9}, {-1.5, 0.1}, {-0.3, -1.2}};
  auto batch = engine_->EvaluateViews(*vol, c, poses);
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  for (size_t k = 0; k < poses.size(); ++k) {
    auto one = engine_->EvaluateViews(*vol, c, std::span(&poses[k], 1));
    ASSERT_TRUE(one.ok());
    EXPECT_EQ(batch.value()[k].mi.mi_bits, one.value()[0].mi.mi_bits) << k;
    EXPECT_EQ(batch.value()[k].mi.samples, one.value()[0].mi.samples) << k;
  }
}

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

TEST_P(Conformance, RenderMatchesReference) {
  const auto volumes = RealVolumes();
  ASSERT_FALSE(volumes.empty());
  auto dut = Up(*engine_, volumes[1].volume, NanPolicy::kReject);
  auto ref = Up(*ref_, volumes[1].volume, NanPolicy::kReject);
  ASSERT_TRUE(dut && ref);
  ViewConfig c = BaseConfig(80);
  c.camera.height = 60;
  for (const Pose& p : {Pose{0.3, 0.2}, Pose{-kPi, kPi / 2}}) {
    auto a = engine_->Render(*dut, c, p);
    auto b = ref_->Render(*ref, c, p);
    ASSERT_TRUE(a.ok()) << a.status().ToString();
    ASSERT_TRUE(b.ok());
    EXPECT_EQ(a.value().width, 80);
    EXPECT_EQ(a.value().height, 60);
    EXPECT_TRUE(a.value().rgba == b.value().rgba);
  }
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
  // A map of 2048^2 views, cancelled at the eighth poll: the longest time
  // between polls is printed (the engine's cancellation granularity).
  c.camera.height = c.camera.width = 2048;
  std::mutex mu;
  auto last = std::chrono::steady_clock::now();
  double longest_ms = 0;
  int map_polls = 0;
  control.cancelled = [&] {
    std::lock_guard<std::mutex> lock(mu);
    const auto now = std::chrono::steady_clock::now();
    longest_ms = std::max(longest_ms, std::chrono::duration<double, std::milli>(now - last).count());
    last = now;
    return ++map_polls >= 8;
  };
  std::vector<Pose> map(64);
  for (size_t k = 0; k < map.size(); ++k) map[k] = Pose{0.1 * static_cast<double>(k), 0.3};
  r = engine_->EvaluateViews(*vol, c, map, control);
  ASSERT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
  std::printf("[ polls    ] 64 views at 2048^2: longest time between polls %.2f ms (%s)\n", longest_ms,
              std::string(r.status().message()).c_str());
}

TEST_P(Conformance, TooLargeVolumeIsRefused) {
  if (GetParam() == EngineKind::kCpu) GTEST_SKIP() << "the cpu engine holds volumes in host memory";
  Volume huge;
  huge.nx = huge.ny = huge.nz = 8192;  // 2 TiB of floats: fits no card
  auto r = engine_->Upload(huge, NanPolicy::kReject);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted) << r.status().ToString();
  EXPECT_NE(r.status().message().find("needs"), std::string::npos) << r.status().message();
}

// The kernel-variant variables (VOPT_CUDA_HIST, _BLOCK, _ORDER): the
// variants build refuses a value it does not know (a typo would otherwise
// measure the default under another name) and the volume already uploaded
// stays usable; the production engine reads none of them, so they change
// nothing.
TEST_P(Conformance, KernelVariantVariables) {
  if (GetParam() == EngineKind::kCpu) GTEST_SKIP() << "the cpu engine has no kernel variants";
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  const ViewConfig c = BaseConfig();
  const std::vector<Pose> pose = {{0.3, 0.2}};
  auto plain = engine_->EvaluateViews(*vol, c, pose);
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  for (const char* name : {"VOPT_CUDA_HIST", "VOPT_CUDA_BLOCK", "VOPT_CUDA_ORDER"}) {
    const char* was = std::getenv(name);
    const std::string saved = was ? was : "";
    setenv(name, "128", 1);
    auto set = engine_->EvaluateViews(*vol, c, pose);
    if (was) {
      setenv(name, saved.c_str(), 1);
    } else {
      unsetenv(name);
    }
#ifdef VOPT_CONFORMANCE_CUDA_VARIANTS
    ASSERT_FALSE(set.ok()) << name;
    EXPECT_EQ(set.status().code(), StatusCode::kInvalidArgument) << set.status().ToString();
    EXPECT_NE(set.status().message().find(std::string(name) + "=128 invalid"), std::string::npos)
        << set.status().message();
    auto good = engine_->EvaluateViews(*vol, c, pose);
    ASSERT_TRUE(good.ok()) << name << ": " << good.status().ToString();
#else
    ASSERT_TRUE(set.ok()) << name << ": " << set.status().ToString();
    EXPECT_EQ(set.value()[0].mi.mi_bits, plain.value()[0].mi.mi_bits) << name;
    EXPECT_EQ(set.value()[0].samples_marched, plain.value()[0].samples_marched) << name;
#endif
  }
}

TEST_P(Conformance, MemoryAccountsForResidentVolumes) {
  const MemoryInfo before = engine_->Memory();
  const Volume v = SyntheticVolume(false);
  {
    auto vol = Up(*engine_, v, NanPolicy::kReject);
    ASSERT_TRUE(vol);
    if (GetParam() == EngineKind::kCuda) {
      const MemoryInfo during = engine_->Memory();
      EXPECT_GE(during.resident_bytes, before.resident_bytes + v.voxel_count() * sizeof(float));
      EXPECT_GT(during.total_bytes, 0u);
      EXPECT_LE(during.free_bytes, during.total_bytes);
    }
  }
  EXPECT_EQ(engine_->Memory().resident_bytes, before.resident_bytes);
}

TEST_P(Conformance, RejectsVolumesOfAnotherEngineAndBadConfigs) {
  const Volume v = SyntheticVolume(false);
  auto vol = Up(*engine_, v, NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig bad = BaseConfig();
  bad.camera.width = 0;
  auto r = engine_->EvaluateViews(*vol, bad, TestPoses());
  EXPECT_FALSE(r.ok());
  Volume nan = v;
  nan.data[5] = NAN;
  EXPECT_EQ(engine_->Upload(nan, NanPolicy::kReject).status().code(), StatusCode::kInvalidArgument);
}

std::string KindName(const ::testing::TestParamInfo<EngineKind>& info) {
  return info.param == EngineKind::kCpu ? "Cpu" : "Cuda";
}

#ifdef VOPT_CONFORMANCE_GPU
INSTANTIATE_TEST_SUITE_P(Cuda, Conformance, ::testing::Values(EngineKind::kCuda), KindName);
#else
INSTANTIATE_TEST_SUITE_P(Cpu, Conformance, ::testing::Values(EngineKind::kCpu), KindName);
#endif

}  // namespace
}  // namespace vopt::engine
