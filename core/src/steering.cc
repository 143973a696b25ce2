#include "vopt/core/steering.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <span>

namespace vopt::core {

using engine::Pose;
using engine::Status;
using engine::StatusOr;
using engine::ViewResult;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
// The local refinement's budget and first step.
constexpr int kLocalEvals = 40;
constexpr double kLocalStepDeg = 10.0;
// How far the previous pose's basin is looked for among the global search's views.
constexpr double kNeighbourDeg = 45.0;
// Candidates scored robustly: the basin's, the global search's (distinct basins).
constexpr int kBasinCandidates = 4;
constexpr int kGlobalCandidates = 8;
constexpr int kScanCandidates = 48;
// The winner's climb of the robust score: its budget (points, each with its
// stencil) and first step.
constexpr int kPolishEvals = 16;
constexpr double kPolishStepDeg = 6.0;

std::array<double, 3> Direction(Pose p) {
  return {std::cos(p.phi) * std::sin(p.theta), std::sin(p.phi), std::cos(p.phi) * std::cos(p.theta)};
}

Pose FromDirection(const std::array<double, 3>& d) {
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return engine::CanonicalPose({std::atan2(d[0], d[2]), std::asin(std::clamp(d[1] / n, -1.0, 1.0))});
}

std::string Percent(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f%%", 100.0 * v);
  return b;
}

std::string Bits(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%+.4f bits", v);
  return b;
}

}  // namespace

Pose Slerp(Pose a, Pose b, double t) {
  const auto u = Direction(a), v = Direction(b);
  const double omega = engine::GreatCircleAngle(a, b);
  if (omega < 1e-12) return engine::CanonicalPose(a);
  const double s = std::sin(omega);
  if (s < 1e-9) {  // antipodal: any great circle; turn about the vertical through a
    const Pose mid = engine::CanonicalPose({a.theta + std::numbers::pi / 2, 0.0});
    return t <= 0.5 ? Slerp(a, mid, 2 * t) : Slerp(mid, b, 2 * t - 1);
  }
  const double wa = std::sin((1 - t) * omega) / s, wb = std::sin(t * omega) / s;
  return FromDirection({wa * u[0] + wb * v[0], wa * u[1] + wb * v[1], wa * u[2] + wb * v[2]});
}

std::vector<Pose> GreatCirclePath(Pose a, Pose b, int n) {
  std::vector<Pose> out;
  for (int i = 1; i <= n; ++i) out.push_back(Slerp(a, b, static_cast<double>(i) / (n + 1)));
  return out;
}

std::vector<Pose> RobustStencil(Pose p) {
  const auto d = Direction(engine::CanonicalPose(p));
  // East (along theta) and north (along phi) at p; at the poles any frame.
  std::array<double, 3> e{d[2], 0.0, -d[0]};
  double n = std::sqrt(e[0] * e[0] + e[2] * e[2]);
  if (n < 1e-9) {
    e = {1.0, 0.0, 0.0};
    n = 1.0;
  }
  e = {e[0] / n, 0.0, e[2] / n};
  const std::array<double, 3> north{d[1] * e[2] - d[2] * e[1], d[2] * e[0] - d[0] * e[2], d[0] * e[1] - d[1] * e[0]};
  const double t = std::tan(kRobustDeg / kDeg) / std::sqrt(2.0);
  std::vector<Pose> out;
  for (int se : {-1, 1}) {
    for (int sn : {-1, 1}) {
      out.push_back(FromDirection({d[0] + t * (se * e[0] + sn * north[0]), d[1] + t * (se * e[1] + sn * north[1]),
                                   d[2] + t * (se * e[2] + sn * north[2])}));
    }
  }
  return out;
}

double RobustScore(double centre_bits, std::span<const ViewResult> stencil) {
  std::vector<double> v{centre_bits};
  for (const auto& x : stencil) v.push_back(x.mi.mi_bits);
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

namespace {

// A candidate pose of the choice, with its robust score.
using Candidate = ScoredView;

// Evaluates, in one batch, each of `centres` (when with_centres) followed by
// its four stencil poses (RobustStencil).
StatusOr<std::vector<ViewResult>> EvaluateStencils(const engine::BatchEvaluator& evaluate,
                                                   std::span<const Pose> centres, bool with_centres,
                                                   int* evaluations) {
  std::vector<Pose> poses;
  for (Pose p : centres) {
    if (with_centres) poses.push_back(p);
    const auto st = RobustStencil(p);
    poses.insert(poses.end(), st.begin(), st.end());
  }
  if (poses.empty()) return std::vector<ViewResult>{};
  VOPT_ASSIGN_OR_RETURN(auto views, evaluate(std::span<const Pose>(poses)));
  if (views.size() != poses.size()) return engine::Internal("steering: the evaluator returned a short batch for the stencils");
  *evaluations += static_cast<int>(poses.size());
  return views;
}

// Scores every candidate (RobustScore) with one evaluator batch.
Status Score(const engine::BatchEvaluator& evaluate, std::span<Candidate> cs, int* evaluations) {
  std::vector<Pose> centres;
  for (const auto& c : cs) centres.push_back(c.view.pose);
  VOPT_ASSIGN_OR_RETURN(auto views, EvaluateStencils(evaluate, centres, /*with_centres=*/false, evaluations));
  for (size_t i = 0; i < cs.size(); ++i) {
    cs[i].score = RobustScore(cs[i].view.mi.mi_bits, std::span<const ViewResult>(views).subspan(4 * i, 4));
  }
  return Status();
}

// The candidate of best score under `better` (the first of equals); cs not empty.
template <class Better>
const Candidate& BestScored(std::span<const Candidate> cs, Better better) {
  const Candidate* pick = &cs[0];
  for (const auto& c : cs) pick = better(c.score, pick->score) ? &c : pick;
  return *pick;
}

// Adds up to `count` of `views` (best first under `better`) to `out`, each
// more than sep_deg from every pose already there, among those `allowed`.
template <class Better, class Allowed>
void AddDistinct(std::span<const ViewResult> views, int count, double sep_deg, Better better, Allowed allowed,
                 std::vector<Candidate>* out) {
  std::vector<size_t> order;
  for (size_t i = 0; i < views.size(); ++i) {
    if (allowed(i)) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return better(views[a].mi.mi_bits, views[b].mi.mi_bits); });
  int added = 0;
  for (size_t i : order) {
    if (added == count) break;
    bool distinct = true;
    for (const auto& c : *out) distinct = distinct && engine::GreatCircleAngle(c.view.pose, views[i].pose) * kDeg > sep_deg;
    if (!distinct) continue;
    out->push_back({views[i], 0.0});
    ++added;
  }
}

// The global search's basins: far.best and the best view of each of its
// Nelder-Mead runs (and of the views outside any run), the best first, up to
// kGlobalCandidates, then its kScanCandidates best views of any kind (the
// scan's: the basin of best score is not always one a run climbed), all
// more than kSameBasinDeg apart, among those `allowed`.
template <class Better, class Allowed>
std::vector<Candidate> GlobalBasins(const engine::BestViewResult& far, Better better, Allowed allowed) {
  std::vector<ViewResult> run_best;
  std::vector<int> run_of;
  for (size_t i = 0; i < far.views.size(); ++i) {
    if (!allowed(i)) continue;
    const int run = i < far.start_of_view.size() ? far.start_of_view[i] : -1;
    size_t k = 0;
    while (k < run_of.size() && run_of[k] != run) ++k;
    if (k == run_of.size()) {
      run_of.push_back(run);
      run_best.push_back(far.views[i]);
    } else if (better(far.views[i].mi.mi_bits, run_best[k].mi.mi_bits)) {
      run_best[k] = far.views[i];
    }
  }
  std::vector<Candidate> out{{far.best, 0.0}};
  AddDistinct(run_best, kGlobalCandidates - 1, kSameBasinDeg, better, [](size_t) { return true; }, &out);
  AddDistinct(far.views, kScanCandidates, kSameBasinDeg, better, allowed, &out);
  return out;
}

// The options of a plain Nelder-Mead run from `seed` (none of the global
// search's scan, plane views, pruning or polish).
engine::OptimiserOptions PlainRun(const engine::OptimiserOptions& options, Pose seed, int evals, double step_deg) {
  engine::OptimiserOptions run = options;
  run.coarse_views = 0;
  run.starts = 0;
  run.seeds = {seed};
  run.max_evals = std::min(options.max_evals, evals);
  run.initial_step_deg = step_deg;
  run.plane_views = 0;
  run.evals_per_start = 0;
  run.prune_rounds = 0;
  run.polish_evals = 0;
  run.scan_width = run.scan_height = 0;
  run.measure_confidence = false;  // a climb, not the query's answer
  return run;
}

// A turn limit: poses at most max_deg from `from`.
struct Cone {
  Pose from;
  double max_deg = 0;
};

bool Within(Pose p, const Cone& cone) { return engine::GreatCircleAngle(cone.from, p) * kDeg <= cone.max_deg; }

// `p`, or where it is further than the cone allows, the point at the cone's
// edge on the great circle from the cone's centre towards it.
Pose IntoCone(Pose p, const std::optional<Cone>& cone) {
  if (!cone || Within(p, *cone)) return p;
  return Slerp(cone->from, p, cone->max_deg / (engine::GreatCircleAngle(cone->from, p) * kDeg));
}

// Climbs the robust score from `from` (Nelder-Mead on RobustScore, each
// point with its stencil in one batch), inside `cone` when given (a point
// outside is scored at the cone's edge, IntoCone); returns the best-scored
// point's own view and score, `from` itself when nothing scored better.
template <class Better>
StatusOr<Candidate> PolishScore(const engine::BatchEvaluator& evaluate, const engine::OptimiserOptions& options,
                                const Candidate& from, Better better, int* evaluations,
                                const std::optional<Cone>& cone = std::nullopt) {
  std::vector<Candidate> seen{from};
  engine::BatchEvaluator scored = [&](std::span<const Pose> asked) -> StatusOr<std::vector<ViewResult>> {
    std::vector<Pose> poses;
    for (Pose p : asked) poses.push_back(IntoCone(p, cone));
    VOPT_ASSIGN_OR_RETURN(auto views, EvaluateStencils(evaluate, poses, /*with_centres=*/true, evaluations));
    std::vector<ViewResult> out;
    for (size_t i = 0; i < poses.size(); ++i) {
      Candidate c{views[5 * i], RobustScore(views[5 * i].mi.mi_bits, std::span<const ViewResult>(views).subspan(5 * i + 1, 4))};
      seen.push_back(c);
      ViewResult v = c.view;
      v.pose = asked[i];       // the run's own point (outside the cone, scored at its edge)
      v.mi.mi_bits = c.score;  // the run climbs the score
      out.push_back(v);
    }
    return out;
  };
  VOPT_RETURN_IF_ERROR(engine::FindBestView(scored, PlainRun(options, from.view.pose, kPolishEvals, kPolishStepDeg)).status());
  return BestScored(seen, better);
}

}  // namespace

StatusOr<ScoredView> ClimbRobustScore(const engine::BatchEvaluator& evaluate, const engine::OptimiserOptions& options,
                                      const ScoredView& from, int* evaluations) {
  const bool maximise = options.objective == engine::Objective::kMaximize;
  return PolishScore(evaluate, options, from, [maximise](double a, double b) { return maximise ? a > b : a < b; },
                     evaluations);
}

StatusOr<SteeringAnswer> SteerBestView(const engine::BatchEvaluator& evaluate,
                                       const engine::OptimiserOptions& options,
                                       const std::optional<Pose>& previous, bool steering_pose,
                                       const SteeringOptions& steering,
                                       const std::optional<engine::ReferenceOptions>& reference,
                                       const engine::BatchEvaluator& scan_evaluate) {
  SteeringAnswer out;
  const bool maximise = options.objective == engine::Objective::kMaximize;
  // gain(a, b): how much better a is than b under the objective.
  auto gain = [maximise](double a, double b) { return maximise ? a - b : b - a; };
  auto better = [&](double a, double b) { return gain(a, b) > 0; };

  // 1. The global search, as without a previous pose.
  VOPT_ASSIGN_OR_RETURN(out.global, engine::AnswerBestView(evaluate, options, reference, scan_evaluate));
  const engine::BestViewResult& far = out.global.search;
  // A scan at another image size (start_of_view -2) measures another metric.
  auto comparable = [&](size_t i) { return i >= far.start_of_view.size() || far.start_of_view[i] != -2; };
  if (!previous) {
    out.chosen = far.best;
    out.evaluations = far.evaluations;
    out.move.reason = "no previous pose: the global best";
    if (steering_pose) {  // the first pose of a camera: the best-scored basin
      std::vector<Candidate> global = GlobalBasins(far, better, comparable);
      VOPT_RETURN_IF_ERROR(Score(evaluate, global, &out.evaluations));
      VOPT_ASSIGN_OR_RETURN(const Candidate top,
                            PolishScore(evaluate, options, BestScored(global, better), better, &out.evaluations));
      out.chosen = top.view;
      out.move.reason = "no previous pose: the best-scored of the global search's basins (robust score " +
                        Bits(top.score) + ")";
    }
    out.pose = engine::CanonicalPose(out.chosen.pose);
    out.move.global_bits = far.best.mi.mi_bits;
    out.move.local_bits = out.chosen.mi.mi_bits;
    if (out.global.reference) {
      out.global.regret = engine::ComputeRegret(*out.global.reference, out.pose, out.chosen.mi.mi_bits, options.objective);
    }
    return out;
  }

  // 2. The previous pose's basin: its best view near the previous pose (the
  // previous pose itself, or a view of the global search within
  // kNeighbourDeg of it: the field may have moved), refined by Nelder-Mead.
  VOPT_ASSIGN_OR_RETURN(auto at_previous, evaluate(std::span<const Pose>(&*previous, 1)));
  if (at_previous.size() != 1) return engine::Internal("steering: the evaluator returned no view for the previous pose");
  ViewResult start = at_previous[0];
  for (size_t i = 0; i < far.views.size(); ++i) {
    const ViewResult& v = far.views[i];
    if (comparable(i) && engine::GreatCircleAngle(*previous, v.pose) * kDeg <= kNeighbourDeg &&
        better(v.mi.mi_bits, start.mi.mi_bits)) {
      start = v;
    }
  }
  // One plain Nelder-Mead run: none of the global search's additions.
  const engine::OptimiserOptions local = PlainRun(options, start.pose, kLocalEvals, kLocalStepDeg);
  VOPT_ASSIGN_OR_RETURN(engine::BestViewResult near, engine::FindBestView(evaluate, local));
  out.evaluations = far.evaluations + 1 + near.evaluations;

  // 3. The candidates, scored robustly (RobustScore): the basin's (its
  // refined best, the previous pose, its next best views) and the global
  // search's distinct basins.
  std::vector<Candidate> all{{near.best, 0.0}, {at_previous[0], 0.0}};
  AddDistinct(near.views, kBasinCandidates - 2, kRobustDeg, better, [](size_t) { return true; }, &all);
  const size_t basin_size = all.size();
  const std::vector<Candidate> global_basins = GlobalBasins(far, better, comparable);
  all.insert(all.end(), global_basins.begin(), global_basins.end());
  VOPT_RETURN_IF_ERROR(Score(evaluate, all, &out.evaluations));
  const std::span<const Candidate> basin = std::span<const Candidate>(all).first(basin_size);
  const std::span<const Candidate> global = std::span<const Candidate>(all).subspan(basin_size);

  // The range the margin is a fraction of: the best score to the worst view seen.
  double worst = all[0].score, best_score = all[0].score;
  for (const auto& c : all) best_score = better(c.score, best_score) ? c.score : best_score;
  for (const auto& v : near.views) worst = better(worst, v.mi.mi_bits) ? v.mi.mi_bits : worst;
  for (size_t i = 0; i < far.views.size(); ++i) {
    if (comparable(i)) worst = better(worst, far.views[i].mi.mi_bits) ? far.views[i].mi.mi_bits : worst;
  }
  const double range = std::max(0.0, gain(best_score, worst));

  // Among the basin's candidates within the noise of its best score, the
  // one nearest the previous pose (a quarter of the margin is taken as noise).
  const double noise = 0.25 * steering.switch_margin * range;
  const Candidate* top = &BestScored(basin, better);
  const Candidate* kept = top;
  for (const auto& c : basin) {
    if (gain(top->score, c.score) <= noise &&
        engine::GreatCircleAngle(*previous, c.view.pose) < engine::GreatCircleAngle(*previous, kept->view.pose)) {
      kept = &c;
    }
  }
  const Candidate* other = &BestScored(global, better);

  SteeringMove& m = out.move;
  m.warm = true;
  m.previous = engine::CanonicalPose(*previous);
  m.local_bits = kept->view.mi.mi_bits;
  m.global_bits = far.best.mi.mi_bits;
  m.range_bits = range;

  const double g = gain(other->score, kept->score);
  const bool other_basin = engine::GreatCircleAngle(other->view.pose, kept->view.pose) * kDeg > kSameBasinDeg;
  const double fraction = range > 0 ? g / range : 0.0;
  const std::string scores = " (robust scores " + Bits(other->score) + " against " + Bits(kept->score) + ")";
  const bool switching = g > steering.switch_margin * range && g > 0;
  VOPT_ASSIGN_OR_RETURN(const Candidate win, PolishScore(evaluate, options, switching ? *other : *kept, better, &out.evaluations));
  out.chosen = win.view;
  if (switching) {
    m.switched_basin = other_basin;
    m.reason = other_basin ? "switched basin: the best other is " + Bits(g) + " (" + Percent(fraction) +
                                 " of the range) over the current one, above the margin " +
                                 Percent(steering.switch_margin) + scores
                           : "refined in the current basin";
  } else {
    m.reason = other_basin ? "kept basin: the best other is " + Bits(g) + " (" + Percent(fraction) +
                                 " of the range), within the margin " + Percent(steering.switch_margin) + scores
                           : "kept basin: it holds the best";
  }

  // 4. The turn limit: the best-scored view within max_turn_deg of the
  // previous pose (the views seen there, and the point that far along the
  // great circle towards the answer).
  const double angle = engine::GreatCircleAngle(*previous, out.chosen.pose) * kDeg;
  if (steering.max_turn_deg > 0 && angle > steering.max_turn_deg) {
    const Cone limit{*previous, steering.max_turn_deg};
    const Pose held = IntoCone(out.chosen.pose, limit);
    VOPT_ASSIGN_OR_RETURN(auto views, evaluate(std::span<const Pose>(&held, 1)));
    if (views.size() != 1) return engine::Internal("steering: the evaluator returned no view for the held pose");
    ++out.evaluations;
    auto within = [&](const ViewResult& v) { return Within(v.pose, limit); };
    std::vector<Candidate> cone{{views[0], 0.0}};
    AddDistinct(far.views, kGlobalCandidates, kSameBasinDeg, better,
                [&](size_t i) { return comparable(i) && within(far.views[i]); }, &cone);
    std::vector<Candidate> scored_within;
    for (const auto& c : all) {
      if (within(c.view)) scored_within.push_back(c);
    }
    VOPT_RETURN_IF_ERROR(Score(evaluate, cone, &out.evaluations));
    cone.insert(cone.end(), scored_within.begin(), scored_within.end());
    VOPT_ASSIGN_OR_RETURN(const Candidate pick,
                          PolishScore(evaluate, options, BestScored(cone, better), better, &out.evaluations, limit));
    out.chosen = pick.view;
    m.turn_limited = true;
    char b[128];
    std::snprintf(b, sizeof b, "; turn held to %.1f deg of %.1f: the best view within it, %.1f deg away",
                  steering.max_turn_deg, angle, engine::GreatCircleAngle(*previous, pick.view.pose) * kDeg);
    m.reason += b;
  }
  out.pose = engine::CanonicalPose(out.chosen.pose);
  if (out.global.reference) {  // the regret of the pose returned, not of the global search's
    out.global.regret = engine::ComputeRegret(*out.global.reference, out.pose, out.chosen.mi.mi_bits, options.objective);
  }
  m.moved_deg = engine::GreatCircleAngle(*previous, out.pose) * kDeg;
  m.path = GreatCirclePath(*previous, out.pose, steering.path_points);
  return out;
}

}  // namespace vopt::core
