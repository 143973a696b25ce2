#include "search_state.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "answer_confidence.h"
#include "vopt/engine/view_sets.h"

namespace vopt::engine::internal {

SearchState::SearchState(const BatchEvaluator& evaluate, const OptimiserOptions& options,
                         const BatchEvaluator& scan_evaluate)
    : evaluate_(evaluate),
      o_(options),
      scan_evaluate_(scan_evaluate),
      sign_(options.objective == Objective::kMaximize ? -1.0 : 1.0),
      tol_(options.tol_deg * kDeg),
      deadline_(SearchDeadline(options)),
      best_f_(std::numeric_limits<double>::infinity()),
      lo_f_(std::numeric_limits<double>::infinity()),
      hi_f_(-std::numeric_limits<double>::infinity()),
      step_(options.initial_step_deg * kDeg) {}

// Setup: the seeds, the scan and its basins, a run from each start.

Status SearchState::Begin() {
  VOPT_RETURN_IF_ERROR(ValidateOptimiserOptions(o_));
  const bool scan_runs = o_.coarse_views > 0 && o_.starts > 0;
  if (scan_runs && o_.scan_width > 0 && !scan_evaluate_) {
    return InvalidArgument("scan_width x scan_height " + std::to_string(o_.scan_width) + "x" +
                           std::to_string(o_.scan_height) +
                           " needs a scan evaluator at that resolution (none was given)");
  }
  // Starts: the seeds first, then the basins of the scan.
  if (!o_.seeds.empty()) VOPT_RETURN_IF_ERROR(EvaluateSeeds());
  if (scan_runs) VOPT_RETURN_IF_ERROR(Scan());
  if (step_ == 0.0) step_ = 10.0 * kDeg;
  StartRuns();
  return Status::Ok();
}

int SearchState::Budget() const {
  return o_.max_evals - (static_cast<int>(out_.views.size()) - out_.scan_evaluations);
}

bool SearchState::Spent() const { return DeadlinePassed(deadline_); }

void SearchState::StopForTime() {
  for (Run& run : runs_) {
    if (run.simplex.done()) continue;
    run.simplex.Stop();
    run.stopped = true;
    out_.budget_limited = true;
  }
}

StatusOr<std::vector<ViewResult>> SearchState::Call(const BatchEvaluator& evaluator, std::span<const Pose> poses) {
  VOPT_ASSIGN_OR_RETURN(auto rs, evaluator(poses));
  ++out_.batches;
  if (rs.size() != poses.size()) {
    return Internal("evaluator returned " + std::to_string(rs.size()) + " views for " +
                    std::to_string(poses.size()) + " poses");
  }
  return rs;
}

std::vector<double> SearchState::Record(const std::vector<ViewResult>& rs, const std::vector<int>& owners,
                                        bool comparable) {
  std::vector<double> f;
  for (size_t i = 0; i < rs.size(); ++i) {
    out_.views.push_back(rs[i]);
    out_.start_of_view.push_back(owners[i]);
    const double fi = sign_ * rs[i].mi.mi_bits;
    f.push_back(fi);
    if (!comparable) continue;
    lo_f_ = std::min(lo_f_, fi);
    hi_f_ = std::max(hi_f_, fi);
    if (best_index_ < 0 || fi < best_f_) {
      best_index_ = static_cast<int>(out_.views.size()) - 1;
      best_f_ = fi;
    }
  }
  return f;
}

Status SearchState::EvaluateSeeds() {
  std::vector<Pose> seeds(o_.seeds.begin(), o_.seeds.begin() + std::min<size_t>(o_.seeds.size(), Budget()));
  VOPT_ASSIGN_OR_RETURN(auto rs, Call(evaluate_, seeds));
  const auto f = Record(rs, std::vector<int>(seeds.size(), -1), true);
  for (size_t i = 0; i < seeds.size(); ++i) starts_.push_back({{seeds[i], f[i]}, false});
  return Status::Ok();
}

Status SearchState::Scan() {
  const bool low_res = o_.scan_width > 0;
  const int n = o_.coarse_views;  // in full, whatever the budget
  auto scan = FibonacciViews(n);
  for (const Pose& p : PlaneViews(o_.plane_views)) scan.push_back(p);
  VOPT_ASSIGN_OR_RETURN(auto rs, EvaluateScan(scan));
  scan.resize(rs.size());
  const auto f = Record(rs, std::vector<int>(scan.size(), low_res ? -2 : -1), !low_res);
  out_.scan_evaluations = static_cast<int>(scan.size());
  scan_range_ = *std::max_element(f.begin(), f.end()) - *std::min_element(f.begin(), f.end());
  const double spacing = std::sqrt(4.0 * std::numbers::pi / n);
  if (step_ == 0.0) step_ = 0.5 * spacing;
  PickBasins(scan, f);
  return Status::Ok();
}

StatusOr<std::vector<ViewResult>> SearchState::EvaluateScan(const std::vector<Pose>& scan) {
  const BatchEvaluator& evaluator = o_.scan_width > 0 ? scan_evaluate_ : evaluate_;
  if (!deadline_) return Call(evaluator, scan);
  std::vector<ViewResult> rs;
  for (size_t i = 0; i < scan.size(); i += kScanChunk) {
    if (i > 0 && Spent()) {
      out_.budget_limited = true;
      break;
    }
    const size_t n = std::min<size_t>(kScanChunk, scan.size() - i);
    VOPT_ASSIGN_OR_RETURN(auto chunk, Call(evaluator, std::span<const Pose>(scan).subspan(i, n)));
    rs.insert(rs.end(), chunk.begin(), chunk.end());
  }
  return rs;
}

void SearchState::PickBasins(const std::vector<Pose>& scan, const std::vector<double>& f) {
  const bool low_res = o_.scan_width > 0;
  std::vector<int> order(scan.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
  const double sep = BasinSeparation(o_);
  int taken = 0;
  for (int idx : order) {
    if (taken == o_.starts) break;
    bool near = false;
    for (const auto& s : starts_) near = near || GreatCircleAngle(s.v.p, scan[idx]) < sep;
    if (near) continue;
    starts_.push_back({{scan[idx], f[idx]}, low_res});
    ++taken;
  }
}

void SearchState::StartRuns() {
  for (const Start& s : starts_) runs_.emplace_back(s, step_, o_.evals_per_start, /*is_polish=*/false);
  starts_.clear();
  out_.starts = static_cast<int>(runs_.size());
}

// Lock-step: each round takes every live run's requests together. With
// speculate, a request may already have been evaluated as a follow-up in an
// earlier batch; a round whose requests all were needs no batch. The rounds,
// their order and the budget are the same either way.

StatusOr<bool> SearchState::Round() {
  if (Spent()) StopForTime();
  const Batch batch = PlanRound();
  if (batch.poses.empty()) return false;
  ++out_.rounds;
  VOPT_ASSIGN_OR_RETURN(auto rs, Gather(batch));
  Feed(batch, Record(rs, batch.owners, true));
  Prune();
  return true;
}

Status SearchState::RunRounds() {
  for (;;) {
    VOPT_ASSIGN_OR_RETURN(const bool more, Round());
    if (!more) break;
  }
  DropFollowUps();
  return Status::Ok();
}

SearchState::Batch SearchState::PlanRound() {
  Batch batch;
  batch.first.assign(runs_.size(), 0);
  for (size_t r = 0; r < runs_.size(); ++r) {
    Run& run = runs_[r];
    if (run.simplex.done()) continue;
    const int k = static_cast<int>(run.simplex.requests().size());
    if (static_cast<int>(batch.poses.size()) + k > Budget() || (run.cap > 0 && run.used + k > run.cap)) {
      run.simplex.Stop();  // out of evaluations
      run.stopped = true;
      continue;
    }
    batch.first[r] = batch.poses.size();
    for (const Pose& p : run.simplex.requests()) {
      batch.poses.push_back(p);
      batch.owners.push_back(static_cast<int>(r));
    }
  }
  return batch;
}

StatusOr<std::vector<ViewResult>> SearchState::Gather(const Batch& batch) {
  std::vector<ViewResult> rs(batch.poses.size());
  std::vector<size_t> missing;
  for (size_t i = 0; i < batch.poses.size(); ++i) {
    if (!TakeFollowUp(runs_[batch.owners[i]], batch.poses[i], &rs[i])) missing.push_back(i);
  }
  if (missing.empty()) return rs;
  std::vector<Pose> poses;
  for (size_t i : missing) poses.push_back(batch.poses[i]);
  // Every request of this round is served or in `poses`: the follow-ups of
  // earlier reflections are moot now.
  DropFollowUps();
  const auto extra = Speculate(batch.poses.size());
  for (const auto& e : extra) poses.push_back(e.second);
  VOPT_ASSIGN_OR_RETURN(auto got, Call(evaluate_, poses));
  for (size_t k = 0; k < missing.size(); ++k) rs[missing[k]] = got[k];
  for (size_t k = 0; k < extra.size(); ++k) {
    runs_[extra[k].first].follow_ups.emplace_back(extra[k].second, got[missing.size() + k]);
  }
  return rs;
}

std::vector<std::pair<size_t, Pose>> SearchState::Speculate(size_t batch_size) const {
  std::vector<std::pair<size_t, Pose>> extra;
  if (!o_.speculate || Budget() <= static_cast<int>(batch_size)) return extra;
  for (size_t r = 0; r < runs_.size(); ++r) {
    if (runs_[r].simplex.done()) continue;
    for (const Pose& p : runs_[r].simplex.FollowUps()) extra.emplace_back(r, p);
  }
  return extra;
}

bool SearchState::TakeFollowUp(Run& run, const Pose& p, ViewResult* out_view) {
  auto& cache = run.follow_ups;
  for (size_t i = 0; i < cache.size(); ++i) {
    if (cache[i].first.theta == p.theta && cache[i].first.phi == p.phi) {
      *out_view = cache[i].second;
      cache.erase(cache.begin() + static_cast<long>(i));
      return true;
    }
  }
  return false;
}

void SearchState::DropFollowUps() {
  for (Run& run : runs_) {
    out_.speculative_unused += static_cast<int>(run.follow_ups.size());
    run.follow_ups.clear();
  }
}

void SearchState::Feed(const Batch& batch, const std::vector<double>& f) {
  for (size_t r = 0; r < runs_.size(); ++r) {
    Run& run = runs_[r];
    if (run.simplex.done()) continue;
    const size_t k = run.simplex.requests().size();
    const auto from = f.begin() + static_cast<long>(batch.first[r]);
    run.simplex.Receive(std::vector<double>(from, from + static_cast<long>(k)), tol_);
    run.used += static_cast<int>(k);
    ++run.rounds;
  }
}

void SearchState::Prune() {
  if (o_.prune_rounds <= 0) return;
  const double range = scan_range_ > 0.0 ? scan_range_ : hi_f_ - lo_f_;
  for (Run& run : runs_) {
    if (run.polish || run.simplex.done() || run.rounds < o_.prune_rounds) continue;
    if (run.simplex.best().f > best_f_ + o_.prune_margin * range) {
      run.simplex.Stop();
      run.pruned = true;
    }
  }
}

// The polish and the answer.

bool SearchState::BeginPolish() {
  // A fresh simplex, a quarter of the starts' step, at the best view; its
  // start was evaluated already.
  if (o_.polish_evals < 3 || best_index_ < 0 || Budget() < 2) return false;
  if (Spent()) {
    out_.budget_limited = true;
    return false;
  }
  const ViewResult b = out_.views[best_index_];
  runs_.emplace_back(Start{Vertex{b.pose, best_f_}, false}, 0.25 * step_, o_.polish_evals, /*is_polish=*/true);
  return true;
}

Status SearchState::EvaluateFallback() {
  const Pose p = runs_.front().start.v.p;
  VOPT_ASSIGN_OR_RETURN(auto rs, Call(evaluate_, std::span(&p, 1)));
  Record(rs, {-1}, true);
  return Status::Ok();
}

bool SearchState::Converged() const {
  const int owner = out_.start_of_view[best_index_];
  if (owner >= 0) return runs_[owner].simplex.converged();
  // The best is a start point: converged if the run that began there did.
  bool converged = false;
  for (const Run& run : runs_) {
    if (!run.polish && GreatCircleAngle(run.start.v.p, out_.best.pose) < 1e-12) converged = run.simplex.converged();
  }
  return converged;
}

StatusOr<BestViewResult> SearchState::Finish() {
  if (best_index_ < 0 && !runs_.empty()) VOPT_RETURN_IF_ERROR(EvaluateFallback());
  if (best_index_ < 0) return Internal("best-view search evaluated no view at the query's resolution");
  for (const Run& run : runs_) {
    out_.pruned += run.pruned ? 1 : 0;
    if (run.polish) out_.polish_evaluations = run.used;
  }
  out_.evaluations = static_cast<int>(out_.views.size());
  out_.best = out_.views[best_index_];
  out_.pose = CanonicalPose(out_.best.pose);
  out_.converged = Converged();
  out_.top_views = DistinctBestViews(out_, o_);
  if (o_.measure_confidence) VOPT_RETURN_IF_ERROR(MeasureConfidence(evaluate_, o_, &out_));
  return std::move(out_);
}

}  // namespace vopt::engine::internal
