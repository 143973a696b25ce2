// docs/spec.md §6: Nelder-Mead over the unconstrained (theta, phi) plane, from one or
// more starts, with every step's candidates evaluated in one batch.
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

struct OptimiserOptions {
  Objective objective = Objective::kMaximize;
  // What the search climbs (docs/spec.md §5 "Other metrics"): the layer that
  // evaluates copies it into MetricOptions::view_metric (WithMetric).
  ViewMetric metric = ViewMetric::kDataColourMi;
  // The scan: coarse_views Fibonacci views (0: no scan) in one batch, at
  // scan_width x scan_height (0 x 0: the query's image; a lower resolution
  // needs FindBestView's scan_evaluate, and its values only pick the basins:
  // each start is evaluated again at the query's resolution).
  // The defaults (issue 12's CPU study, docs/accuracy): F(128) plus 96 views
  // per coordinate circle, 6 basins of at most 25 evaluations, pruned after
  // 3 rounds, a polish of 20, tol 0.25 deg: 170 Nelder-Mead evaluations.
  int coarse_views = 128;
  int scan_width = 0, scan_height = 0;
  // Views along the volume's three coordinate great circles added to the
  // scan (plane_views per circle, the shared axis views once; 0: none; the
  // scan must run). Rays parallel to a voxel plane make thin ridges of high
  // MI there that a Fibonacci scan steps over (docs/accuracy).
  int plane_views = 96;
  // Basins: the best scan view, then the next best at least basin_sep_deg
  // (great-circle; 0: 1.5 scan spacings) from every start already taken,
  // seeds included, until `starts` are taken.
  int starts = 6;
  double basin_sep_deg = 0;
  // Extra starts: a given pose and/or the previous best pose (warm start).
  std::vector<Pose> seeds;
  // The Nelder-Mead budget: evaluations after the scan (the seeds, every
  // start's simplex and steps, the re-evaluated starts of a lower-resolution
  // scan, and the polish), summed over all starts. The scan's coarse_views
  // evaluations are always made in full and never count here.
  int max_evals = 170;
  // Per start: at most this many evaluations (its simplex included; 0: only
  // max_evals binds). A start stops when its next round would exceed it.
  int evals_per_start = 25;
  // Pruning: after prune_rounds rounds (0: never), a start whose best is
  // worse than the best view so far by more than prune_margin times the
  // scan's range (max - min over the scan) stops.
  int prune_rounds = 3;
  double prune_margin = 0.05;
  // Polish: once every start has stopped, one more Nelder-Mead run from the
  // best view found, initial step a quarter of the starts', with at most
  // polish_evals evaluations (0: none; within max_evals).
  int polish_evals = 20;
  double tol_deg = 0.25;        // simplex span, great-circle
  double initial_step_deg = 0;  // 0: half the coarse scan's spacing (or 10 deg without a scan)
  // Evaluate a reflection's possible follow-ups (expansion, both
  // contractions) in the reflection's batch: fewer, wider batches, the same
  // search. The result is identical either way (the follow-ups never used are
  // not counted, recorded or budgeted); worth it where a batch of four views
  // costs little more than one (a GPU), not on the CPU.
  bool speculate = false;
  // A latency budget (0: none): once this many milliseconds have passed
  // since the search began, it stops at the next batch boundary and answers
  // its best view so far (BestViewResult::budget_limited; docs/spec.md §6
  // "Budget"): the scan in chunks of kScanChunk views, then each finished
  // round can only improve the answer. A search whose budget is never spent
  // is the search without one, view for view.
  double pose_budget_ms = 0;
  // Best-N (BestViewResult::top_views): the answer and then, best first,
  // each run's best view at least min_separation_deg (great-circle) from
  // every view taken, until `top` are taken (fewer when the runs' ends are
  // closer). Chooses among views the search made; evaluates none.
  int top = 1;
  double min_separation_deg = 30;
  // The instant the budget ends, when a caller already started the clock
  // (steering's sub-searches share their query's). Not a user's option:
  // FindBestView takes it over pose_budget_ms when set.
  std::optional<std::chrono::steady_clock::time_point> deadline;
  // After the search, say how sure its answer is (BestViewResult's
  // noise_bits, one more batch, and margin_bits; docs/spec.md §6). Not a
  // user's option (not on the wire or in OverridesOf): the engine's own
  // local searches (steering's climbs, the reference's refinement), whose
  // results are not answers, turn it off.
  bool measure_confidence = true;
};

// With a budget, the scan is evaluated in chunks of this many views (in
// order: the Fibonacci views, then the plane views), the budget checked
// between two.
inline constexpr int kScanChunk = 64;

// The deadline of a search with these options starting now: options.deadline
// when set, else now + pose_budget_ms when that is > 0, else none.
std::optional<std::chrono::steady_clock::time_point> SearchDeadline(const OptimiserOptions& options);

// The latency budget ending at `deadline` is spent (false without one).
bool DeadlinePassed(const std::optional<std::chrono::steady_clock::time_point>& deadline);

// The view configuration a search under `options` evaluates with: `view`
// with options.metric as its view_metric.
ViewConfig WithMetric(ViewConfig view, const OptimiserOptions& options);

// Evaluates a batch of poses; results in order.
using BatchEvaluator = std::function<StatusOr<std::vector<ViewResult>>(std::span<const Pose>)>;

// Per-query changes to a scene's (or the CLI's) optimiser options: each set
// field replaces that field of the base, every unset one keeps the base's.
// Seeds are not here: a query passes its own.
struct OptimiserOverrides {
  std::optional<Objective> objective;
  std::optional<ViewMetric> metric;
  std::optional<int> coarse_views, starts, max_evals;
  std::optional<double> tol_deg, initial_step_deg;
  std::optional<int> scan_width, scan_height, plane_views, evals_per_start, prune_rounds, polish_evals;
  std::optional<double> basin_sep_deg, prune_margin;
  std::optional<bool> speculate;
  std::optional<double> pose_budget_ms;
  std::optional<int> top;
  std::optional<double> min_separation_deg;

  bool empty() const;
};

// base with every field set in overrides replaced (no validation).
OptimiserOptions ApplyOverrides(OptimiserOptions base, const OptimiserOverrides& overrides);
// The options as run for a query image of width x height: a scan whose
// image is at least that large on both sides runs at the query's own
// (scan_width = scan_height = 0), so one scan size serves every image size.
OptimiserOptions ForImage(OptimiserOptions o, int width, int height);

// Every field of o set (seeds are not in overrides).
OptimiserOverrides OverridesOf(const OptimiserOptions& o);

struct BestViewResult {
  Pose pose;                    // canonical
  ViewResult best;              // the best evaluated view (at the query's resolution)
  int evaluations = 0;          // all of them: scan_evaluations + the Nelder-Mead budget's
  int scan_evaluations = 0;     // the scan's (coarse_views + the plane views, or 0 without a scan)
  int speculative_unused = 0;   // extra evaluations of speculate = true never used
  int batches = 0;              // evaluator calls (scan_evaluate's included): launches
  int rounds = 0;               // lock-step rounds (each one batch at most)
  int starts = 0;               // Nelder-Mead runs from seeds and basins (the polish not counted)
  int pruned = 0;               // starts stopped because they could not beat the best
  int polish_evaluations = 0;   // the polish run's
  bool converged = false;       // the best view's run met tol
  // pose_budget_ms ran out before the search's end: the scan, a round or
  // the polish was not made (the answer is the best view so far).
  bool budget_limited = false;
  // How sure the answer is (docs/spec.md §6): the largest MI change under
  // noise_evaluations moves of 0.1 degree (one batch after the search,
  // counted in `batches` but not in `views` or `evaluations`, never the
  // answer), and the answer's lead over the
  // best view evaluated at least a basin separation away (unset: none was).
  double noise_bits = 0.0;
  int noise_evaluations = 0;
  std::optional<double> margin_bits;
  std::vector<ViewResult> views;  // every evaluation, in order
  // Per view: -1 seed or scan at the query's resolution, -2 scan at
  // scan_width x scan_height (never the answer), else the run it belongs to
  // (the polish is run `starts`).
  std::vector<int> start_of_view;
  // The search's best distinct views (options.top, min_separation_deg;
  // DistinctBestViews): best first, the first the answer's `best`.
  std::vector<ViewResult> top_views;
};

// The answer's view, then the best view of each run (start_of_view >= 0)
// at least options.min_separation_deg from every view taken, in the
// objective's order (ties: the lower run), until options.top are taken.
std::vector<ViewResult> DistinctBestViews(const BestViewResult& r, const OptimiserOptions& options);

// Every field in its row's domain (optimiser_table.h; docs/interface.md),
// scan_width and scan_height both 0 or both set, finite seeds, and at least
// one start (a seed, or coarse_views >= 1 with starts >= 1). Messages name
// the field and its value.
// The scan runs when coarse_views >= 1 and starts >= 1, always in full;
// then the seeds, starts and steps share max_evals (seeds beyond it are
// dropped; a run stops when its next step would exceed it).
Status ValidateOptimiserOptions(const OptimiserOptions& options);

// scan_evaluate evaluates the scan at scan_width x scan_height; required
// when those are set (a scan at the query's resolution uses `evaluate`).
// ScanConfig gives the configuration it evaluates under.
StatusOr<BestViewResult> FindBestView(const BatchEvaluator& evaluate, const OptimiserOptions& options,
                                      const BatchEvaluator& scan_evaluate = nullptr);

// The configuration of FindBestView's scan: `query` at options.scan_width x
// scan_height, or `query` itself when those are 0 (the scan then runs
// through `evaluate`).
ViewConfig ScanConfig(const ViewConfig& query, const OptimiserOptions& options);

}  // namespace vopt::engine
