// Internal to the engine: FindBestView's search as a state that advances a
// phase at a time (docs/spec.md §6): the seeds and the scan, the basins,
// lock-step Nelder-Mead rounds over one Run per start, pruning, the polish,
// the result. Between two rounds the state is whole, so a search can stop
// after any round and go on later.
#pragma once

#include <chrono>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "nelder_mead.h"
#include "vopt/engine/optimiser.h"

namespace vopt::engine::internal {

// A point a Nelder-Mead run begins at.
struct Start {
  Vertex v;
  bool evaluate;  // its value is the lower-resolution scan's: evaluated again
};

// One Nelder-Mead run of the search: from a seed, a basin, or the polish.
struct Run {
  Run(Start s, double step, int evaluation_cap, bool is_polish)
      : start(s), simplex(s.v, step, s.evaluate), cap(evaluation_cap), polish(is_polish) {}

  Start start;
  NelderMead simplex;
  int cap = 0;     // evaluation cap (0: none)
  int used = 0;    // evaluations received
  int rounds = 0;  // rounds taken part in
  bool polish = false;   // the final polish (never pruned)
  bool stopped = false;  // stopped: out of evaluations (its cap or the budget)
  bool pruned = false;   // stopped: it could not beat the best
  // With speculate: (pose as requested, its result) of the current
  // reflection's possible follow-ups, evaluated in an earlier batch.
  std::vector<std::pair<Pose, ViewResult>> follow_ups;
};

// The search of one FindBestView call. The evaluators and the options are
// the caller's and must outlive it. Use: Begin, then Round until it returns
// false (or RunRounds), then BeginPolish and its rounds, then Finish.
class SearchState {
 public:
  SearchState(const BatchEvaluator& evaluate, const OptimiserOptions& options, const BatchEvaluator& scan_evaluate);

  // Validates the options, evaluates the seeds and the scan, picks the
  // basins and starts a run from each start: ready for the first round.
  Status Begin();
  // One lock-step round: every live run's requests in one batch at most.
  // False when there was none to take (every run has ended).
  StatusOr<bool> Round();
  // Rounds until every run has ended; the unused follow-ups dropped.
  Status RunRounds();
  // Starts the polish at the best view, when there is one and the budget
  // allows it (false: no polish).
  bool BeginPolish();
  // The answer (with how sure it is, when the options measure it). Ends the
  // search: the state is spent.
  StatusOr<BestViewResult> Finish();

 private:
  // A round's requests: poses in run order, the run of each, and each live
  // run's first index into them.
  struct Batch {
    std::vector<Pose> poses;
    std::vector<int> owners;
    std::vector<size_t> first;
  };

  // The Nelder-Mead budget left: the scan's views never count.
  int Budget() const;
  // The latency budget (pose_budget_ms) is spent.
  bool Spent() const;
  // Ends every live run: the latency budget is spent (budget_limited).
  void StopForTime();
  // One evaluator call, counted, its size checked.
  StatusOr<std::vector<ViewResult>> Call(const BatchEvaluator& evaluator, std::span<const Pose> poses);
  // Records a batch (views and owners) and returns its values to minimise;
  // `comparable` false for a lower-resolution scan, whose values never
  // compete for the answer.
  std::vector<double> Record(const std::vector<ViewResult>& rs, const std::vector<int>& owners, bool comparable);

  Status EvaluateSeeds();
  Status Scan();
  // The scan's views in one batch, or with a latency budget in chunks of
  // kScanChunk until it is spent: the results of the views evaluated.
  StatusOr<std::vector<ViewResult>> EvaluateScan(const std::vector<Pose>& scan);
  // Greedy: the best scan view, then the next best at least the basin
  // separation from every start already taken (seeds included).
  void PickBasins(const std::vector<Pose>& scan, const std::vector<double>& f);
  void StartRuns();

  Batch PlanRound();
  // The round's results in batch order: from the follow-ups where they were
  // evaluated already, the rest (plus the new follow-ups) in one call.
  StatusOr<std::vector<ViewResult>> Gather(const Batch& batch);
  // The follow-ups to evaluate with a round of batch_size requests: only
  // where one could still be afforded after it. (run, pose)
  std::vector<std::pair<size_t, Pose>> Speculate(size_t batch_size) const;
  static bool TakeFollowUp(Run& run, const Pose& p, ViewResult* out_view);
  void DropFollowUps();
  void Feed(const Batch& batch, const std::vector<double>& f);
  // A start behind the best by more than the margin stops.
  void Prune();

  // The best basin alone, when no start could be evaluated at the query's
  // resolution within the budget (a lower-resolution scan, max_evals < 3).
  Status EvaluateFallback();
  bool Converged() const;

  const BatchEvaluator& evaluate_;
  const OptimiserOptions& o_;
  const BatchEvaluator& scan_evaluate_;
  const double sign_;  // values are minimised: -MI when maximising
  const double tol_;   // radians
  const std::optional<std::chrono::steady_clock::time_point> deadline_;

  BestViewResult out_;
  int best_index_ = -1;  // the best comparable view (at the query's resolution)
  double best_f_;
  double lo_f_, hi_f_;       // comparable values seen
  double scan_range_ = 0.0;  // max - min over the scan (0: no scan)
  double step_;              // the starts' initial step, radians
  std::vector<Start> starts_;  // taken, not yet running (StartRuns)
  std::vector<Run> runs_;
};

}  // namespace vopt::engine::internal
