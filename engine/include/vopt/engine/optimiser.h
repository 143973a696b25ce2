// docs/spec.md §6: Nelder-Mead over the unconstrained (theta, phi) plane, from one or
// more starts, with every step's candidates evaluated in one batch.
#pragma once

#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

struct OptimiserOptions {
  Objective objective = Objective::kMaximize;
  // Starts from the best views of a coarse Fibonacci scan (0 views: no scan).
  // One start is the "balanced" preset, the default since the accuracy study
  // (docs/accuracy) found it better than three on both time and regret.
  int coarse_views = 32;
  int starts = 1;
  // Extra starts: a given pose and/or the previous best pose (warm start).
  std::vector<Pose> seeds;
  // The Nelder-Mead budget: evaluations after the coarse scan (the seeds,
  // every start's simplex and steps), summed over all starts. The scan's
  // coarse_views evaluations are always made in full and never count here;
  // 68 + the default 32-view scan = the 100 evaluations of the accuracy study.
  int max_evals = 68;
  double tol_deg = 0.5;         // simplex span, great-circle
  double initial_step_deg = 0;  // 0: half the coarse scan's spacing (or 10 deg without a scan)
  // Evaluate a reflection's possible follow-ups (expansion, both
  // contractions) in the reflection's batch: fewer, wider batches, the same
  // search. The result is identical either way (the follow-ups never used are
  // not counted, recorded or budgeted); worth it where a batch of four views
  // costs little more than one (a GPU), not on the CPU.
  bool speculate = false;
};

// Evaluates a batch of poses; results in order.
using BatchEvaluator = std::function<StatusOr<std::vector<ViewResult>>(std::span<const Pose>)>;

// Per-query changes to a scene's (or the CLI's) optimiser options: each set
// field replaces that field of the base, every unset one keeps the base's.
// Seeds are not here: a query passes its own.
struct OptimiserOverrides {
  std::optional<Objective> objective;
  std::optional<int> coarse_views, starts, max_evals;
  std::optional<double> tol_deg, initial_step_deg;
  std::optional<bool> speculate;

  bool empty() const;
};

// base with every field set in overrides replaced (no validation).
OptimiserOptions ApplyOverrides(OptimiserOptions base, const OptimiserOverrides& overrides);

struct BestViewResult {
  Pose pose;                    // canonical
  ViewResult best;              // the best evaluated view
  int evaluations = 0;          // all of them: scan_evaluations + the Nelder-Mead budget's
  int scan_evaluations = 0;     // the coarse scan's (coarse_views, or 0 without a scan)
  int speculative_unused = 0;   // extra evaluations of speculate = true never used
  int batches = 0;              // evaluator calls
  int starts = 0;               // Nelder-Mead runs
  bool converged = false;       // the best view's run met tol
  std::vector<ViewResult> views;  // every evaluation, in order
  std::vector<int> start_of_view;  // per view: -1 scan, else the start it belongs to
};

// Preconditions: max_evals >= 1, tol_deg > 0, starts >= 0, coarse_views >= 0,
// and at least one start (a seed or coarse_views >= 1 with starts >= 1).
// The scan runs when coarse_views >= 1 and starts >= 1, always in full;
// then the seeds, starts and steps share max_evals (seeds beyond it are
// dropped; a run stops when its next step would exceed it).
Status ValidateOptimiserOptions(const OptimiserOptions& options);

StatusOr<BestViewResult> FindBestView(const BatchEvaluator& evaluate,
                                      const OptimiserOptions& options);

}  // namespace vopt::engine
