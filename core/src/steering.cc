#include "vopt/core/steering.h"

#include <algorithm>
#include <array>
#include <chrono>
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

// The shares of a steering pose's latency budget (pose_budget_ms), from the
// query's start: each step stops at its share, so that the steps after the
// global search keep time (docs/spec.md §6 "Budget"). The robust-score
// climbs have the whole budget.
constexpr double kGlobalShare = 0.5;   // the global search
constexpr double kBasinShare = 0.65;   // the previous basin's refinement
constexpr double kScoringShare = 0.8;  // scoring the global search's best scan views
// With a budget, the best scan views are scored this many a batch.
constexpr int kScoreChunk = 16;

using Clock = std::chrono::steady_clock;

// The instant `share` of the budget from `start` to `deadline` ends.
std::optional<Clock::time_point> StageEnd(Clock::time_point start, const std::optional<Clock::time_point>& deadline,
                                          double share) {
  if (!deadline) return std::nullopt;
  return start + std::chrono::duration_cast<Clock::duration>((*deadline - start) * share);
}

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
// kGlobalCandidates (*runs of them), then its kScanCandidates best views of
// any kind (the scan's: the basin of best score is not always one a run
// climbed), all more than kSameBasinDeg apart, among those `allowed`.
template <class Better, class Allowed>
std::vector<Candidate> GlobalBasins(const engine::BestViewResult& far, Better better, Allowed allowed, size_t* runs) {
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
  *runs = out.size();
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
// *limited (when given) is set when the latency budget cut the climb.
template <class Better>
StatusOr<Candidate> PolishScore(const engine::BatchEvaluator& evaluate, const engine::OptimiserOptions& options,
                                const Candidate& from, Better better, int* evaluations, bool* limited,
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
  VOPT_ASSIGN_OR_RETURN(const auto climb,
                        engine::FindBestView(scored, PlainRun(options, from.view.pose, kPolishEvals, kPolishStepDeg)));
  if (limited != nullptr && climb.budget_limited) *limited = true;
  return BestScored(seen, better);
}

// The terms every step of the steering choice shares.
struct Choice {
  const engine::BatchEvaluator& evaluate;
  const engine::OptimiserOptions& options;
  const SteeringOptions& steering;
  const engine::BestViewResult& far;  // the global search
  bool maximise;
  bool* limited;  // set when the latency budget cut a step (SteeringAnswer::budget_limited)
  Clock::time_point start;  // when the query began (the budget's shares count from it)

  // The instant `share` of the latency budget ends (none without one).
  std::optional<Clock::time_point> Stage(double share) const { return StageEnd(start, options.deadline, share); }

  // How much better a is than b under the objective.
  double Gain(double a, double b) const { return maximise ? a - b : b - a; }
  bool Better(double a, double b) const { return Gain(a, b) > 0; }
  auto better() const {
    return [this](double a, double b) { return Better(a, b); };
  }
  // A scan at another image size (start_of_view -2) measures another metric.
  bool Comparable(size_t i) const { return i >= far.start_of_view.size() || far.start_of_view[i] != -2; }
  auto comparable() const {
    return [this](size_t i) { return Comparable(i); };
  }
  // The global search's basins to score (*runs of them its runs' bests).
  std::vector<Candidate> Basins(size_t* runs) const { return GlobalBasins(far, better(), comparable(), runs); }
};

// Scores *cs (Score): without a budget in one batch; with one, its first
// `must` in one batch, then the rest (the global search's best scan views,
// best first) kScoreChunk a batch while the scoring's share of the budget
// lasts, dropping those left unscored.
Status ScoreInTime(const Choice& c, std::vector<Candidate>* cs, size_t must, int* evaluations) {
  if (!c.options.deadline) return Score(c.evaluate, *cs, evaluations);
  size_t done = std::min(must, cs->size());
  VOPT_RETURN_IF_ERROR(Score(c.evaluate, std::span<Candidate>(*cs).first(done), evaluations));
  const auto stop = c.Stage(kScoringShare);
  while (done < cs->size() && !engine::DeadlinePassed(stop)) {
    const size_t n = std::min<size_t>(kScoreChunk, cs->size() - done);
    VOPT_RETURN_IF_ERROR(Score(c.evaluate, std::span<Candidate>(*cs).subspan(done, n), evaluations));
    done += n;
  }
  if (done < cs->size()) {
    *c.limited = true;
    cs->resize(done);
  }
  return Status();
}

// The answer's pose from its chosen view, and with a reference its regret
// (the pose returned's, not the global search's).
void SetPose(const Choice& c, SteeringAnswer* out) {
  out->pose = engine::CanonicalPose(out->chosen.pose);
  if (out->global.reference) {
    out->global.regret =
        engine::ComputeRegret(*out->global.reference, out->pose, out->chosen.mi.mi_bits, c.options.objective);
  }
}

// Without a previous pose: the global best, or for a steering pose (the
// first pose of a camera) the best-scored of the global search's basins.
Status ChooseFirst(const Choice& c, bool steering_pose, SteeringAnswer* out) {
  out->chosen = c.far.best;
  out->evaluations = c.far.evaluations;
  out->move.reason = "no previous pose: the global best";
  if (steering_pose) {
    size_t runs = 0;
    std::vector<Candidate> global = c.Basins(&runs);
    VOPT_RETURN_IF_ERROR(ScoreInTime(c, &global, runs, &out->evaluations));
    VOPT_ASSIGN_OR_RETURN(const Candidate top, PolishScore(c.evaluate, c.options, BestScored(global, c.better()),
                                                           c.better(), &out->evaluations, c.limited));
    out->chosen = top.view;
    out->move.reason = "no previous pose: the best-scored of the global search's basins (robust score " +
                       Bits(top.score) + ")";
  }
  out->move.global_bits = c.far.best.mi.mi_bits;
  out->move.local_bits = out->chosen.mi.mi_bits;
  SetPose(c, out);
  return Status();
}

// The candidates of the choice, scored robustly (RobustScore): the previous
// pose's basin's first, then the global search's distinct basins.
struct Candidates {
  engine::BestViewResult near;  // the basin's refinement
  std::vector<Candidate> all;
  size_t basin_size = 0;

  std::span<const Candidate> basin() const { return std::span<const Candidate>(all).first(basin_size); }
  std::span<const Candidate> global() const { return std::span<const Candidate>(all).subspan(basin_size); }
};

// The previous pose's basin: its best view near the previous pose (the
// previous pose itself, or a view of the global search within
// kNeighbourDeg of it: the field may have moved), refined by Nelder-Mead;
// its candidates (its refined best, the previous pose, its next best views)
// and the global search's distinct basins, scored.
StatusOr<Candidates> ScoreCandidates(const Choice& c, Pose previous, int* evaluations) {
  VOPT_ASSIGN_OR_RETURN(auto at_previous, c.evaluate(std::span<const Pose>(&previous, 1)));
  if (at_previous.size() != 1) {
    return engine::Internal("steering: the evaluator returned no view for the previous pose");
  }
  ViewResult start = at_previous[0];
  for (size_t i = 0; i < c.far.views.size(); ++i) {
    const ViewResult& v = c.far.views[i];
    if (c.Comparable(i) && engine::GreatCircleAngle(previous, v.pose) * kDeg <= kNeighbourDeg &&
        c.Better(v.mi.mi_bits, start.mi.mi_bits)) {
      start = v;
    }
  }
  // One plain Nelder-Mead run: none of the global search's additions.
  engine::OptimiserOptions local = PlainRun(c.options, start.pose, kLocalEvals, kLocalStepDeg);
  local.deadline = c.Stage(kBasinShare);
  Candidates cs;
  VOPT_ASSIGN_OR_RETURN(cs.near, engine::FindBestView(c.evaluate, local));
  if (cs.near.budget_limited) *c.limited = true;
  *evaluations = c.far.evaluations + 1 + cs.near.evaluations;

  cs.all = {{cs.near.best, 0.0}, {at_previous[0], 0.0}};
  AddDistinct(cs.near.views, kBasinCandidates - 2, kRobustDeg, c.better(), [](size_t) { return true; }, &cs.all);
  cs.basin_size = cs.all.size();
  size_t runs = 0;
  const std::vector<Candidate> global_basins = c.Basins(&runs);
  cs.all.insert(cs.all.end(), global_basins.begin(), global_basins.end());
  VOPT_RETURN_IF_ERROR(ScoreInTime(c, &cs.all, cs.basin_size + runs, evaluations));
  return cs;
}

// The range the margin is a fraction of: the best score to the worst view seen.
double RangeOf(const Choice& c, const Candidates& cs) {
  double worst = cs.all[0].score, best_score = cs.all[0].score;
  for (const auto& x : cs.all) best_score = c.Better(x.score, best_score) ? x.score : best_score;
  for (const auto& v : cs.near.views) worst = c.Better(worst, v.mi.mi_bits) ? v.mi.mi_bits : worst;
  for (size_t i = 0; i < c.far.views.size(); ++i) {
    if (c.Comparable(i)) worst = c.Better(worst, c.far.views[i].mi.mi_bits) ? c.far.views[i].mi.mi_bits : worst;
  }
  return std::max(0.0, c.Gain(best_score, worst));
}

// Among the basin's candidates within the noise of its best score, the one
// nearest the previous pose (a quarter of the margin is taken as noise).
const Candidate& KeptCandidate(const Choice& c, Pose previous, std::span<const Candidate> basin, double range) {
  const double noise = 0.25 * c.steering.switch_margin * range;
  const Candidate* top = &BestScored(basin, c.better());
  const Candidate* kept = top;
  for (const auto& x : basin) {
    if (c.Gain(top->score, x.score) <= noise &&
        engine::GreatCircleAngle(previous, x.view.pose) < engine::GreatCircleAngle(previous, kept->view.pose)) {
      kept = &x;
    }
  }
  return *kept;
}

// The basin kept, or the best other one when it leads by more than the
// margin, climbed on the robust score: out->chosen and the move's reason.
Status KeepOrSwitch(const Choice& c, Pose previous, const Candidates& cs, SteeringAnswer* out) {
  const double range = RangeOf(c, cs);
  const Candidate& kept = KeptCandidate(c, previous, cs.basin(), range);
  const Candidate& other = BestScored(cs.global(), c.better());

  SteeringMove& m = out->move;
  m.warm = true;
  m.previous = engine::CanonicalPose(previous);
  m.local_bits = kept.view.mi.mi_bits;
  m.global_bits = c.far.best.mi.mi_bits;
  m.range_bits = range;

  const double margin = c.steering.switch_margin;
  const double g = c.Gain(other.score, kept.score);
  const bool other_basin = engine::GreatCircleAngle(other.view.pose, kept.view.pose) * kDeg > kSameBasinDeg;
  const double fraction = range > 0 ? g / range : 0.0;
  const std::string scores = " (robust scores " + Bits(other.score) + " against " + Bits(kept.score) + ")";
  const bool switching = g > margin * range && g > 0;
  VOPT_ASSIGN_OR_RETURN(const Candidate win,
                        PolishScore(c.evaluate, c.options, switching ? other : kept, c.better(), &out->evaluations,
                                    c.limited));
  out->chosen = win.view;
  if (switching) {
    m.switched_basin = other_basin;
    m.reason = other_basin ? "switched basin: the best other is " + Bits(g) + " (" + Percent(fraction) +
                                 " of the range) over the current one, above the margin " + Percent(margin) + scores
                           : "refined in the current basin";
  } else {
    m.reason = other_basin ? "kept basin: the best other is " + Bits(g) + " (" + Percent(fraction) +
                                 " of the range), within the margin " + Percent(margin) + scores
                           : "kept basin: it holds the best";
  }
  return Status();
}

// The turn limit: the best-scored view within max_turn_deg of the previous
// pose (the views seen there, and the point that far along the great circle
// towards the answer), when the answer is further.
Status LimitTurn(const Choice& c, Pose previous, const Candidates& cs, SteeringAnswer* out) {
  const double angle = engine::GreatCircleAngle(previous, out->chosen.pose) * kDeg;
  if (c.steering.max_turn_deg <= 0 || angle <= c.steering.max_turn_deg) return Status();
  const Cone limit{previous, c.steering.max_turn_deg};
  const Pose held = IntoCone(out->chosen.pose, limit);
  VOPT_ASSIGN_OR_RETURN(auto views, c.evaluate(std::span<const Pose>(&held, 1)));
  if (views.size() != 1) return engine::Internal("steering: the evaluator returned no view for the held pose");
  ++out->evaluations;
  auto within = [&](const ViewResult& v) { return Within(v.pose, limit); };
  std::vector<Candidate> cone{{views[0], 0.0}};
  AddDistinct(c.far.views, kGlobalCandidates, kSameBasinDeg, c.better(),
              [&](size_t i) { return c.Comparable(i) && within(c.far.views[i]); }, &cone);
  std::vector<Candidate> scored_within;
  for (const auto& x : cs.all) {
    if (within(x.view)) scored_within.push_back(x);
  }
  VOPT_RETURN_IF_ERROR(Score(c.evaluate, cone, &out->evaluations));
  cone.insert(cone.end(), scored_within.begin(), scored_within.end());
  VOPT_ASSIGN_OR_RETURN(const Candidate pick, PolishScore(c.evaluate, c.options, BestScored(cone, c.better()),
                                                          c.better(), &out->evaluations, c.limited, limit));
  out->chosen = pick.view;
  out->move.turn_limited = true;
  char b[128];
  std::snprintf(b, sizeof b, "; turn held to %.1f deg of %.1f: the best view within it, %.1f deg away",
                c.steering.max_turn_deg, angle, engine::GreatCircleAngle(previous, pick.view.pose) * kDeg);
  out->move.reason += b;
  return Status();
}

}  // namespace

StatusOr<ScoredView> ClimbRobustScore(const engine::BatchEvaluator& evaluate, const engine::OptimiserOptions& options,
                                      const ScoredView& from, int* evaluations) {
  const bool maximise = options.objective == engine::Objective::kMaximize;
  return PolishScore(evaluate, options, from, [maximise](double a, double b) { return maximise ? a > b : a < b; },
                     evaluations, nullptr);
}

StatusOr<SteeringAnswer> SteerBestView(const engine::BatchEvaluator& evaluate,
                                       const engine::OptimiserOptions& options,
                                       const std::optional<Pose>& previous, bool steering_pose,
                                       const SteeringOptions& steering,
                                       const std::optional<engine::ReferenceOptions>& reference,
                                       const engine::BatchEvaluator& scan_evaluate) {
  SteeringAnswer out;
  // Every step shares the latency budget: its clock starts here.
  const Clock::time_point start = Clock::now();
  engine::OptimiserOptions timed = options;
  timed.deadline = engine::SearchDeadline(options);
  // 1. The global search, as without a previous pose, in its share of the budget.
  engine::OptimiserOptions global = timed;
  global.deadline = StageEnd(start, timed.deadline, kGlobalShare);
  VOPT_ASSIGN_OR_RETURN(out.global, engine::AnswerBestView(evaluate, global, reference, scan_evaluate));
  out.budget_limited = out.global.search.budget_limited;
  const Choice c{evaluate, timed, steering, out.global.search, timed.objective == engine::Objective::kMaximize,
                 &out.budget_limited, start};
  if (!previous) {
    VOPT_RETURN_IF_ERROR(ChooseFirst(c, steering_pose, &out));
    return out;
  }
  // 2. The previous pose's basin; 3. the candidates, and the basin kept or
  // left; 4. the turn limit.
  VOPT_ASSIGN_OR_RETURN(const Candidates cs, ScoreCandidates(c, *previous, &out.evaluations));
  VOPT_RETURN_IF_ERROR(KeepOrSwitch(c, *previous, cs, &out));
  VOPT_RETURN_IF_ERROR(LimitTurn(c, *previous, cs, &out));
  SetPose(c, &out);
  out.move.moved_deg = engine::GreatCircleAngle(*previous, out.pose) * kDeg;
  out.move.path = GreatCirclePath(*previous, out.pose, steering.path_points);
  return out;
}

}  // namespace vopt::core
