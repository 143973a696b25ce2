// docs/spec.md §6 "How sure an answer is": noise_bits from one batch of
// 0.1-degree moves of the answer, margin_bits from the views evaluated a
// basin separation away, on analytic landscapes where both are known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "optimiser_test_util.h"

namespace vopt::optimiser_testing {
namespace {

// Two bumps: the higher at (0.8, 0.4), a second of height 0.7 at (-2, -0.7).
double TwoBumps(Pose p) {
  const double a = GreatCircleAngle(p, {0.8, 0.4}), b = GreatCircleAngle(p, {-2.0, -0.7});
  return std::max(std::exp(-4.0 * a * a), 0.7 * std::exp(-4.0 * b * b));
}

TEST(AnswerConfidence, NoiseIsTheLargestChangeUnderTheProbesAndTheyAreTheLastBatch) {
  Recorder rec;
  rec.f = TwoBumps;
  OptimiserOptions o;  // the default search, on the landscape
  const auto r = FindBestView(rec.Evaluator(), o).value();
  ASSERT_FALSE(rec.calls.empty());
  const auto& probes = rec.calls.back();
  ASSERT_EQ(probes.size(), 4u);
  EXPECT_EQ(r.noise_evaluations, 4);
  EXPECT_EQ(r.batches, static_cast<int>(rec.calls.size()));
  double noise = 0.0;
  for (const Pose& p : probes) {
    EXPECT_NEAR(GreatCircleAngle(p, r.pose) / kDeg, 0.1, 1e-9);
    noise = std::max(noise, std::abs(TwoBumps(p) - r.best.mi.mi_bits));
  }
  EXPECT_EQ(r.noise_bits, noise);
  EXPECT_GT(r.noise_bits, 0.0);
  // The probes span two directions: yaw's and pitch's, both ways.
  EXPECT_NEAR(GreatCircleAngle(probes[0], probes[1]) / kDeg, 0.2, 1e-6);
  EXPECT_NEAR(GreatCircleAngle(probes[2], probes[3]) / kDeg, 0.2, 1e-6);
  EXPECT_NEAR(GreatCircleAngle(probes[0], probes[2]) / kDeg, 0.1 * std::sqrt(2.0), 1e-6);
  // The probes are never the answer nor among the views.
  EXPECT_EQ(static_cast<int>(r.views.size()), r.evaluations);
}

TEST(AnswerConfidence, MarginIsTheLeadOverTheBestOtherBasin) {
  Recorder rec;
  rec.f = TwoBumps;
  OptimiserOptions o;
  const auto r = FindBestView(rec.Evaluator(), o).value();
  ASSERT_TRUE(r.margin_bits.has_value());
  // The answer is the top (1) and the second bump's is 0.7, where a start
  // is taken but pruned before the top: the lead is a little over 0.3.
  EXPECT_GT(r.best.mi.mi_bits, 0.9999);
  EXPECT_GE(*r.margin_bits, 0.3 - 1e-4);
  EXPECT_LE(*r.margin_bits, 0.4);
  const double sep = 1.5 * std::sqrt(4.0 * kPi / o.coarse_views);
  double best_other = -1.0;
  for (const ViewResult& v : r.views) {
    if (GreatCircleAngle(v.pose, r.pose) >= sep) best_other = std::max(best_other, v.mi.mi_bits);
  }
  EXPECT_EQ(*r.margin_bits, r.best.mi.mi_bits - best_other);
  EXPECT_GT(best_other, 0.6);  // a start went up the second bump
}

TEST(AnswerConfidence, MarginWhenMinimisingAndWithoutOtherViews) {
  Recorder rec;
  rec.f = [](Pose p) { return -TwoBumps(p); };
  OptimiserOptions o;
  o.objective = Objective::kMinimize;
  const auto r = FindBestView(rec.Evaluator(), o).value();
  ASSERT_TRUE(r.margin_bits.has_value());
  EXPECT_GT(*r.margin_bits, 0.0);  // the lead is positive in the objective's sense
  // A lone seed and no scan: nothing was evaluated elsewhere.
  OptimiserOptions lone;
  lone.coarse_views = 0;
  lone.seeds = {{0.8, 0.4}};
  lone.max_evals = 1;
  const auto l = FindBestView(Bump({0.8, 0.4}), lone).value();
  EXPECT_FALSE(l.margin_bits.has_value());
  EXPECT_GT(l.noise_bits, 0.0);
  EXPECT_NEAR(l.noise_bits, 1.0 - std::cos(0.1 * kDeg), 1e-12);  // cos of the 0.1-degree move
}

}  // namespace
}  // namespace vopt::optimiser_testing
