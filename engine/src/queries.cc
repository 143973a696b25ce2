#include "vopt/engine/queries.h"

#include <algorithm>
#include <numeric>

namespace vopt::engine {

StatusOr<BestViewAnswer> AnswerBestView(const BatchEvaluator& evaluate, const OptimiserOptions& options,
                                        const std::optional<ReferenceOptions>& reference,
                                        const BatchEvaluator& scan_evaluate) {
  std::optional<ReferenceOptions> ro = reference;
  if (ro) {
    ro->objective = options.objective;
    VOPT_RETURN_IF_ERROR(ValidateReferenceOptions(*ro).WithContext("reference"));
  }
  BestViewAnswer answer;
  VOPT_ASSIGN_OR_RETURN(answer.search, FindBestView(evaluate, options, scan_evaluate));
  if (ro) {
    auto scan = ReferenceScan(evaluate, *ro);
    if (!scan.ok()) return scan.status().WithContext("reference scan");
    answer.reference = std::move(scan).value();
    answer.regret = ComputeRegret(*answer.reference, answer.search.pose, answer.search.best.mi.mi_bits,
                                  options.objective);
  }
  return answer;
}

ViewRanking RankViews(std::span<const ViewResult> views) {
  ViewRanking r;
  if (views.empty()) return r;
  r.best = r.worst = 0;
  for (size_t i = 1; i < views.size(); ++i) {
    const double mi = views[i].mi.mi_bits;
    if (mi > views[r.best].mi.mi_bits) r.best = static_cast<int>(i);
    if (mi < views[r.worst].mi.mi_bits) r.worst = static_cast<int>(i);
  }
  std::vector<int> order(views.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return views[a].mi.mi_bits > views[b].mi.mi_bits; });
  r.median = order[order.size() / 2];
  return r;
}

StatusOr<MapAnswer> AnswerMap(const BatchEvaluator& evaluate, std::span<const Pose> poses,
                              const std::function<void(size_t, size_t)>& progress) {
  if (poses.empty()) return InvalidArgument("map view set is empty");
  MapAnswer answer;
  answer.views.reserve(poses.size());
  for (size_t i = 0; i < poses.size(); i += kMapBatchViews) {
    const size_t n = std::min(kMapBatchViews, poses.size() - i);
    VOPT_ASSIGN_OR_RETURN(auto views, evaluate(poses.subspan(i, n)));
    if (views.size() != n) {
      return Internal("map batch returned " + std::to_string(views.size()) + " views for " + std::to_string(n) +
                      " poses");
    }
    for (auto& v : views) answer.views.push_back(std::move(v));
    if (progress) progress(i + n, poses.size());
  }
  answer.ranking = RankViews(answer.views);
  return answer;
}

std::vector<Pose> SearchPath(const BestViewResult& search) {
  std::vector<Pose> path;
  int winner = -1;
  for (size_t i = 0; i < search.views.size() && i < search.start_of_view.size(); ++i) {
    if (search.views[i].pose.theta == search.best.pose.theta && search.views[i].pose.phi == search.best.pose.phi) {
      winner = search.start_of_view[i];
      break;
    }
  }
  if (winner >= 0) {
    for (size_t i = 0; i < search.views.size() && i < search.start_of_view.size(); ++i) {
      if (search.start_of_view[i] == winner) path.push_back(search.views[i].pose);
    }
  } else {
    path.push_back(search.best.pose);
  }
  return path;
}

}  // namespace vopt::engine
