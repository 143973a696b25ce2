// Best-N (docs/spec.md §6 "Best-N views"): the search's distinct best views,
// chosen among the views it made.
#include <algorithm>
#include <numbers>

#include "vopt/engine/optimiser.h"

namespace vopt::engine {

std::vector<ViewResult> DistinctBestViews(const BestViewResult& r, const OptimiserOptions& options) {
  const double sign = options.objective == Objective::kMaximize ? 1.0 : -1.0;
  // Each run's best view (the first of equals), by index into r.views.
  std::vector<int> best_of_run;
  for (size_t i = 0; i < r.views.size() && i < r.start_of_view.size(); ++i) {
    const int run = r.start_of_view[i];
    if (run < 0) continue;
    if (static_cast<size_t>(run) >= best_of_run.size()) best_of_run.resize(run + 1, -1);
    int& b = best_of_run[run];
    if (b < 0 || sign * r.views[i].mi.mi_bits > sign * r.views[b].mi.mi_bits) b = static_cast<int>(i);
  }
  std::vector<int> runs;
  for (size_t run = 0; run < best_of_run.size(); ++run) {
    if (best_of_run[run] >= 0) runs.push_back(static_cast<int>(run));
  }
  std::stable_sort(runs.begin(), runs.end(), [&](int a, int b) {
    return sign * r.views[best_of_run[a]].mi.mi_bits > sign * r.views[best_of_run[b]].mi.mi_bits;
  });
  const double min_angle = options.min_separation_deg * std::numbers::pi / 180.0;
  std::vector<ViewResult> top = {r.best};
  for (int run : runs) {
    if (static_cast<int>(top.size()) >= options.top) break;
    const ViewResult& v = r.views[best_of_run[run]];
    const bool far = std::all_of(top.begin(), top.end(), [&](const ViewResult& t) {
      return GreatCircleAngle(t.pose, v.pose) >= min_angle;
    });
    if (far) top.push_back(v);
  }
  return top;
}

}  // namespace vopt::engine
