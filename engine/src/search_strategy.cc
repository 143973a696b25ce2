// docs/spec.md §6's best-view search, shaped around batches: the seeds (one
// batch), a Fibonacci scan (one batch, optionally at a lower resolution),
// distinct basins picked from it by angular separation, lock-step
// Nelder-Mead from every start (each round evaluates every live start's
// requests in one evaluator call), starts that cannot beat the best pruned,
// and a final polish from the best view found.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "answer_confidence.h"
#include "nelder_mead.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/view_sets.h"

namespace vopt::engine {

using internal::kDeg;
using internal::NelderMead;
using internal::Vertex;


StatusOr<BestViewResult> FindBestView(const BatchEvaluator& evaluate, const OptimiserOptions& o,
                                      const BatchEvaluator& scan_evaluate) {
  VOPT_RETURN_IF_ERROR(ValidateOptimiserOptions(o));
  const bool scan_runs = o.coarse_views > 0 && o.starts > 0;
  const bool low_res_scan = scan_runs && o.scan_width > 0;
  if (low_res_scan && !scan_evaluate) {
    return InvalidArgument("scan_width x scan_height " + std::to_string(o.scan_width) + "x" +
                           std::to_string(o.scan_height) +
                           " needs a scan evaluator at that resolution (none was given)");
  }
  const double sign = o.objective == Objective::kMaximize ? -1.0 : 1.0;
  BestViewResult out;
  int best_index = -1;  // the best comparable view (at the query's resolution)
  double best_f = std::numeric_limits<double>::infinity();
  double lo_f = std::numeric_limits<double>::infinity(), hi_f = -lo_f;  // comparable values seen
  // Records a batch; `comparable` false for a lower-resolution scan, whose
  // values never compete for the answer.
  auto record = [&](const std::vector<ViewResult>& rs, const std::vector<int>& owners, bool comparable) {
    std::vector<double> f;
    for (size_t i = 0; i < rs.size(); ++i) {
      out.views.push_back(rs[i]);
      out.start_of_view.push_back(owners[i]);
      const double fi = sign * rs[i].mi.mi_bits;
      f.push_back(fi);
      if (!comparable) continue;
      lo_f = std::min(lo_f, fi);
      hi_f = std::max(hi_f, fi);
      if (best_index < 0 || fi < best_f) {
        best_index = static_cast<int>(out.views.size()) - 1;
        best_f = fi;
      }
    }
    return f;
  };
  auto call = [&](const BatchEvaluator& ev, std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    VOPT_ASSIGN_OR_RETURN(auto rs, ev(poses));
    ++out.batches;
    if (rs.size() != poses.size()) {
      return Internal("evaluator returned " + std::to_string(rs.size()) + " views for " +
                      std::to_string(poses.size()) + " poses");
    }
    return rs;
  };
  // The Nelder-Mead budget left: the scan's views never count.
  auto budget = [&]() { return o.max_evals - (static_cast<int>(out.views.size()) - out.scan_evaluations); };

  // Starts: the seeds first, then the basins of the scan.
  struct Start {
    Vertex v;
    bool evaluate;  // its value is the lower-resolution scan's: evaluated again
  };
  std::vector<Start> start_points;
  double step = o.initial_step_deg * kDeg;
  if (!o.seeds.empty()) {
    std::vector<Pose> seeds(o.seeds.begin(), o.seeds.begin() + std::min<size_t>(o.seeds.size(), budget()));
    VOPT_ASSIGN_OR_RETURN(auto rs, call(evaluate, seeds));
    const auto f = record(rs, std::vector<int>(seeds.size(), -1), true);
    for (size_t i = 0; i < seeds.size(); ++i) start_points.push_back({{seeds[i], f[i]}, false});
  }
  double scan_range = 0.0;
  if (scan_runs) {
    const int n = o.coarse_views;  // in full, whatever the budget
    auto scan = FibonacciViews(n);
    for (const Pose& p : PlaneViews(o.plane_views)) scan.push_back(p);
    VOPT_ASSIGN_OR_RETURN(auto rs, call(low_res_scan ? scan_evaluate : evaluate, scan));
    const auto f = record(rs, std::vector<int>(scan.size(), low_res_scan ? -2 : -1), !low_res_scan);
    out.scan_evaluations = static_cast<int>(scan.size());
    scan_range = *std::max_element(f.begin(), f.end()) - *std::min_element(f.begin(), f.end());
    std::vector<int> order(scan.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
    const double spacing = std::sqrt(4.0 * std::numbers::pi / n);
    if (step == 0.0) step = 0.5 * spacing;
    const double sep = internal::BasinSeparation(o);
    // Greedy: the best view, then the next best at least sep from every
    // start already taken (seeds included).
    int taken = 0;
    for (int idx : order) {
      if (taken == o.starts) break;
      bool near = false;
      for (const auto& s : start_points) near = near || GreatCircleAngle(s.v.p, scan[idx]) < sep;
      if (near) continue;
      start_points.push_back({{scan[idx], f[idx]}, low_res_scan});
      ++taken;
    }
  }
  if (step == 0.0) step = 10.0 * kDeg;

  std::vector<NelderMead> runs;
  std::vector<int> cap, used, rounds;  // per run: evaluation cap (0: none), evaluations, rounds
  for (const auto& s : start_points) {
    runs.emplace_back(s.v, step, s.evaluate);
    cap.push_back(o.evals_per_start);
    used.push_back(0);
    rounds.push_back(0);
  }
  out.starts = static_cast<int>(runs.size());
  const double tol = o.tol_deg * kDeg;
  // Lock-step: each round takes every live run's requests together. With
  // speculate, a request may already have been evaluated as a follow-up in
  // an earlier batch; a round whose requests all were needs no batch. The
  // rounds, their order and the budget are the same either way.
  // Per run: (pose as requested, its result) for the current reflection.
  std::vector<std::vector<std::pair<Pose, ViewResult>>> follow_ups(runs.size());
  auto take_follow_up = [&](size_t r, const Pose& p, ViewResult* out_view) {
    auto& cache = follow_ups[r];
    for (size_t i = 0; i < cache.size(); ++i) {
      if (cache[i].first.theta == p.theta && cache[i].first.phi == p.phi) {
        *out_view = cache[i].second;
        cache.erase(cache.begin() + static_cast<long>(i));
        return true;
      }
    }
    return false;
  };
  auto drop_follow_ups = [&]() {
    for (auto& cache : follow_ups) {
      out.speculative_unused += static_cast<int>(cache.size());
      cache.clear();
    }
  };
  // Runs every live run to its end; `prunable` runs may be stopped by the
  // pruning rule.
  auto lock_step = [&](size_t prunable) -> Status {
    while (true) {
      std::vector<Pose> batch;
      std::vector<int> owners;
      std::vector<size_t> first(runs.size(), 0);
      for (size_t r = 0; r < runs.size(); ++r) {
        if (runs[r].done()) continue;
        const int k = static_cast<int>(runs[r].requests().size());
        if (static_cast<int>(batch.size()) + k > budget() || (cap[r] > 0 && used[r] + k > cap[r])) {
          runs[r].Stop();  // out of evaluations
          continue;
        }
        first[r] = batch.size();
        for (const Pose& p : runs[r].requests()) {
          batch.push_back(p);
          owners.push_back(static_cast<int>(r));
        }
      }
      if (batch.empty()) return Status::Ok();
      ++out.rounds;
      // Results in batch order: from the follow-ups where they were evaluated
      // already, the rest (plus the new follow-ups) in one evaluator call.
      std::vector<ViewResult> rs(batch.size());
      std::vector<size_t> missing;
      for (size_t i = 0; i < batch.size(); ++i) {
        if (!take_follow_up(owners[i], batch[i], &rs[i])) missing.push_back(i);
      }
      if (!missing.empty()) {
        std::vector<Pose> poses;
        for (size_t i : missing) poses.push_back(batch[i]);
        std::vector<std::pair<size_t, Pose>> extra;  // (run, pose)
        // Every request of this round is served or in `poses`: the
        // follow-ups of earlier reflections are moot now.
        drop_follow_ups();
        // Follow-ups only where one could still be afforded after this round.
        if (o.speculate && budget() > static_cast<int>(batch.size())) {
          for (size_t r = 0; r < runs.size(); ++r) {
            if (runs[r].done()) continue;
            for (const Pose& p : runs[r].FollowUps()) extra.emplace_back(r, p);
          }
          for (const auto& e : extra) poses.push_back(e.second);
        }
        VOPT_ASSIGN_OR_RETURN(auto got, call(evaluate, poses));
        for (size_t k = 0; k < missing.size(); ++k) rs[missing[k]] = got[k];
        for (size_t k = 0; k < extra.size(); ++k) {
          follow_ups[extra[k].first].emplace_back(extra[k].second, got[missing.size() + k]);
        }
      }
      const auto f = record(rs, owners, true);
      for (size_t r = 0; r < runs.size(); ++r) {
        if (runs[r].done()) continue;
        const size_t k = runs[r].requests().size();
        runs[r].Receive(std::vector<double>(f.begin() + first[r], f.begin() + first[r] + k), tol);
        used[r] += static_cast<int>(k);
        ++rounds[r];
      }
      // Pruning: a start behind the best by more than the margin stops.
      if (o.prune_rounds > 0) {
        const double range = scan_range > 0.0 ? scan_range : hi_f - lo_f;
        for (size_t r = 0; r < prunable; ++r) {
          if (runs[r].done() || rounds[r] < o.prune_rounds) continue;
          if (runs[r].best().f > best_f + o.prune_margin * range) {
            runs[r].Stop();
            ++out.pruned;
          }
        }
      }
    }
  };
  VOPT_RETURN_IF_ERROR(lock_step(runs.size()));
  drop_follow_ups();

  // Polish: a fresh simplex, a quarter of the starts' step, at the best view.
  if (o.polish_evals >= 3 && best_index >= 0 && budget() >= 2) {
    const ViewResult b = out.views[best_index];
    runs.emplace_back(Vertex{b.pose, best_f}, 0.25 * step);
    cap.push_back(o.polish_evals);
    used.push_back(0);  // its start was evaluated already
    rounds.push_back(0);
    follow_ups.resize(runs.size());
    const size_t before = out.views.size();
    VOPT_RETURN_IF_ERROR(lock_step(0));
    drop_follow_ups();
    out.polish_evaluations = static_cast<int>(out.views.size() - before);
  }
  if (best_index < 0 && !start_points.empty()) {
    // No start could be evaluated at the query's resolution within the
    // budget (a lower-resolution scan, max_evals < 3): the best basin alone.
    const Pose p = start_points.front().v.p;
    VOPT_ASSIGN_OR_RETURN(auto rs, call(evaluate, std::span(&p, 1)));
    record(rs, {-1}, true);
  }
  if (best_index < 0) return Internal("best-view search evaluated no view at the query's resolution");
  out.evaluations = static_cast<int>(out.views.size());
  out.best = out.views[best_index];
  out.pose = CanonicalPose(out.best.pose);
  const int owner = out.start_of_view[best_index];
  if (owner >= 0) {
    out.converged = runs[owner].converged();
  } else {
    // The best is a start point: converged if the run that began there did.
    for (size_t r = 0; r < start_points.size(); ++r) {
      if (GreatCircleAngle(start_points[r].v.p, out.best.pose) < 1e-12) out.converged = runs[r].converged();
    }
  }
  if (o.measure_confidence) VOPT_RETURN_IF_ERROR(internal::MeasureConfidence(evaluate, o, &out));
  return out;
}

}  // namespace vopt::engine
