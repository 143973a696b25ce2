// The conformance suite: the same test bodies instantiated once per engine
// kind. The CPU engine (one thread) is the reference every engine must match
// count for count on the exact path. conformance_test instantiates the CPU
// engine (CI); conformance_gpu_test (ctest label gpu) the CUDA engine, whose
// cases skip with a reason when no device is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "conformance_fixture.h"

namespace vopt::engine::conformance {
namespace {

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
    // docs/spec.md §3's transparent image: the same on both engines, alpha
    // from the opacity (0 in the corner, 255 nowhere but where A rounds to
    // 1), and the straight colour times alpha the opaque image again.
    ViewConfig clear = c;
    clear.camera.transparent = true;
    auto ta = engine_->Render(*dut, clear, p);
    auto tb = ref_->Render(*ref, clear, p);
    ASSERT_TRUE(ta.ok() && tb.ok());
    EXPECT_TRUE(ta->rgba == tb->rgba);
    EXPECT_EQ(ta->rgba[3], 0);
    int worst = 0, translucent = 0;
    for (size_t q = 0; q < ta->rgba.size(); q += 4) {
      translucent += ta->rgba[q + 3] > 0 && ta->rgba[q + 3] < 255;
      for (int k = 0; k < 3; ++k) {
        const int back = static_cast<int>(std::lround(ta->rgba[q + k] * ta->rgba[q + 3] / 255.0));
        worst = std::max(worst, std::abs(back - static_cast<int>(a->rgba[q + k])));
      }
    }
    EXPECT_GT(translucent, 0);
    EXPECT_LE(worst, 2);
  }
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
}  // namespace vopt::engine::conformance
