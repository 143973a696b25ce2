// The latency budget (pose_budget_ms, docs/spec.md §6 "Budget"): an anytime
// search that answers its best view so far once the budget is spent, from
// the scan's first chunk on; a budget never spent changes nothing. Checked
// with an evaluator slowed per batch; the assertions are on which batches
// ran, not on how long they took (timings are tests/bench's).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "optimiser_test_util.h"
#include "status_matchers.h"
#include "vopt/core/steering.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt {
namespace {

using namespace engine;
using namespace optimiser_testing;
using Clock = std::chrono::steady_clock;

// Ripples_f, each batch taking `delay`; records when each batch began.
struct SlowLandscape {
  std::chrono::milliseconds delay;
  std::vector<Clock::time_point> began;
  std::vector<size_t> sizes;
  BatchEvaluator Evaluator() {
    return [this](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
      began.push_back(Clock::now());
      sizes.push_back(poses.size());
      std::this_thread::sleep_for(delay);
      return LandscapeViews(poses, Ripples_f);
    };
  }
};

OptimiserOptions Defaults() { return OptimiserOptions{}; }

TEST(SearchBudget, ABudgetNeverSpentIsTheSearchWithoutOne) {
  int calls = 0, views = 0;
  const auto plain = FindBestView(Ripples(&calls, &views), Defaults()).value();
  OptimiserOptions o = Defaults();
  o.pose_budget_ms = kMaxPoseBudgetMs;
  const auto timed = FindBestView(Ripples(&calls, &views), o).value();
  EXPECT_FALSE(timed.budget_limited);
  EXPECT_FALSE(plain.budget_limited);
  ASSERT_EQ(timed.views.size(), plain.views.size());
  for (size_t i = 0; i < plain.views.size(); ++i) {
    EXPECT_EQ(timed.views[i].pose.theta, plain.views[i].pose.theta) << i;
    EXPECT_EQ(timed.views[i].pose.phi, plain.views[i].pose.phi) << i;
  }
  EXPECT_EQ(timed.pose.theta, plain.pose.theta);
  EXPECT_EQ(timed.pose.phi, plain.pose.phi);
  EXPECT_EQ(timed.evaluations, plain.evaluations);
  EXPECT_EQ(timed.noise_bits, plain.noise_bits);
  // The scan ran in chunks: more batches, the same views.
  const int chunks = (plain.scan_evaluations + kScanChunk - 1) / kScanChunk;
  EXPECT_EQ(timed.batches, plain.batches + chunks - 1);
}

// A budget spent during the scan: the scan stops at a chunk's end, no round
// and no polish run, and the answer is the best view of the chunks made.
TEST(SearchBudget, SpentInTheScanAnswersTheScansBestSoFar) {
  SlowLandscape slow{std::chrono::milliseconds(30)};
  OptimiserOptions o = Defaults();
  o.pose_budget_ms = 1;
  const auto r = FindBestView(slow.Evaluator(), o).value();
  EXPECT_TRUE(r.budget_limited);
  EXPECT_EQ(r.scan_evaluations, kScanChunk);
  EXPECT_EQ(r.rounds, 0);
  EXPECT_EQ(r.polish_evaluations, 0);
  double best = -1e300;
  for (int i = 0; i < kScanChunk; ++i) best = std::max(best, r.views[i].mi.mi_bits);
  EXPECT_EQ(r.best.mi.mi_bits, best);
  // The scan's first chunk, then only the confidence batch (docs/spec.md §6).
  ASSERT_EQ(slow.sizes.size(), 2u);
  EXPECT_EQ(slow.sizes[0], static_cast<size_t>(kScanChunk));
  EXPECT_EQ(static_cast<int>(slow.sizes[1]), r.noise_evaluations);
}

// A budget spent in the rounds: no batch of the search begins after the
// budget was spent (the one running then finishes: budget + one round),
// and every round made can only have improved on the scan.
TEST(SearchBudget, SpentInTheRoundsStopsAtTheNextRound) {
  SlowLandscape slow{std::chrono::milliseconds(20)};
  OptimiserOptions o = Defaults();
  o.plane_views = 0;
  o.coarse_views = 64;  // one chunk
  o.pose_budget_ms = 200;
  const auto t0 = Clock::now();
  const auto r = FindBestView(slow.Evaluator(), o).value();
  const auto deadline = t0 + std::chrono::milliseconds(200);
  EXPECT_TRUE(r.budget_limited);
  EXPECT_GT(r.rounds, 0);
  int plain_calls = 0, plain_views = 0;
  OptimiserOptions unlimited = o;
  unlimited.pose_budget_ms = 0;
  const auto full = FindBestView(Ripples(&plain_calls, &plain_views), unlimited).value();
  EXPECT_LT(r.rounds, full.rounds);
  EXPECT_LT(r.evaluations, full.evaluations);
  // Batches: the scan, the rounds, then the confidence batch.
  ASSERT_GE(slow.began.size(), 3u);
  for (size_t i = 0; i + 1 < slow.began.size() - 1; ++i) {
    EXPECT_LT(slow.began[i], deadline) << "batch " << i << " of " << slow.began.size();
  }
  double scan_best = -1e300;
  for (int i = 0; i < r.scan_evaluations; ++i) scan_best = std::max(scan_best, r.views[i].mi.mi_bits);
  EXPECT_GE(r.best.mi.mi_bits, scan_best);
}

TEST(SearchBudget, ABadBudgetIsRefusedNamingIt) {
  OptimiserOptions o = Defaults();
  for (double bad : {-1.0, kMaxPoseBudgetMs * 2, std::nan("")}) {
    o.pose_budget_ms = bad;
    const Status s = ValidateOptimiserOptions(o);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("pose_budget_ms"), std::string::npos) << s.message();
  }
  OptimiserOverrides v;
  ASSERT_OK(ParseOptimiserText("pose_budget_ms=250", &v, "search"));
  EXPECT_EQ(v.pose_budget_ms, 250.0);
}

// The steering pose shares one budget over its steps: once spent, each
// later step makes its least, and the answer says so.
TEST(SearchBudget, TheSteeringPoseSharesTheBudget) {
  SlowLandscape slow{std::chrono::milliseconds(10)};
  OptimiserOptions o = Defaults();
  const Pose previous{0.7, 0.3};
  core::SteeringOptions st;
  const auto full = core::SteerBestView(slow.Evaluator(), o, previous, true, st).value();
  EXPECT_FALSE(full.budget_limited);
  const size_t full_batches = slow.sizes.size();
  slow.sizes.clear();
  slow.began.clear();
  o.pose_budget_ms = 1;
  const auto cut = core::SteerBestView(slow.Evaluator(), o, previous, true, st).value();
  EXPECT_TRUE(cut.budget_limited);
  EXPECT_LT(cut.evaluations, full.evaluations / 2);
  EXPECT_LT(slow.sizes.size(), full_batches);
  EXPECT_TRUE(cut.move.warm);
}

// The global search has half the budget, so the steps after it keep time:
// none of its batches but its first chunk and its confidence batch begins
// after half the budget, and the previous basin's refinement and the
// climbs make rounds after it.
TEST(SearchBudget, TheSteeringStepsAfterTheGlobalSearchKeepTheirShare) {
  SlowLandscape slow{std::chrono::milliseconds(10)};
  OptimiserOptions o = Defaults();
  o.pose_budget_ms = 600;  // the global search alone takes more than half of it (about 40 batches)
  const Pose previous{0.7, 0.3};
  core::SteeringOptions st;
  const Clock::time_point t0 = Clock::now();
  const auto cut = core::SteerBestView(slow.Evaluator(), o, previous, true, st).value();
  EXPECT_TRUE(cut.budget_limited);
  ASSERT_TRUE(cut.global.search.budget_limited) << "the global search ran to its end within half the budget";
  const size_t global_batches = static_cast<size_t>(cut.global.search.batches);
  ASSERT_GE(global_batches, 3u);
  ASSERT_GT(slow.began.size(), global_batches);
  // Its last search batch (the one before its confidence batch) began within its share.
  EXPECT_LT(slow.began[global_batches - 2] - t0, std::chrono::milliseconds(300));
  // After it: the previous pose, the basin's start, the scores and the
  // climb's start at least, and rounds of the refinement and the climbs.
  EXPECT_GE(slow.began.size() - global_batches, 6u);
  EXPECT_GT(cut.evaluations - cut.global.search.evaluations, 40);
}

}  // namespace
}  // namespace vopt
