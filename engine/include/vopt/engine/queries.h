// The answers the service and the CLI's local mode both give, written once:
// a best-view search with its optional reference scan and regret, and a map
// of a view set evaluated in batches and ranked. Transport-free: callers pass
// a BatchEvaluator bound to their engine, volume and view configuration.
//
// Thread safety: the functions hold no state; they call `evaluate` from the
// calling thread only. Cancellation is the evaluator's: a batch that returns
// CANCELLED ends the answer with that status.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "vopt/engine/optimiser.h"
#include "vopt/engine/reference.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

struct BestViewAnswer {
  BestViewResult search;
  // Set when a reference scan was asked for: the scan and the regret of the
  // search's answer against it (docs/spec.md §6).
  std::optional<ReferenceResult> reference;
  Regret regret;
  // Set when the reference asked for a setting error (setting_width > 0):
  // filled by the caller that knows the returned pose and can evaluate
  // under SettingReferenceConfig (the scene core), never by AnswerBestView.
  std::optional<SettingError> setting;
};

// Runs FindBestView(evaluate, options) and, when `reference` is given, a
// ReferenceScan under the same evaluator (so the same metric) with its
// objective forced to options.objective. Preconditions: as FindBestView and
// ValidateReferenceOptions.
// scan_evaluate: FindBestView's, for a scan at options.scan_width x
// scan_height (the reference always uses `evaluate`).
StatusOr<BestViewAnswer> AnswerBestView(const BatchEvaluator& evaluate, const OptimiserOptions& options,
                                        const std::optional<ReferenceOptions>& reference = std::nullopt,
                                        const BatchEvaluator& scan_evaluate = nullptr);

// Indices into a list of views; -1 for an empty list.
struct ViewRanking {
  int best = -1;    // first view with the highest MI
  int worst = -1;   // first view with the lowest MI
  int median = -1;  // the middle view when sorted by MI, highest first (stable)
};
ViewRanking RankViews(std::span<const ViewResult> views);

// A map answer: every view of the set, in the set's order, and its ranking.
struct MapAnswer {
  std::vector<ViewResult> views;
  ViewRanking ranking;
};

// Views of a map are evaluated this many at a time: progress is reported and
// cancellation takes effect between batches.
inline constexpr size_t kMapBatchViews = 64;

// Evaluates `poses` in batches of kMapBatchViews; progress(done, total)
// after each batch. Precondition: poses is not empty.
StatusOr<MapAnswer> AnswerMap(const BatchEvaluator& evaluate, std::span<const Pose> poses,
                              const std::function<void(size_t, size_t)>& progress = nullptr);

// The path of the search's winning start, in evaluation order: the views of
// the start that produced the answer, or the answer alone when it came from
// the coarse scan.
std::vector<Pose> SearchPath(const BestViewResult& search);

}  // namespace vopt::engine
