// The conformance suite's fixture, shared by its test files: the engine
// under test (one per instantiation: conformance_test.cc instantiates it),
// the single-thread CPU reference, the test poses, volumes and configs, and
// the cell-by-cell histogram comparison.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/types.h"
#ifdef VOPT_CONFORMANCE_CUDA_VARIANTS
#include "cuda/cuda_variants.h"
#endif

namespace vopt::engine::conformance {

inline constexpr double kPi = std::numbers::pi;

// Poses with the awkward ones: both poles, theta = -pi, a non-canonical one.
inline std::vector<Pose> TestPoses() {
  return {{0.0, 0.0},        {0.7, 0.3},   {-kPi, 0.0},         {1.2, kPi / 2},
          {-2.0, -kPi / 2},  {2.5, -0.8},  {4.0, 2.0} /* non-canonical */};
}

inline TransferFunction RainbowTf() {
  auto spec = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
  TransferFunctionSpec s = spec.ok() ? spec.value() : DefaultTransferFunctionSpec();
  auto tf = BuildTransferFunction(s);
  EXPECT_TRUE(tf.ok()) << tf.status().ToString();
  return tf.value();
}

inline ViewConfig BaseConfig(int size = 64) {
  ViewConfig c;
  c.camera.width = size;
  c.camera.height = size;
  c.tf = RainbowTf();
  return c;
}

// A smooth synthetic field (blobs and a shell) with a NaN-masked corner.
inline Volume SyntheticVolume(bool with_nan) {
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

inline std::vector<NamedVolume> RealVolumes() {
  std::vector<NamedVolume> out;
  for (const char* name : {"ironprot.nrrd", "neghip.nrrd", "hydrogen.nrrd"}) {
    auto v = ReadVolume(vopt::testing::DataPath(name));
    EXPECT_TRUE(v.ok()) << name << ": " << v.status().ToString();
    if (v.ok()) out.push_back({name, std::move(v.value()), NanPolicy::kReject});
  }
  return out;
}

// Counts equal cell by cell; reports the first differences, not 262144 lines.
inline ::testing::AssertionResult SameCounts(const JointHistogram& a, const JointHistogram& b) {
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


// The engine under test: conformance_gpu_variants_test tests gpu_bench's
// build of the CUDA engine (kernel variant by environment).
inline StatusOr<std::unique_ptr<Engine>> EngineUnderTest(EngineKind kind) {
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

}  // namespace vopt::engine::conformance
