// docs/spec.md §6's best-view search, shaped around batches: the seeds (one
// batch), a Fibonacci scan (one batch, optionally at a lower resolution),
// distinct basins picked from it by angular separation, lock-step
// Nelder-Mead from every start (each round evaluates every live start's
// requests in one evaluator call), starts that cannot beat the best pruned,
// and a final polish from the best view found. The phases are
// internal::SearchState's (search_state.h).
#include "search_state.h"
#include "vopt/engine/optimiser.h"

namespace vopt::engine {

StatusOr<BestViewResult> FindBestView(const BatchEvaluator& evaluate, const OptimiserOptions& o,
                                      const BatchEvaluator& scan_evaluate) {
  internal::SearchState search(evaluate, o, scan_evaluate);
  VOPT_RETURN_IF_ERROR(search.Begin());
  VOPT_RETURN_IF_ERROR(search.RunRounds());
  if (search.BeginPolish()) VOPT_RETURN_IF_ERROR(search.RunRounds());
  return search.Finish();
}

}  // namespace vopt::engine
