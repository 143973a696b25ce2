// Issue 12's search strategy: scan, basins at least the separation apart,
// lock-step rounds, exact budgets, pruning, plane views, validation.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "optimiser_test_util.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;
using namespace optimiser_testing;

// A broad low hill and a narrow high peak about 140 degrees away: F(32) (36
// deg apart) steps over the peak, F(256) (13 deg) does not.
double HillAndPeak(Pose p) {
  const double hill = 0.5 * std::cos(GreatCircleAngle(p, {0.5, 0.3}));
  const double a = GreatCircleAngle(p, {-1.9, -0.4}) / (10.0 * kDeg);
  return hill + std::exp(-a * a);
}

// Several separate maxima of different heights.
double Bumps(Pose p) {
  const Pose c[] = {{0.5, 0.3}, {-1.9, -0.4}, {2.6, 0.9}, {-0.6, -1.1}, {1.5, -0.2}};
  const double h[] = {0.7, 1.0, 0.8, 0.6, 0.75};
  double v = 0;
  for (int i = 0; i < 5; ++i) {
    const double a = GreatCircleAngle(p, c[i]) / (15.0 * kDeg);
    v = std::max(v, h[i] * std::exp(-a * a));
  }
  return v;
}

OptimiserOptions BatchShaped() {
  OptimiserOptions o = OldDefault();
  o.coarse_views = 256;
  o.starts = 6;
  o.evals_per_start = 25;
  o.prune_rounds = 3;
  o.polish_evals = 10;
  o.max_evals = 6 * 25 + 10;
  return o;
}

TEST(SearchStrategy, FindsTheNarrowPeakTheOldSearchMisses) {
  Recorder old_rec{{}, HillAndPeak}, new_rec{{}, HillAndPeak};
  const auto old_r = FindBestView(old_rec.Evaluator(), OldDefault()).value();
  const auto new_r = FindBestView(new_rec.Evaluator(), BatchShaped()).value();
  const Pose peak{-1.9, -0.4};
  EXPECT_GT(GreatCircleAngle(old_r.pose, peak), 30.0 * kDeg) << "the old search found the peak: a weak test";
  EXPECT_LT(GreatCircleAngle(new_r.pose, peak), 1.0 * kDeg);
  EXPECT_GT(new_r.best.mi.mi_bits, 0.6);  // above the hill's top (0.5)
  EXPECT_LT(old_r.best.mi.mi_bits, 0.5 + 1e-9);
}

TEST(SearchStrategy, LockStepRoundsAreOneCallForEveryStart) {
  for (bool speculate : {false, true}) {
    SCOPED_TRACE(speculate);
    Recorder rec{{}, Bumps};
    OptimiserOptions o = BatchShaped();
    o.prune_rounds = 0;
    o.speculate = speculate;
    const auto r = FindBestView(rec.Evaluator(), o).value();
    ASSERT_EQ(r.starts, 6);
    EXPECT_EQ(static_cast<int>(rec.calls.size()), r.batches);
    // The scan, then at most one call per round (none when speculation
    // served a whole round), then the noise probes' one call.
    EXPECT_EQ(rec.calls[0].size(), 256u);
    EXPECT_LE(r.batches, 2 + r.rounds);
    if (!speculate) EXPECT_EQ(r.batches, 2 + r.rounds);
    EXPECT_EQ(rec.calls.back().size(), 4u);
    // The first round is every start's simplex, in one call: 2 new vertices each.
    ASSERT_GE(rec.calls.size(), 2u);
    EXPECT_EQ(rec.calls[1].size(), 12u);
    // Per start, the rounds it took part in: far more than the calls after
    // the scan would allow if each start had its own.
    std::vector<int> per_start(r.starts + 1, 0);
    for (size_t i = 0; i < r.views.size(); ++i) {
      if (r.start_of_view[i] >= 0) ++per_start[r.start_of_view[i]];
    }
    int sum = 0;
    for (int k = 0; k < r.starts; ++k) sum += per_start[k];
    EXPECT_GT(sum, 2 * (r.batches - 1));
  }
}

TEST(SearchStrategy, BasinsAreAtLeastTheSeparationApart) {
  for (double sep : {20.0, 40.0, 60.0}) {
    SCOPED_TRACE(sep);
    Recorder rec{{}, Bumps}, scan{{}, [](Pose p) { return Bumps(p) + 0.01 * std::sin(3 * p.theta); }};
    OptimiserOptions o = BatchShaped();
    o.basin_sep_deg = sep;
    o.scan_width = o.scan_height = 16;  // a lower-resolution scan: each start is evaluated again, first
    const auto r = FindBestView(rec.Evaluator(), o, scan.Evaluator()).value();
    ASSERT_GE(r.starts, 3);
    ASSERT_EQ(scan.calls.size(), 1u);  // the scan alone
    // Each run's first view is its start.
    std::vector<Pose> starts;
    for (int k = 0; k < r.starts; ++k) {
      for (size_t i = 0; i < r.views.size(); ++i) {
        if (r.start_of_view[i] == k) {
          starts.push_back(r.views[i].pose);
          break;
        }
      }
    }
    ASSERT_EQ(static_cast<int>(starts.size()), r.starts);
    for (size_t a = 0; a < starts.size(); ++a) {
      for (size_t b = a + 1; b < starts.size(); ++b) {
        EXPECT_GE(GreatCircleAngle(starts[a], starts[b]), sep * kDeg - 1e-12) << a << " " << b;
      }
    }
    // The scan's values are never the answer.
    int scan_views = 0;
    for (int s : r.start_of_view) scan_views += s == -2;
    EXPECT_EQ(scan_views, 256);
    int best_owner = -99;
    for (size_t i = 0; i < r.views.size(); ++i) {
      if (r.views[i].pose.theta == r.best.pose.theta && r.views[i].pose.phi == r.best.pose.phi &&
          r.views[i].mi.mi_bits == r.best.mi.mi_bits) {
        best_owner = r.start_of_view[i];
        break;
      }
    }
    EXPECT_GE(best_owner, 0);
  }
}

TEST(SearchStrategy, BudgetsAreHonouredExactly) {
  for (int per_start : {3, 4, 10, 25}) {
    for (int polish : {0, 3, 7, 15}) {
      for (bool speculate : {false, true}) {
        SCOPED_TRACE(std::to_string(per_start) + " " + std::to_string(polish) + " " + std::to_string(speculate));
        Recorder rec{{}, Ripples_f};
        OptimiserOptions o = BatchShaped();
        o.evals_per_start = per_start;
        o.polish_evals = polish;
        o.prune_rounds = 0;
        o.tol_deg = 1e-7;  // never met: every budget binds
        o.max_evals = 1000;
        o.speculate = speculate;
        const auto r = FindBestView(rec.Evaluator(), o).value();
        std::vector<int> used(r.starts + 1, 0);
        for (int s : r.start_of_view) {
          if (s >= 0) ++used[s];
        }
        for (int k = 0; k < r.starts; ++k) {
          // A run stops when its next request (one or two points) would not fit.
          EXPECT_LE(used[k], per_start) << k;
          EXPECT_GE(used[k], per_start - 1) << k;
        }
        EXPECT_EQ(used[r.starts], r.polish_evaluations);
        EXPECT_LE(r.polish_evaluations, polish);
        if (polish >= 3) EXPECT_GE(r.polish_evaluations, polish - 1);
        EXPECT_EQ(r.evaluations, static_cast<int>(r.views.size()));
        EXPECT_EQ(r.evaluations - r.scan_evaluations, r.polish_evaluations + [&] {
          int s = 0;
          for (int k = 0; k < r.starts; ++k) s += used[k];
          return s;
        }());
      }
    }
  }
  // And max_evals over all of them.
  for (int max_evals : {5, 17, 40, 77}) {
    SCOPED_TRACE(max_evals);
    Recorder rec{{}, Ripples_f};
    OptimiserOptions o = BatchShaped();
    o.tol_deg = 1e-7;
    o.max_evals = max_evals;
    const auto r = FindBestView(rec.Evaluator(), o).value();
    const int nm = r.evaluations - r.scan_evaluations;
    EXPECT_LE(nm, max_evals);
    EXPECT_GE(nm, max_evals - 2 * r.starts);  // each live run stopped only when its next step did not fit
  }
}

TEST(SearchStrategy, PrunesStartsThatCannotWin) {
  Recorder rec{{}, Bumps};
  OptimiserOptions o = BatchShaped();
  o.tol_deg = 0.01;
  o.prune_rounds = 2;
  o.prune_margin = 0.05;
  const auto r = FindBestView(rec.Evaluator(), o).value();
  EXPECT_GT(r.pruned, 0);
  EXPECT_LT(GreatCircleAngle(r.pose, {-1.9, -0.4}), 1.0 * kDeg);
  o.prune_rounds = 0;
  Recorder rec2{{}, Bumps};
  const auto unpruned = FindBestView(rec2.Evaluator(), o).value();
  EXPECT_EQ(unpruned.pruned, 0);
  EXPECT_LT(r.evaluations, unpruned.evaluations);
}

TEST(SearchStrategy, PlaneViewsJoinTheScan) {
  Recorder rec{{}, Bumps};
  OptimiserOptions o = BatchShaped();
  o.plane_views = 24;
  const auto r = FindBestView(rec.Evaluator(), o).value();
  // Three circles of 24 views, the six axis directions once: 66.
  EXPECT_EQ(r.scan_evaluations, 256 + 66);
  EXPECT_EQ(rec.calls[0].size(), 256u + 66u);
  int on_equator = 0;
  for (size_t i = 256; i < rec.calls[0].size(); ++i) on_equator += rec.calls[0][i].phi == 0.0;
  EXPECT_EQ(on_equator, 24);
}

TEST(SearchStrategy, ValidationNamesTheFieldAndValue) {
  struct Bad {
    std::function<void(OptimiserOptions&)> set;
    std::string field, value;
  };
  const std::vector<Bad> bad = {
      {[](OptimiserOptions& o) { o.scan_width = 64; }, "scan_width", "64x0"},
      {[](OptimiserOptions& o) { o.scan_width = o.scan_height = -2; }, "scan_width", "-2x-2"},
      {[](OptimiserOptions& o) { o.evals_per_start = 2; }, "evals_per_start", "2"},
      {[](OptimiserOptions& o) { o.prune_rounds = -1; }, "prune_rounds", "-1"},
      {[](OptimiserOptions& o) { o.prune_margin = -0.5; }, "prune_margin", "-0.5"},
      {[](OptimiserOptions& o) { o.polish_evals = -3; }, "polish_evals", "-3"},
      {[](OptimiserOptions& o) { o.basin_sep_deg = 200; }, "basin_sep_deg", "200"},
      {[](OptimiserOptions& o) { o.plane_views = 30; }, "plane_views", "30"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.field);
    OptimiserOptions o;
    b.set(o);
    const Status s = ValidateOptimiserOptions(o);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find(b.field), std::string::npos) << s.message();
    EXPECT_NE(s.message().find(b.value), std::string::npos) << s.message();
  }
  // A lower-resolution scan without its evaluator.
  OptimiserOptions o;
  o.scan_width = o.scan_height = 32;
  auto r = FindBestView(Bump({0, 0}), o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("scan evaluator"), std::string::npos) << r.status().message();
  EXPECT_TRUE(FindBestView(Bump({0, 0}), o, Bump({0, 0})).ok());
}

}  // namespace
}  // namespace vopt
