// Nelder-Mead over (theta, phi): analytic landscapes, budgets, speculation,
// presets and overrides, and the default strategy on ironprot against a
// refined dense scan.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <numbers>

#include "optimiser_test_util.h"
#include "status_matchers.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;
using namespace optimiser_testing;

TEST(Optimiser, FindsAnalyticMaximaIncludingPoleAndSeam) {
  for (const Pose target : std::vector<Pose>{{2.0, 0.6}, {-0.4, -1.45}, {kPi - 0.03, 0.1}, {0.0, kPi / 2}}) {
    // The defaults find it; their starts stop on their per-start budget
    // (25) as often as on tol, so `converged` is checked on the plain search.
    const auto d = FindBestView(Bump(target), OptimiserOptions{}).value();
    EXPECT_LT(GreatCircleAngle(d.pose, target), 1.0 * kDeg) << target.theta << "," << target.phi;
    OptimiserOptions o = OldDefault();
    o.max_evals = 200;
    const auto r = FindBestView(Bump(target), o).value();
    EXPECT_LT(GreatCircleAngle(r.pose, target), 1.0 * kDeg) << target.theta << "," << target.phi;
    EXPECT_TRUE(r.converged) << target.theta << "," << target.phi;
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
  OptimiserOptions o = OldDefault();
  o.max_evals = 8;  // after the 32-view scan
  o.starts = 3;
  int calls = 0;
  const auto r = FindBestView(Bump({1.0, 0.3}, &calls), o).value();
  EXPECT_EQ(r.scan_evaluations, 32);
  EXPECT_LE(r.evaluations - r.scan_evaluations, 8);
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

// A scan image at least the query's on both sides runs at the query's; a
// smaller one (on either side) is kept.
TEST(Optimiser, ForImageDropsAScanNoSmallerThanTheQuery) {
  OptimiserOptions o;
  o.scan_width = o.scan_height = 128;
  EXPECT_EQ(ForImage(o, 64, 64).scan_width, 0);
  EXPECT_EQ(ForImage(o, 128, 128).scan_height, 0);
  EXPECT_EQ(ForImage(o, 512, 512).scan_width, 128);
  EXPECT_EQ(ForImage(o, 64, 256).scan_height, 128);  // smaller than the query's height: kept
  o.scan_width = o.scan_height = 0;
  EXPECT_EQ(ForImage(o, 16, 16).scan_width, 0);
  EXPECT_EQ(ForImage(o, 16, 16).coarse_views, o.coarse_views);
}

// Each engine's default search is valid, the CPU's is the struct's, and
// OverridesOf sets every field (applied to anything, it gives o back).
TEST(Optimiser, DefaultSearchPerEngine) {
  const OptimiserOptions cpu = DefaultSearch(EngineKind::kCpu);
  EXPECT_EQ(cpu.coarse_views, OptimiserOptions{}.coarse_views);
  EXPECT_EQ(cpu.max_evals, OptimiserOptions{}.max_evals);
  for (EngineKind k : {EngineKind::kAuto, EngineKind::kCpu, EngineKind::kCuda}) {
    const OptimiserOptions d = DefaultSearch(k);
    EXPECT_TRUE(ValidateOptimiserOptions(d).ok()) << ToString(k) << ": " << ValidateOptimiserOptions(d).ToString();
    OptimiserOptions other;
    other.coarse_views = 7;
    other.scan_width = other.scan_height = 5;
    other.speculate = !d.speculate;
    other.tol_deg = 3;
    const OptimiserOptions back = ApplyOverrides(other, OverridesOf(d));
    EXPECT_EQ(back.coarse_views, d.coarse_views);
    EXPECT_EQ(back.scan_width, d.scan_width);
    EXPECT_EQ(back.speculate, d.speculate);
    EXPECT_EQ(back.tol_deg, d.tol_deg);
    EXPECT_EQ(back.polish_evals, d.polish_evals);
  }
}

// A preset sets its search fields and nothing else: the objective, the
// first step, the basin separation and the prune margin stay the base's.
TEST(Optimiser, PresetSetsOnlyItsSearchFields) {
  ASSERT_OK_AND_ASSIGN(const Preset fast, FindPreset("fast", EngineKind::kCuda));
  OptimiserOptions o;
  o.objective = Objective::kMinimize;
  o.initial_step_deg = 7;
  o.basin_sep_deg = 33;
  o.prune_margin = 0.5;
  o.coarse_views = o.scan_width = o.scan_height = 17;  // search fields: the preset's replace them
  o.speculate = !fast.search.speculate;
  o.tol_deg = 9;
  ApplyPreset(fast, &o);
  EXPECT_EQ(o.objective, Objective::kMinimize);
  EXPECT_EQ(o.initial_step_deg, 7);
  EXPECT_EQ(o.basin_sep_deg, 33);
  EXPECT_EQ(o.prune_margin, 0.5);
  EXPECT_EQ(o.coarse_views, fast.search.coarse_views);
  EXPECT_EQ(o.scan_width, fast.search.scan_width);
  EXPECT_EQ(o.scan_height, fast.search.scan_height);
  EXPECT_EQ(o.speculate, fast.search.speculate);
  EXPECT_EQ(o.tol_deg, fast.search.tol_deg);
  EXPECT_EQ(o.max_evals, fast.search.starts * fast.search.evals_per_start + fast.search.polish_evals);
  const OptimiserOverrides ov = SearchOverrides(fast);
  EXPECT_FALSE(ov.objective.has_value());
  EXPECT_FALSE(ov.initial_step_deg.has_value());
  EXPECT_FALSE(ov.basin_sep_deg.has_value());
  EXPECT_FALSE(ov.prune_margin.has_value());
  EXPECT_EQ(ov.polish_evals, fast.search.polish_evals);
  EXPECT_NE(fast.summary.find("polish " + std::to_string(fast.search.polish_evals)), std::string::npos) << fast.summary;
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


// Speculation changes how the points are batched, never the search: the same
// views in the same order, the same answer, the same budget; fewer batches.
TEST(Optimiser, SpeculationGivesTheSameSearchInFewerBatches) {
  int cases = 0, fewer = 0, with_unused = 0;
  for (int starts : {1, 3}) {
    for (int max_evals : {12, 40, 45, 100, 300}) {
      for (Objective objective : {Objective::kMaximize, Objective::kMinimize}) {
        for (double tol : {0.5, 0.05}) {
          OptimiserOptions o = OldDefault();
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
          EXPECT_LE(spec.evaluations - spec.scan_evaluations, max_evals);
          EXPECT_EQ(spec.scan_evaluations, plain.scan_evaluations);
          EXPECT_EQ(plain.pose.theta, spec.pose.theta);
          EXPECT_EQ(plain.pose.phi, spec.pose.phi);
          EXPECT_EQ(plain.converged, spec.converged);
          EXPECT_EQ(plain.speculative_unused, 0);
          EXPECT_EQ(plain.batches, plain_calls);
          EXPECT_EQ(spec.batches, spec_calls);
          // Every evaluated view is either used or counted as unused.
          // The noise probes are one batch of their own after the search.
          EXPECT_EQ(spec_views, spec.evaluations + spec.speculative_unused + spec.noise_evaluations);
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

// max_evals used to count every evaluation, the scan's too (default 100);
// it now counts those after the scan (default 68). The numbers below were
// measured with the old code (commit 999b896) and its old budgets: the same
// searches must come out, evaluation for evaluation, bit for bit.
TEST(Optimiser, DefaultSearchUnchangedByTheBudgetsNewMeaning) {
  struct Case {
    const char* name;
    std::vector<Pose> seeds;
    int starts;
    Objective objective;
    double tol_deg;
    int max_evals;  // new meaning; the old total was this + 32
    int evaluations, batches, starts_run;
    bool converged;
    double theta, phi, mi;
  };
  const Case cases[] = {
      // OldDefault(): old max_evals 100.
      {"default", {}, 1, Objective::kMaximize, 0.5, OldDefault().max_evals, 62, 30, 1, true,
       0x1.5f66b2fdf2178p+0, 0x1.3bb43ade26ae8p-2, 0x1.35c16e83e51f6p+0},
      {"seeded", {{-1.9, -0.6}}, 1, Objective::kMaximize, 0.5, OldDefault().max_evals, 92, 31, 2, true,
       0x1.5f66b2fdf2178p+0, 0x1.3bb43ade26ae8p-2, 0x1.35c16e83e51f6p+0},
      // The budget binds: old totals 100 and 150.
      {"tight", {}, 1, Objective::kMaximize, 0.001, OldDefault().max_evals, 100, 68, 1, false,
       0x1.5f8dfd5ecf478p+0, 0x1.3d0e2bdc16e4dp-2, 0x1.35c1f08af7658p+0},
      {"min3", {}, 3, Objective::kMinimize, 0.5, 150 - 32, 150, 41, 3, false,
       -0x1.404c5d705a454p+1, -0x1.b78438fb954a5p-2, -0x1.43abe7b22a53cp+0},
  };
  // The search before issue 12 (OldDefault; the defaults changed since).
  EXPECT_EQ(OldDefault().max_evals, 68);
  EXPECT_EQ(OldDefault().coarse_views, 32);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    int calls = 0, views = 0;
    OptimiserOptions o = OldDefault();
    o.seeds = c.seeds;
    o.starts = c.starts;
    o.objective = c.objective;
    o.tol_deg = c.tol_deg;
    o.max_evals = c.max_evals;
    const auto r = FindBestView(Ripples(&calls, &views), o).value();
    EXPECT_EQ(r.evaluations, c.evaluations);
    EXPECT_EQ(r.scan_evaluations, 32);
    EXPECT_EQ(r.batches, c.batches + 1);  // + the noise probes' batch after the search
    EXPECT_EQ(r.noise_evaluations, 4);
    EXPECT_EQ(r.starts, c.starts_run);
    EXPECT_EQ(r.converged, c.converged);
    EXPECT_EQ(r.pose.theta, c.theta);
    EXPECT_EQ(r.pose.phi, c.phi);
    EXPECT_EQ(r.best.mi.mi_bits, c.mi);
    EXPECT_LE(r.evaluations - r.scan_evaluations, o.max_evals);
  }
}

// The symptom: --coarse 128 with the old default budget (100) cut the scan
// at 100 views and left Nelder-Mead nothing.
TEST(Optimiser, CoarseScanIsNeverCutByTheBudget) {
  for (int max_evals : {1, 10, 68}) {
    SCOPED_TRACE(max_evals);
    OptimiserOptions o = OldDefault();
    o.coarse_views = 128;
    o.max_evals = max_evals;
    int calls = 0, views = 0;
    const auto r = FindBestView(Ripples(&calls, &views), o).value();
    EXPECT_EQ(r.scan_evaluations, 128);
    const int nm = r.evaluations - r.scan_evaluations;
    EXPECT_LE(nm, max_evals);
    EXPECT_EQ(views, r.evaluations + r.noise_evaluations);
    int scan_tagged = 0;
    for (int s : r.start_of_view) scan_tagged += s == -1;
    EXPECT_EQ(scan_tagged, 128);
    if (max_evals >= 3) {
      // A simplex fits: Nelder-Mead runs, and either converges or uses the
      // budget up (its next round would not fit).
      EXPECT_GT(nm, 0);
      EXPECT_TRUE(r.converged || nm > max_evals - 2) << nm;
    } else {
      EXPECT_EQ(nm, 0);  // not even a simplex's two new vertices
    }
  }
}

TEST(Optimiser, SeedsShareTheNelderMeadBudget) {
  OptimiserOptions o = OldDefault();
  o.max_evals = 3;
  o.seeds = {{0.1, 0.1}, {0.2, 0.2}, {0.3, 0.3}, {0.4, 0.4}, {0.5, 0.5}};
  const auto r = FindBestView(Bump({1.0, 0.3}), o).value();
  EXPECT_EQ(r.scan_evaluations, 32);
  EXPECT_EQ(r.evaluations, 32 + 3);  // three seeds, no room for a simplex
  o.coarse_views = 0;
  const auto no_scan = FindBestView(Bump({1.0, 0.3}), o).value();
  EXPECT_EQ(no_scan.scan_evaluations, 0);
  EXPECT_EQ(no_scan.evaluations, 3);
}

// ApplyOverrides: one case per field; each changes exactly its field.
bool SameExcept(const OptimiserOptions& a, const OptimiserOptions& b, const std::string& field) {
  return (field == "scan_width" || a.scan_width == b.scan_width) &&
         (field == "scan_height" || a.scan_height == b.scan_height) &&
         (field == "plane_views" || a.plane_views == b.plane_views) &&
         (field == "evals_per_start" || a.evals_per_start == b.evals_per_start) &&
         (field == "prune_rounds" || a.prune_rounds == b.prune_rounds) &&
         (field == "polish_evals" || a.polish_evals == b.polish_evals) &&
         (field == "basin_sep_deg" || a.basin_sep_deg == b.basin_sep_deg) &&
         (field == "prune_margin" || a.prune_margin == b.prune_margin) &&
         (field == "objective" || a.objective == b.objective) &&
         (field == "coarse_views" || a.coarse_views == b.coarse_views) &&
         (field == "starts" || a.starts == b.starts) && (field == "max_evals" || a.max_evals == b.max_evals) &&
         (field == "tol_deg" || a.tol_deg == b.tol_deg) &&
         (field == "initial_step_deg" || a.initial_step_deg == b.initial_step_deg) &&
         (field == "speculate" || a.speculate == b.speculate) && a.seeds.size() == b.seeds.size();
}

class ApplyOverridesTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ApplyOverridesTest, SetsOnlyTheGivenField) {
  const std::string field = GetParam();
  OptimiserOptions base;
  base.objective = Objective::kMinimize;
  base.coarse_views = 7;
  base.starts = 3;
  base.max_evals = 41;
  base.tol_deg = 0.3;
  base.initial_step_deg = 4;
  base.speculate = true;
  base.scan_width = base.scan_height = 48;
  base.plane_views = 24;
  base.evals_per_start = 20;
  base.prune_rounds = 3;
  base.polish_evals = 10;
  base.basin_sep_deg = 25;
  base.prune_margin = 0.2;
  base.seeds = {{0.1, 0.2}};
  OptimiserOverrides v;
  EXPECT_TRUE(v.empty());
  // Values that differ from base's, including the zeros that mean something.
  if (field == "objective") v.objective = Objective::kMaximize;
  if (field == "coarse_views") v.coarse_views = 0;
  if (field == "starts") v.starts = 0;
  if (field == "max_evals") v.max_evals = 9;
  if (field == "tol_deg") v.tol_deg = 2.5;
  if (field == "initial_step_deg") v.initial_step_deg = 0;
  if (field == "speculate") v.speculate = false;
  if (field == "scan_width") v.scan_width = 0;
  if (field == "scan_height") v.scan_height = 0;
  if (field == "plane_views") v.plane_views = 0;
  if (field == "evals_per_start") v.evals_per_start = 0;
  if (field == "prune_rounds") v.prune_rounds = 0;
  if (field == "polish_evals") v.polish_evals = 0;
  if (field == "basin_sep_deg") v.basin_sep_deg = 0;
  if (field == "prune_margin") v.prune_margin = 0;
  ASSERT_FALSE(v.empty()) << "unknown field " << field;
  const OptimiserOptions out = ApplyOverrides(base, v);
  EXPECT_TRUE(SameExcept(base, out, field));
  EXPECT_FALSE(SameExcept(base, out, ""));  // the field did change
  if (field == "objective") EXPECT_EQ(out.objective, Objective::kMaximize);
  if (field == "coarse_views") EXPECT_EQ(out.coarse_views, 0);
  if (field == "starts") EXPECT_EQ(out.starts, 0);
  if (field == "max_evals") EXPECT_EQ(out.max_evals, 9);
  if (field == "tol_deg") EXPECT_EQ(out.tol_deg, 2.5);
  if (field == "initial_step_deg") EXPECT_EQ(out.initial_step_deg, 0.0);
  if (field == "speculate") EXPECT_FALSE(out.speculate);
}

INSTANTIATE_TEST_SUITE_P(EveryField, ApplyOverridesTest,
                         ::testing::Values("objective", "coarse_views", "starts", "max_evals", "tol_deg",
                                           "initial_step_deg", "speculate", "scan_width", "scan_height", "plane_views",
                                           "evals_per_start", "prune_rounds", "polish_evals", "basin_sep_deg",
                                           "prune_margin"),
                         [](const auto& info) { return info.param; });

TEST(ApplyOverrides, NothingSetIsTheBase) {
  OptimiserOptions base;
  base.max_evals = 5;
  base.tol_deg = 1.5;
  const OptimiserOptions out = ApplyOverrides(base, {});
  EXPECT_TRUE(SameExcept(base, out, ""));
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
// range (issue 12's defaults: the scan's 410 views and at most 170 more).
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
  EXPECT_EQ(best.scan_evaluations, 128 + 3 * 96 - 6);
  EXPECT_LE(best.evaluations - best.scan_evaluations, 170);
  const double regret = reference - best.best.mi.mi_bits;
  std::printf("ironprot: reference %.5f, range %.5f, default found %.5f in %d evaluations: regret %.3f%% of range\n",
              reference, range, best.best.mi.mi_bits, best.evaluations, 100 * regret / range);
  EXPECT_LE(regret, 0.01 * range);
}

}  // namespace
}  // namespace vopt
