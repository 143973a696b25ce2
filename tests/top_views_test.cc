// docs/spec.md §6 "Best-N views": top and min_separation_deg choose the
// answer and then each run's best view far enough from every view taken,
// on an analytic landscape of known peaks and on hand-made results.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "optimiser_test_util.h"

namespace vopt::optimiser_testing {
namespace {

// Four peaks of heights 1, 0.9, 0.8, 0.7, each more than 60 degrees from the others.
const std::array<Pose, 4> kPeaks = {Pose{0.3, 0.2}, Pose{2.2, 0.5}, Pose{-1.8, -0.1}, Pose{-0.3, -1.1}};

double FourPeaks(Pose p) {
  double f = 0.0;
  for (size_t i = 0; i < kPeaks.size(); ++i) {
    const double a = GreatCircleAngle(p, kPeaks[i]);
    f = std::max(f, (1.0 - 0.1 * static_cast<double>(i)) * std::exp(-6.0 * a * a));
  }
  return f;
}

TEST(TopViews, FourDistinctPeaksBestFirstAndFarApart) {
  for (size_t i = 0; i < kPeaks.size(); ++i) {
    for (size_t j = i + 1; j < kPeaks.size(); ++j) ASSERT_GT(GreatCircleAngle(kPeaks[i], kPeaks[j]) / kDeg, 60.0);
  }
  Recorder rec;
  rec.f = FourPeaks;
  OptimiserOptions o;
  o.top = 4;
  o.min_separation_deg = 30;
  const auto r = FindBestView(rec.Evaluator(), o).value();
  ASSERT_EQ(r.top_views.size(), 4u);
  EXPECT_EQ(r.top_views[0].pose.theta, r.best.pose.theta);
  EXPECT_EQ(r.top_views[0].pose.phi, r.best.pose.phi);
  for (size_t i = 0; i < r.top_views.size(); ++i) {
    // Each one on its own peak, in the peaks' order (the lower peaks' runs
    // are pruned after 3 rounds, a few degrees short of the top).
    EXPECT_LT(GreatCircleAngle(r.top_views[i].pose, kPeaks[i]) / kDeg, 8.0) << i;
    if (i > 0) EXPECT_LE(r.top_views[i].mi.mi_bits, r.top_views[i - 1].mi.mi_bits) << i;
    for (size_t j = 0; j < i; ++j) {
      EXPECT_GE(GreatCircleAngle(r.top_views[i].pose, r.top_views[j].pose) / kDeg, 30.0) << i << " " << j;
    }
  }
  // The same search without top: the same views, the answer alone.
  OptimiserOptions one = o;
  one.top = 1;
  Recorder again;
  again.f = FourPeaks;
  const auto s = FindBestView(again.Evaluator(), one).value();
  EXPECT_EQ(s.views.size(), r.views.size()) << "top evaluated views";
  ASSERT_EQ(s.top_views.size(), 1u);
  EXPECT_EQ(s.top_views[0].mi.mi_bits, s.best.mi.mi_bits);
  // A separation no two peaks meet: the answer alone.
  OptimiserOptions far = o;
  far.min_separation_deg = 179;
  Recorder third;
  third.f = FourPeaks;
  EXPECT_EQ(FindBestView(third.Evaluator(), far).value().top_views.size(), 1u);
}

ViewResult At(double theta, double mi) {
  ViewResult v;
  v.pose = {theta, 0.0};
  v.mi.mi_bits = mi;
  return v;
}

// Views 10 degrees apart along the equator, their runs and MIs by hand.
TEST(TopViews, RunsBestsInTheObjectivesOrderTiesToTheLowerRun) {
  BestViewResult r;
  const double d = kDeg;
  r.views = {At(0, 5.0), At(40 * d, 3.0), At(45 * d, 4.0), At(90 * d, 4.0), At(100 * d, 1.0), At(-60 * d, 0.5)};
  r.start_of_view = {-1, 0, 0, 1, 2, -1};  // the scan's best (the answer), runs 0..2, a scan view
  r.best = r.views[0];
  OptimiserOptions o;
  o.top = 10;
  o.min_separation_deg = 30;
  auto top = DistinctBestViews(r, o);
  // Run 0's best is 45 deg (4.0), run 1's 90 deg (4.0, a tie: run 0 first),
  // run 2's 100 deg is within 30 deg of 90; the scan view is no candidate.
  ASSERT_EQ(top.size(), 3u);
  EXPECT_EQ(top[0].mi.mi_bits, 5.0);
  EXPECT_NEAR(top[1].pose.theta, 45 * d, 1e-12);
  EXPECT_NEAR(top[2].pose.theta, 90 * d, 1e-12);
  o.top = 2;
  EXPECT_EQ(DistinctBestViews(r, o).size(), 2u);
  // Minimising: each run's lowest view, the lowest first after the answer.
  o.top = 10;
  o.objective = Objective::kMinimize;
  r.best = r.views[5];
  top = DistinctBestViews(r, o);
  // Run 1's (90 deg) is within 30 deg of run 2's (100 deg).
  ASSERT_EQ(top.size(), 3u);
  EXPECT_EQ(top[0].mi.mi_bits, 0.5);
  EXPECT_EQ(top[1].mi.mi_bits, 1.0);  // run 2
  EXPECT_EQ(top[2].mi.mi_bits, 3.0);  // run 0's lowest, 40 deg
}

}  // namespace
}  // namespace vopt::optimiser_testing
