// Nelder-Mead over (theta, phi): analytic landscapes, budgets, and the
// default strategy on ironprot against a refined dense scan.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

// metric = cos(angle to a target direction): one maximum, at the target.
BatchEvaluator Bump(Pose target, int* calls = nullptr) {
  return [=](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    if (calls) ++*calls;
    std::vector<ViewResult> out;
    for (const Pose& p : poses) {
      ViewResult r;
      r.pose = CanonicalPose(p);
      r.mi.mi_bits = std::cos(GreatCircleAngle(p, target));
      out.push_back(r);
    }
    return out;
  };
}

TEST(Optimiser, FindsAnalyticMaximaIncludingPoleAndSeam) {
  for (const Pose target : std::vector<Pose>{{2.0, 0.6}, {-0.4, -1.45}, {kPi - 0.03, 0.1}, {0.0, kPi / 2}}) {
    OptimiserOptions o;
    o.max_evals = 200;
    const auto r = FindBestView(Bump(target), o).value();
    EXPECT_LT(GreatCircleAngle(r.pose, target), 1.0 * kDeg) << target.theta << "," << target.phi;
    EXPECT_TRUE(r.converged);
    EXPECT_GE(r.pose.theta, -kPi);
    EXPECT_LT(r.pose.theta, kPi);
    EXPECT_LE(std::fabs(r.pose.phi), kPi / 2);
    EXPECT_EQ(r.evaluations, static_cast<int>(r.views.size()));
  }
}

TEST(Optimiser, MinimiseFindsTheAntipode) {
  OptimiserOptions o;
  o.objective = Objective::kMinimize;
  o.max_evals = 200;
  const Pose target{0.5, 0.2};
  const auto r = FindBestView(Bump(target), o).value();
  EXPECT_LT(GreatCircleAngle(r.pose, {0.5 + kPi, -0.2}), 1.0 * kDeg);
}

TEST(Optimiser, RespectsTheBudgetAndBatches) {
  OptimiserOptions o;
  o.max_evals = 40;
  o.starts = 3;
  int calls = 0;
  const auto r = FindBestView(Bump({1.0, 0.3}, &calls), o).value();
  EXPECT_LE(r.evaluations, 40);
  // The scan is one batch and the starts run in lock-step: far fewer
  // batches than evaluations.
  EXPECT_LT(calls, r.evaluations / 2);
}

TEST(Optimiser, WarmStartWithoutScan) {
  OptimiserOptions o;
  o.coarse_views = 0;
  o.seeds = {{0.9, 0.25}};
  o.initial_step_deg = 5;
  const Pose target{1.0, 0.3};
  const auto r = FindBestView(Bump(target), o).value();
  EXPECT_EQ(r.starts, 1);
  EXPECT_LT(GreatCircleAngle(r.pose, target), 1.0 * kDeg);
  EXPECT_LT(r.evaluations, 60);
}

TEST(Optimiser, RefusesBadOptions) {
  OptimiserOptions o;
  o.max_evals = 0;
  EXPECT_FALSE(FindBestView(Bump({0, 0}), o).ok());
  o = {};
  o.tol_deg = -1;
  EXPECT_FALSE(FindBestView(Bump({0, 0}), o).ok());
  o = {};
  o.coarse_views = 0;
  auto r = FindBestView(Bump({0, 0}), o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no start"), std::string::npos);
}

// A bumpy landscape: a broad maximum plus ripples, so searches expand,
// contract and shrink.
BatchEvaluator Ripples(int* calls, int* views) {
  return [=](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    ++*calls;
    *views += static_cast<int>(poses.size());
    std::vector<ViewResult> out;
    for (const Pose& p : poses) {
      ViewResult r;
      r.pose = CanonicalPose(p);
      const double a = GreatCircleAngle(p, {0.8, 0.4}), b = GreatCircleAngle(p, {-2.0, -0.7});
      r.mi.mi_bits = std::cos(a) + 0.3 * std::cos(7.0 * b) + 0.1 * std::sin(5.0 * p.theta);
      out.push_back(r);
    }
    return out;
  };
}

// Speculation changes how the points are batched, never the search: the same
// views in the same order, the same answer, the same budget; fewer batches.
TEST(Optimiser, SpeculationGivesTheSameSearchInFewerBatches) {
  int cases = 0, fewer = 0, with_unused = 0;
  for (int starts : {1, 3}) {
    for (int max_evals : {12, 40, 45, 100, 300}) {
      for (Objective objective : {Objective::kMaximize, Objective::kMinimize}) {
        for (double tol : {0.5, 0.05}) {
          OptimiserOptions o;
          o.starts = starts;
          o.max_evals = max_evals;
          o.objective = objective;
          o.tol_deg = tol;
          int plain_calls = 0, plain_views = 0, spec_calls = 0, spec_views = 0;
          const auto plain = FindBestView(Ripples(&plain_calls, &plain_views), o).value();
          o.speculate = true;
          const auto spec = FindBestView(Ripples(&spec_calls, &spec_views), o).value();
          SCOPED_TRACE("starts " + std::to_string(starts) + " max_evals " + std::to_string(max_evals) + " tol " +
                       std::to_string(tol));
          ASSERT_EQ(plain.views.size(), spec.views.size());
          for (size_t i = 0; i < plain.views.size(); ++i) {
            EXPECT_EQ(plain.views[i].pose.theta, spec.views[i].pose.theta) << i;
            EXPECT_EQ(plain.views[i].pose.phi, spec.views[i].pose.phi) << i;
            EXPECT_EQ(plain.views[i].mi.mi_bits, spec.views[i].mi.mi_bits) << i;
            EXPECT_EQ(plain.start_of_view[i], spec.start_of_view[i]) << i;
          }
          EXPECT_EQ(plain.evaluations, spec.evaluations);
          EXPECT_LE(spec.evaluations, max_evals);
          EXPECT_EQ(plain.pose.theta, spec.pose.theta);
          EXPECT_EQ(plain.pose.phi, spec.pose.phi);
          EXPECT_EQ(plain.converged, spec.converged);
          EXPECT_EQ(plain.speculative_unused, 0);
          EXPECT_EQ(plain.batches, plain_calls);
          EXPECT_EQ(spec.batches, spec_calls);
          // Every evaluated view is either used or counted as unused.
          EXPECT_EQ(spec_views, spec.evaluations + spec.speculative_unused);
          EXPECT_LE(spec.batches, plain.batches);
          ++cases;
          fewer += spec.batches < plain.batches;
          with_unused += spec.speculative_unused > 0;
        }
      }
    }
  }
  EXPECT_GE(fewer, cases / 2) << "speculation rarely saved a batch";
  EXPECT_GT(with_unused, 0);
}

TEST(Optimiser, PropagatesEvaluatorErrors) {
  BatchEvaluator failing = [](std::span<const Pose>) -> StatusOr<std::vector<ViewResult>> {
    return Cancelled("deadline passed");
  };
  auto r = FindBestView(failing, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
}

// Issue 2's acceptance: the default strategy finds the best view of a 36x18
// grid scan's landscape (refined) on ironprot within 1% of the sphere's MI
// range using at most 100 evaluations.
TEST(Optimiser, DefaultStrategyOnIronprot) {
  auto vol = ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
  ASSERT_TRUE(vol.ok()) << vol.status().ToString();
  auto tf = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  auto engine = CreateEngine(EngineKind::kCpu).value();
  auto v = engine->Upload(*vol, NanPolicy::kReject).value();
  ViewConfig c;
  c.camera.width = c.camera.height = 128;
  c.tf = BuildTransferFunction(*tf).value();
  BatchEvaluator eval = [&](std::span<const Pose> p) { return engine->EvaluateViews(*v, c, p); };

  // Reference: the 36x18 scan, refined by tight local searches from its best few.
  const auto grid = GridViews(36, 18);
  const auto scan = eval(grid).value();
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& s : scan) {
    lo = std::min(lo, s.mi.mi_bits);
    hi = std::max(hi, s.mi.mi_bits);
  }
  std::vector<size_t> order(scan.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scan[a].mi.mi_bits > scan[b].mi.mi_bits; });
  double reference = hi;
  for (int k = 0; k < 3; ++k) {
    OptimiserOptions ro;
    ro.coarse_views = 0;
    ro.seeds = {scan[order[k]].pose};
    ro.initial_step_deg = 5;
    ro.tol_deg = 0.1;
    ro.max_evals = 80;
    reference = std::max(reference, FindBestView(eval, ro).value().best.mi.mi_bits);
  }
  const double range = reference - lo;
  ASSERT_GT(range, 0.0);

  const auto best = FindBestView(eval, OptimiserOptions{}).value();
  EXPECT_LE(best.evaluations, 100);
  const double regret = reference - best.best.mi.mi_bits;
  std::printf("ironprot: reference %.5f, range %.5f, default found %.5f in %d evaluations: regret %.3f%% of range\n",
              reference, range, best.best.mi.mi_bits, best.evaluations, 100 * regret / range);
  EXPECT_LE(regret, 0.01 * range);
}

}  // namespace
}  // namespace vopt
