#include "vopt/engine/optimiser.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include "vopt/engine/view_sets.h"

namespace vopt::engine {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct Vertex {
  Pose p;
  double f;  // minimised: -metric when maximising
};

Pose Add(Pose a, Pose b, double s) { return {a.theta + s * (b.theta - a.theta), a.phi + s * (b.phi - a.phi)}; }

// One Nelder-Mead run (Lagarias et al. coefficients 1, 2, 1/2, 1/2) as a
// state machine: it asks for points, the driver evaluates every run's
// requests in one batch and hands the values back.
class NelderMead {
 public:
  enum class Phase { kInit, kReflect, kExpand, kContractOut, kContractIn, kShrink, kDone };

  NelderMead(Vertex start, double step) {
    v_[0] = start;
    const double c = std::max(std::cos(start.p.phi), 0.2);  // keep theta steps sane near poles
    pending_ = {Pose{start.p.theta + step / c, start.p.phi}, Pose{start.p.theta, start.p.phi + step}};
    phase_ = Phase::kInit;
  }

  bool done() const { return phase_ == Phase::kDone; }
  // A reflection's possible follow-ups, computed exactly as Receive will
  // request them (the same expressions, so the same bits).
  std::vector<Pose> FollowUps() const {
    if (phase_ != Phase::kReflect) return {};
    return {Add(centroid_, v_[2].p, -2.0), Add(centroid_, pending_[0], 0.5), Add(centroid_, v_[2].p, 0.5)};
  }
  const std::vector<Pose>& requests() const { return pending_; }
  const Vertex& best() const { return v_[0]; }
  bool converged() const { return converged_; }

  void Stop() { phase_ = Phase::kDone; }

  void Receive(const std::vector<double>& f, double tol) {
    switch (phase_) {
      case Phase::kInit:
        v_[1] = {pending_[0], f[0]};
        v_[2] = {pending_[1], f[1]};
        NextIteration(tol);
        return;
      case Phase::kReflect: {
        const double fr = f[0];
        xr_ = {pending_[0], fr};
        if (fr < v_[0].f) {
          Request(Phase::kExpand, {Add(centroid_, v_[2].p, -2.0)});
        } else if (fr < v_[1].f) {
          Accept(xr_, tol);
        } else if (fr < v_[2].f) {
          Request(Phase::kContractOut, {Add(centroid_, xr_.p, 0.5)});  // xr_.p is pending_[0]
        } else {
          Request(Phase::kContractIn, {Add(centroid_, v_[2].p, 0.5)});
        }
        return;
      }
      case Phase::kExpand:
        Accept(f[0] < xr_.f ? Vertex{pending_[0], f[0]} : xr_, tol);
        return;
      case Phase::kContractOut:
        if (f[0] <= xr_.f) {
          Accept({pending_[0], f[0]}, tol);
        } else {
          RequestShrink();
        }
        return;
      case Phase::kContractIn:
        if (f[0] < v_[2].f) {
          Accept({pending_[0], f[0]}, tol);
        } else {
          RequestShrink();
        }
        return;
      case Phase::kShrink:
        v_[1] = {pending_[0], f[0]};
        v_[2] = {pending_[1], f[1]};
        NextIteration(tol);
        return;
      case Phase::kDone:
        return;
    }
  }

 private:
  void Request(Phase phase, std::vector<Pose> poses) {
    phase_ = phase;
    pending_ = std::move(poses);
  }
  void RequestShrink() { Request(Phase::kShrink, {Add(v_[0].p, v_[1].p, 0.5), Add(v_[0].p, v_[2].p, 0.5)}); }
  void Accept(Vertex x, double tol) {
    v_[2] = x;
    NextIteration(tol);
  }
  void NextIteration(double tol) {
    std::sort(v_.begin(), v_.end(), [](const Vertex& a, const Vertex& b) { return a.f < b.f; });
    double span = 0.0;
    for (int a = 0; a < 3; ++a) {
      for (int b = a + 1; b < 3; ++b) span = std::max(span, GreatCircleAngle(v_[a].p, v_[b].p));
    }
    if (span < tol) {
      converged_ = true;
      phase_ = Phase::kDone;
      pending_.clear();
      return;
    }
    centroid_ = Add(v_[0].p, v_[1].p, 0.5);
    Request(Phase::kReflect, {Add(centroid_, v_[2].p, -1.0)});
  }

  std::array<Vertex, 3> v_{};
  Vertex xr_{};
  Pose centroid_{};
  std::vector<Pose> pending_;
  Phase phase_ = Phase::kDone;
  bool converged_ = false;
};

}  // namespace

bool OptimiserOverrides::empty() const {
  return !objective && !coarse_views && !starts && !max_evals && !tol_deg && !initial_step_deg && !speculate;
}

OptimiserOptions ApplyOverrides(OptimiserOptions base, const OptimiserOverrides& v) {
  if (v.objective) base.objective = *v.objective;
  if (v.coarse_views) base.coarse_views = *v.coarse_views;
  if (v.starts) base.starts = *v.starts;
  if (v.max_evals) base.max_evals = *v.max_evals;
  if (v.tol_deg) base.tol_deg = *v.tol_deg;
  if (v.initial_step_deg) base.initial_step_deg = *v.initial_step_deg;
  if (v.speculate) base.speculate = *v.speculate;
  return base;
}

Status ValidateOptimiserOptions(const OptimiserOptions& o) {
  if (o.max_evals < 1) {
    return InvalidArgument("max_evals " + std::to_string(o.max_evals) +
                           " invalid: must be >= 1 (the Nelder-Mead budget; the coarse scan is not counted)");
  }
  if (!(o.tol_deg > 0.0 && o.tol_deg <= 180.0)) {
    return InvalidArgument("tol " + std::to_string(o.tol_deg) + " invalid: must be in (0, 180] degrees");
  }
  if (o.starts < 0) return InvalidArgument("starts " + std::to_string(o.starts) + " invalid: must be >= 0");
  if (o.coarse_views < 0 || o.coarse_views > 1000000) {
    return InvalidArgument("coarse views " + std::to_string(o.coarse_views) + " invalid: must be in [0, 1000000]");
  }
  if (!(o.initial_step_deg >= 0.0 && o.initial_step_deg <= 90.0)) {
    return InvalidArgument("initial step " + std::to_string(o.initial_step_deg) + " invalid: must be in [0, 90] degrees");
  }
  for (const Pose& s : o.seeds) {
    if (!std::isfinite(s.theta) || !std::isfinite(s.phi)) {
      return InvalidArgument("start pose " + std::to_string(s.theta) + "," + std::to_string(s.phi) + " invalid: must be finite");
    }
  }
  if (o.seeds.empty() && (o.coarse_views == 0 || o.starts == 0)) {
    return InvalidArgument("optimiser has no start: give a start pose or a coarse scan with starts >= 1");
  }
  return Status::Ok();
}

StatusOr<BestViewResult> FindBestView(const BatchEvaluator& evaluate, const OptimiserOptions& o) {
  VOPT_RETURN_IF_ERROR(ValidateOptimiserOptions(o));
  const double sign = o.objective == Objective::kMaximize ? -1.0 : 1.0;
  BestViewResult out;
  int best_index = -1;
  auto record = [&](const std::vector<ViewResult>& rs, const std::vector<int>& owners) {
    std::vector<double> f;
    for (size_t i = 0; i < rs.size(); ++i) {
      out.views.push_back(rs[i]);
      out.start_of_view.push_back(owners[i]);
      const double fi = sign * rs[i].mi.mi_bits;
      f.push_back(fi);
      if (best_index < 0 || fi < sign * out.views[best_index].mi.mi_bits) {
        best_index = static_cast<int>(out.views.size()) - 1;
      }
    }
    return f;
  };
  // The Nelder-Mead budget left: the scan's views never count.
  auto budget = [&]() { return o.max_evals - (static_cast<int>(out.views.size()) - out.scan_evaluations); };

  // Starts: the seeds first, then the best views of the coarse scan.
  std::vector<Vertex> start_points;
  double step = o.initial_step_deg * kDeg;
  if (!o.seeds.empty()) {
    std::vector<Pose> seeds(o.seeds.begin(), o.seeds.begin() + std::min<size_t>(o.seeds.size(), budget()));
    VOPT_ASSIGN_OR_RETURN(auto rs, evaluate(seeds));
    ++out.batches;
    const auto f = record(rs, std::vector<int>(seeds.size(), -1));
    for (size_t i = 0; i < seeds.size(); ++i) start_points.push_back({seeds[i], f[i]});
  }
  if (o.coarse_views > 0 && o.starts > 0) {
    const int n = o.coarse_views;  // in full, whatever the budget
    const auto scan = FibonacciViews(n);
    VOPT_ASSIGN_OR_RETURN(auto rs, evaluate(scan));
    ++out.batches;
    const auto f = record(rs, std::vector<int>(scan.size(), -1));
    out.scan_evaluations = static_cast<int>(scan.size());
    std::vector<int> order(scan.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
    const double spacing = std::sqrt(4.0 * std::numbers::pi / n);
    if (step == 0.0) step = 0.5 * spacing;
    // The best few, skipping neighbours of a start already taken.
    int taken = 0;
    for (int idx : order) {
      if (taken == o.starts) break;
      bool near = false;
      for (const auto& s : start_points) near = near || GreatCircleAngle(s.p, scan[idx]) < 1.5 * spacing;
      if (near) continue;
      start_points.push_back({scan[idx], f[idx]});
      ++taken;
    }
  }
  if (step == 0.0) step = 10.0 * kDeg;

  std::vector<NelderMead> runs;
  for (const auto& s : start_points) runs.emplace_back(s, step);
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
  while (true) {
    std::vector<Pose> batch;
    std::vector<int> owners;
    std::vector<size_t> first(runs.size(), 0);
    for (size_t r = 0; r < runs.size(); ++r) {
      if (runs[r].done()) continue;
      const auto& req = runs[r].requests();
      if (static_cast<int>(batch.size() + req.size()) > budget()) {
        runs[r].Stop();  // out of evaluations
        continue;
      }
      first[r] = batch.size();
      for (const Pose& p : req) {
        batch.push_back(p);
        owners.push_back(static_cast<int>(r));
      }
    }
    if (batch.empty()) break;
    // Results in batch order: from the follow-ups where they were evaluated
    // already, the rest (plus the new follow-ups) in one evaluator call.
    std::vector<ViewResult> rs(batch.size());
    std::vector<size_t> missing;
    for (size_t i = 0; i < batch.size(); ++i) {
      if (!take_follow_up(owners[i], batch[i], &rs[i])) missing.push_back(i);
    }
    if (!missing.empty()) {
      std::vector<Pose> call;
      for (size_t i : missing) call.push_back(batch[i]);
      std::vector<std::pair<size_t, Pose>> extra;  // (run, pose)
      // Every request of this round is served or in `call`: the follow-ups
      // of earlier reflections are moot now.
      for (auto& cache : follow_ups) {
        out.speculative_unused += static_cast<int>(cache.size());
        cache.clear();
      }
      // Follow-ups only where one could still be afforded after this round.
      if (o.speculate && budget() > static_cast<int>(batch.size())) {
        for (size_t r = 0; r < runs.size(); ++r) {
          if (runs[r].done()) continue;
          for (const Pose& p : runs[r].FollowUps()) extra.emplace_back(r, p);
        }
        for (const auto& e : extra) call.push_back(e.second);
      }
      VOPT_ASSIGN_OR_RETURN(auto got, evaluate(call));
      ++out.batches;
      for (size_t k = 0; k < missing.size(); ++k) rs[missing[k]] = got[k];
      for (size_t k = 0; k < extra.size(); ++k) {
        follow_ups[extra[k].first].emplace_back(extra[k].second, got[missing.size() + k]);
      }
    }
    const auto f = record(rs, owners);
    for (size_t r = 0; r < runs.size(); ++r) {
      if (runs[r].done()) continue;
      const size_t k = runs[r].requests().size();
      runs[r].Receive(std::vector<double>(f.begin() + first[r], f.begin() + first[r] + k), tol);
    }
  }
  out.evaluations = static_cast<int>(out.views.size());
  for (const auto& cache : follow_ups) out.speculative_unused += static_cast<int>(cache.size());
  out.best = out.views[best_index];
  out.pose = CanonicalPose(out.best.pose);
  const int owner = out.start_of_view[best_index];
  if (owner >= 0) {
    out.converged = runs[owner].converged();
  } else {
    // The best is a start point: converged if the run that began there did.
    for (size_t r = 0; r < runs.size(); ++r) {
      if (GreatCircleAngle(start_points[r].p, out.best.pose) < 1e-12) out.converged = runs[r].converged();
    }
  }
  return out;
}

}  // namespace vopt::engine
