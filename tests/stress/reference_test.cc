// The reference scan and regret (engine/reference.h) against an analytic
// objective, and presets (engine/presets.h) through the CLI's parsing.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "flags.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/reference.h"

namespace vopt {
namespace {

using namespace engine;
constexpr double kPi = std::numbers::pi;

// f = cos(angle to a peak direction): max 1 at the peak, min -1 opposite.
BatchEvaluator Analytic(Pose peak, int* evals) {
  return [peak, evals](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    std::vector<ViewResult> out;
    for (const Pose& p : poses) {
      ViewResult r;
      r.pose = CanonicalPose(p);
      r.mi.mi_bits = std::cos(GreatCircleAngle(p, peak));
      r.mi.empty = false;
      out.push_back(r);
      ++*evals;
    }
    return out;
  };
}

TEST(Reference, FindsTheAnalyticPeakAndRange) {
  const Pose peak{2.0, 0.6};
  int evals = 0;
  ReferenceOptions o;
  o.scan_views = 500;
  const auto ref = ReferenceScan(Analytic(peak, &evals), o).value();
  EXPECT_EQ(ref.evaluations, evals);
  EXPECT_EQ(ref.scan.size(), 500u + 3 * 360 - 6);  // F(500) and P(360)
  EXPECT_LT(GreatCircleAngle(ref.best_pose, peak) * 180 / kPi, 0.5);
  EXPECT_NEAR(ref.max_bits, 1.0, 1e-4);
  EXPECT_NEAR(ref.min_bits, -1.0, 0.01);
  // The peak itself: zero regret; the antipode: the whole range.
  const Regret at_peak = ComputeRegret(ref, peak, 1.0);
  EXPECT_NEAR(at_peak.bits, 0.0, 1e-4);
  EXPECT_LT(at_peak.angle_deg, 0.5);
  const Pose anti{peak.theta + kPi, -peak.phi};
  const Regret at_anti = ComputeRegret(ref, anti, -1.0);
  EXPECT_NEAR(at_anti.fraction, 1.0, 0.01);
  EXPECT_NEAR(at_anti.angle_deg, 180.0, 0.5);
}

// A smooth hill of height 0.5 plus a ridge 0.02 deg wide along the equator
// phi = 0 (views along a voxel plane) rising to 1 below the hill: the
// 2000 Fibonacci views (none within 0.028 deg of the equator) and the
// refinement from them step over it; the plane views land on it, and the
// reference's best is then the ridge's top, found within a degree.
TEST(Reference, PlaneViewsFindAVoxelPlaneRidge) {
  const Pose hill{-1.0, 0.7}, top{-1.0, 0.0};
  auto ridge = [&](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    std::vector<ViewResult> out;
    for (const Pose& p : poses) {
      ViewResult r;
      r.pose = CanonicalPose(p);
      const double off_deg = std::abs(r.pose.phi) * 180 / kPi;
      const double along = std::cos(GreatCircleAngle(Pose{r.pose.theta, 0.0}, top));
      r.mi.mi_bits = 0.5 * std::cos(GreatCircleAngle(p, hill)) + (off_deg < 0.01 ? 0.5 + 0.5 * along : 0.0);
      r.mi.empty = false;
      out.push_back(r);
    }
    return out;
  };
  ReferenceOptions o;
  o.plane_views = 0;
  const auto without = ReferenceScan(ridge, o).value();
  EXPECT_LT(without.best_bits, 0.501) << "a Fibonacci view landed on the ridge";
  o.plane_views = 360;
  const auto with = ReferenceScan(ridge, o).value();
  EXPECT_EQ(with.scan.size(), 2000u + 3 * 360 - 6);  // the circles meet at the 6 axis views, each once
  EXPECT_GT(with.best_bits, 0.5 * std::cos(0.7) + 0.99);
  EXPECT_LT(GreatCircleAngle(with.best_pose, top) * 180 / kPi, 1.0);
  o.plane_views = 90;
  EXPECT_FALSE(ValidateReferenceOptions(o).ok()) << "not a multiple of 4";
}

TEST(Reference, MinimiseAndValidation) {
  int evals = 0;
  ReferenceOptions o;
  o.scan_views = 300;
  o.objective = Objective::kMinimize;
  const auto ref = ReferenceScan(Analytic({0.5, -0.3}, &evals), o).value();
  EXPECT_NEAR(ref.best_bits, -1.0, 1e-4);
  EXPECT_NEAR(ComputeRegret(ref, ref.best_pose, ref.best_bits, Objective::kMinimize).bits, 0.0, 1e-12);
  o.scan_views = 0;
  EXPECT_FALSE(ReferenceScan(Analytic({}, &evals), o).ok());
  o.scan_views = 10;
  o.refine_max_evals = 2;
  EXPECT_FALSE(ValidateReferenceOptions(o).ok());
}

TEST(Reference, ZeroRange) {
  ReferenceResult r;
  r.best_bits = r.max_bits = r.min_bits = 0.5;
  EXPECT_EQ(ComputeRegret(r, {}, 0.5).fraction, 0.0);
  EXPECT_TRUE(std::isinf(ComputeRegret(r, {}, 0.4).fraction));
}

TEST(Presets, NamesAndUnknown) {
  ASSERT_EQ(Presets().size(), 3u);
  EXPECT_EQ(Presets()[0].name, "fast");
  EXPECT_EQ(Presets()[1].name, "balanced");
  EXPECT_EQ(Presets()[2].name, "accurate");
  for (const auto& p : Presets()) {
    ViewConfig c;
    c.tf.table.assign(256, {1, 1, 1, 1});
    ApplyPreset(p, &c);
    EXPECT_TRUE(ValidateViewConfig(c).ok()) << p.name;
    OptimiserOptions o;
    ApplyPreset(p, &o);
    EXPECT_TRUE(ValidateOptimiserOptions(o).ok()) << p.name;
  }
  auto bad = FindPreset("quick");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("fast, balanced, accurate"), std::string::npos);
}

// Each engine has the three presets; they share the image, metric and step
// fields, and the balanced one's search is the engine's default search.
TEST(Presets, PerEngineShareTheViewFieldsAndBalancedIsTheDefaultSearch) {
  for (EngineKind k : {EngineKind::kAuto, EngineKind::kCpu, EngineKind::kCuda}) {
    ASSERT_EQ(Presets(k).size(), 3u) << ToString(k);
    for (size_t i = 0; i < 3; ++i) {
      const Preset& p = Presets(k)[i];
      const Preset& cpu = Presets(EngineKind::kCpu)[i];
      EXPECT_EQ(p.name, cpu.name);
      EXPECT_EQ(p.width, cpu.width) << p.name;
      EXPECT_EQ(p.value_bins, cpu.value_bins) << p.name;
      EXPECT_EQ(p.step_factor, cpu.step_factor) << p.name;
      OptimiserOptions o;
      ApplyPreset(p, &o);
      EXPECT_TRUE(ValidateOptimiserOptions(o).ok()) << ToString(k) << " " << p.name;
    }
    OptimiserOptions balanced;
    ApplyPreset(FindPreset("balanced", k).value(), &balanced);
    const OptimiserOptions d = DefaultSearch(k);
    EXPECT_EQ(balanced.coarse_views, d.coarse_views) << ToString(k);
    EXPECT_EQ(balanced.scan_width, d.scan_width) << ToString(k);
    EXPECT_EQ(balanced.plane_views, d.plane_views) << ToString(k);
    EXPECT_EQ(balanced.starts, d.starts) << ToString(k);
    EXPECT_EQ(balanced.max_evals, d.max_evals) << ToString(k);
    EXPECT_EQ(balanced.polish_evals, d.polish_evals) << ToString(k);
    EXPECT_EQ(balanced.tol_deg, d.tol_deg) << ToString(k);
  }
  EXPECT_FALSE(FindPreset("quick", EngineKind::kCuda).ok());
}

TEST(Presets, ExplicitOptionsOverrideThePreset) {
  const Preset fast = FindPreset("fast").value();
  CLI::App app;
  cli::SceneFlags scene_flags;
  cli::OptimiserFlags optimiser_flags;
  scene_flags.Add(&app);
  optimiser_flags.Add(&app, true);
  app.parse("--preset fast --bins 77 --tol 3", false);
  const auto scene = scene_flags.Resolve().value();
  const OptimiserOptions opt = ApplyOverrides(OptimiserOptions{}, optimiser_flags.Overrides(scene_flags.preset).value());
  EXPECT_EQ(scene.config.camera.width, fast.width);
  EXPECT_EQ(scene.config.metric.step_factor, fast.step_factor);
  EXPECT_EQ(scene.config.metric.value_bins, 77);
  EXPECT_EQ(opt.max_evals, fast.search.max_evals);
  EXPECT_EQ(opt.coarse_views, fast.search.coarse_views);
  EXPECT_EQ(opt.tol_deg, 3.0);
  // A flag given with the default's value still overrides the preset.
  CLI::App app2;
  cli::SceneFlags scene2;
  scene2.Add(&app2);
  app2.parse("--preset fast --width 256", false);
  EXPECT_EQ(scene2.Resolve().value().config.camera.width, 256);
  EXPECT_NE(fast.width, 256);
  CLI::App app3;
  cli::SceneFlags unknown;
  unknown.Add(&app3);
  app3.parse("--preset turbo", false);
  auto s = unknown.Resolve();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("preset 'turbo' unknown"), std::string::npos) << s.status().message();
}

}  // namespace
}  // namespace vopt
