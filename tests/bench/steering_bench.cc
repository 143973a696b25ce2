// Steering benchmark: a two-blob field orbiting the vertical axis (36 deg
// a step, 10 steps; tests/synthetic.h MakeOrbitingBlobs, and MakeRigidBlobs:
// two equal blobs of heights 1.0 and 0.8 on the x axis at step 0), pushed to one
// scene per switch_margin of the same core; after each push the steering
// pose (BestView, warm start) is asked for. Per step: how far the pose
// turned, and its loss as a fraction of the step's range (worst of a 36x18
// map to the best below) in two measures: "robust", the pose's robust score
// (core::RobustScore) against the best robust score among the map's views,
// every answer of the step, and the robust score climbed
// (core::ClimbRobustScore) from the 8 best distinct of those; "raw", its MI
// against the highest MI of the map and of every view the step's searches
// saw (spikes and ridges of the estimator included). The global best
// without warm start is measured too (the pose that flips), and the
// frontier: the best any sequence of the views seen (the map's, the
// climbs' and the answers') can do under each of issue 13's
// targets (least max loss with no turn over 90 deg; least max turn with no
// loss over 2 %), and what a camera that saw those views as they came could
// do: each step the best-scored of them within 90 deg of its last pose.
// And the noise floor: how much the step's best view's robust score
// changes when the camera moves by 0.1 and 0.5 deg (ScoreUnderJitter).
//
//   steering_bench [--engine cpu|cuda] [--sizes 64,128] [--images 64,128] [--margins 0,0.003,0.01,0.03]
//                  [--max-turns 60] (rows at the default margin with max_turn_deg)
//                  [--budgets 250,500] (rows at the default steering with pose_budget_ms; none by default)
//                  [--jitters 0.1,0.5] (the noise floor's camera moves, degrees)
//                  [--bins B] [--levels L] (the metric's; default the scene's)
//                  [--coarse N] (the search's scan views; default the scene's)
//                  [--binning nearest|linear] [--sample-offset centre|r2] (every scene's metric; default the scene's)
//                  [--fields orbiting,rigid] (MakeOrbitingBlobs, MakeRigidBlobs; default both)
//                  [--quick] (sizes 64, images 64, margins the default only, unless given; --robust 0)
//                  [--robust 0|1] (0: no robust reference, climbs, noise floor or frontier: the
//                   first table's robust columns read "–"; a third of the time)
//                  [--verbose 1]  (per step, on stderr)
//
// Per field, after the table above, a second: the restated targets' simple
// measures per steering series (steering_follow.h): max turn, the loss
// against the step's G(36,18) map's MI range, the follow error (the pose
// against the last pose turned with the field) and the axis views.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "steering_follow.h"
#include "synthetic.h"
#include "vopt/core/scene_core.h"
#include "vopt/core/steering.h"
#include "vopt/engine/view_sets.h"

using namespace vopt;

namespace {

constexpr int kSteps = 10;
constexpr double kRad = 180.0 / 3.14159265358979323846;
// Issue 13's targets: no step turns more than this, and loses at most this
// fraction of the step's range.
constexpr double kTargetTurnDeg = 90.0;
constexpr double kTargetLoss = 0.02;
// The robust reference's climbs per step (ReferenceClimbs).
constexpr int kReferenceClimbs = 8;

// The comma-separated numbers of option `name`'s value; a value that is not
// one ends the run (exit 2) naming the option and the value.
std::vector<double> List(const std::string& name, const std::string& s) {
  std::vector<double> out;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');) {
    char* end = nullptr;
    const double v = std::strtod(x.c_str(), &end);
    if (x.empty() || end != x.c_str() + x.size() || !std::isfinite(v)) {
      std::fprintf(stderr, "%s %s: '%s' is not a number\n", name.c_str(), s.c_str(), x.c_str());
      std::exit(2);
    }
    out.push_back(v);
  }
  return out;
}

struct Series {
  std::string label;
  std::vector<double> turn, loss, raw_loss;
  int switches = 0;
  double ms = 0;
  bool steered = true;  // false: a path over the views seen (no query, no switches)
  bool robust = true;   // false: no robust reference measured (--robust 0)
};

// The best any sequence of the step's seen views can do (the map's and the
// answers'), the frontier the steering is measured against: pose[k][i] and
// loss[k][i] are view i of step k and its robust loss. A path of one view a
// step whose every loss is <= max_loss and every turn <= max_turn degrees, or
// empty when there is none.
std::vector<size_t> BestPath(const std::vector<std::vector<engine::Pose>>& pose,
                             const std::vector<std::vector<double>>& loss, double max_loss, double max_turn) {
  std::vector<std::vector<size_t>> from(loss.size());
  std::vector<char> reach(loss[0].size());
  for (size_t i = 0; i < reach.size(); ++i) reach[i] = loss[0][i] <= max_loss;
  for (size_t k = 1; k < loss.size(); ++k) {
    std::vector<char> next(loss[k].size(), 0);
    from[k].assign(loss[k].size(), SIZE_MAX);
    for (size_t j = 0; j < next.size(); ++j) {
      if (loss[k][j] > max_loss) continue;
      for (size_t i = 0; i < reach.size() && !next[j]; ++i) {
        if (reach[i] && engine::GreatCircleAngle(pose[k - 1][i], pose[k][j]) * kRad <= max_turn) {
          next[j] = 1;
          from[k][j] = i;
        }
      }
    }
    reach = std::move(next);
  }
  size_t end = SIZE_MAX;
  for (size_t j = 0; j < reach.size() && end == SIZE_MAX; ++j) end = reach[j] ? j : SIZE_MAX;
  if (end == SIZE_MAX) return {};
  std::vector<size_t> path(loss.size());
  path.back() = end;
  for (size_t k = loss.size() - 1; k > 0; --k) path[k - 1] = from[k][path[k]];
  return path;
}

// Online, over the same views: at step 0 the best-scored view, then each
// step the best-scored view within max_turn of the last one chosen.
std::vector<size_t> GreedyPath(const std::vector<std::vector<engine::Pose>>& pose,
                               const std::vector<std::vector<double>>& loss, double max_turn) {
  std::vector<size_t> path;
  for (size_t k = 0; k < loss.size(); ++k) {
    size_t pick = SIZE_MAX;
    for (size_t j = 0; j < loss[k].size(); ++j) {
      if (k > 0 && engine::GreatCircleAngle(pose[k - 1][path.back()], pose[k][j]) * kRad > max_turn) continue;
      if (pick == SIZE_MAX || loss[k][j] < loss[k][pick]) pick = j;
    }
    if (pick == SIZE_MAX) return {};  // none within the limit (a step with no views)
    path.push_back(pick);
  }
  return path;
}

// The least bound in [lo, hi] under which `path(bound)` (BestPath with the
// bound in its place) finds a path, to 1e-4 of the interval, and that path.
template <class PathOf>
std::vector<size_t> LeastBound(double lo, double hi, PathOf path) {
  std::vector<size_t> best = path(hi);
  for (int it = 0; it < 14 && !best.empty(); ++it) {
    const double mid = 0.5 * (lo + hi);
    auto p = path(mid);
    if (p.empty()) {
      lo = mid;
    } else {
      hi = mid;
      best = std::move(p);
    }
  }
  return best;
}

void Report(int n, int img, const Series& s) {
  double max_turn = 0, max_loss = 0, mean_loss = 0, max_raw = 0;
  // The first step has no previous pose: turns from step 1 on.
  for (size_t i = 1; i < s.turn.size(); ++i) max_turn = std::max(max_turn, s.turn[i]);
  for (double l : s.loss) {
    max_loss = std::max(max_loss, l);
    mean_loss += l / s.loss.size();
  }
  for (double l : s.raw_loss) max_raw = std::max(max_raw, l);
  std::string turns, losses, mean_text = "–", max_text = "–";
  char b[32];
  if (s.robust) {
    std::snprintf(b, sizeof b, "%.2f%%", 100 * mean_loss);
    mean_text = b;
    std::snprintf(b, sizeof b, "%.2f%%", 100 * max_loss);
    max_text = b;
  }
  for (size_t i = 1; i < s.turn.size(); ++i) {
    std::snprintf(b, sizeof b, "%s%.0f", i > 1 ? " " : "", s.turn[i]);
    turns += b;
  }
  for (size_t i = 0; i < s.loss.size() && s.robust; ++i) {
    std::snprintf(b, sizeof b, "%s%.1f", i ? " " : "", 100 * s.loss[i]);
    losses += b;
  }
  if (!s.robust) losses = "–";
  if (!s.steered) {
    std::printf("| %d^3 | %d^2 | %s | %.0f | %s | %s | %.2f%% | – | – | %s | %s |\n", n, img, s.label.c_str(),
                max_turn, mean_text.c_str(), max_text.c_str(), 100 * max_raw, turns.c_str(), losses.c_str());
    return;
  }
  std::printf("| %d^3 | %d^2 | %s | %.0f | %s | %s | %.2f%% | %d | %.0f | %s | %s |\n", n, img, s.label.c_str(),
              max_turn, mean_text.c_str(), max_text.c_str(), 100 * max_raw, s.switches, s.ms / s.turn.size(),
              turns.c_str(), losses.c_str());
  std::fflush(stdout);
}

// Ends the run with the status's message (exit 1) when it is not OK.
void Check(const engine::Status& st, const std::string& what) {
  if (st.ok()) return;
  std::fprintf(stderr, "steering_bench: %s: %s\n", what.c_str(), st.ToString().c_str());
  std::exit(1);
}

// The robust score (core::RobustScore) of each of `centres` (evaluated
// views), their stencils evaluated in one batch on `scene`.
std::vector<double> RobustScores(core::SceneCore& core, const std::string& scene,
                                 const std::vector<engine::ViewResult>& centres) {
  std::vector<engine::Pose> stencils;
  for (const auto& c : centres) {
    const auto st = core::RobustStencil(c.pose);
    stencils.insert(stencils.end(), st.begin(), st.end());
  }
  auto around = core::EvaluateNow(core, scene, stencils);
  Check(around.status(), "stencils");
  std::vector<double> score(centres.size());
  for (size_t i = 0; i < centres.size(); ++i) {
    score[i] = core::RobustScore(centres[i].mi.mi_bits, std::span<const engine::ViewResult>(around->views).subspan(4 * i, 4));
  }
  return score;
}

// The reference climbs: the robust score climbed (core::ClimbRobustScore)
// from each of the kReferenceClimbs best-scored views of `views`, all more
// than core::kSameBasinDeg apart, on `scene`.
std::vector<core::ScoredView> ReferenceClimbs(core::SceneCore& core, const std::string& scene,
                                              const std::vector<engine::ViewResult>& views,
                                              const std::vector<double>& score) {
  engine::BatchEvaluator evaluate = [&](std::span<const engine::Pose> poses)
      -> engine::StatusOr<std::vector<engine::ViewResult>> {
    VOPT_ASSIGN_OR_RETURN(auto r, core::EvaluateNow(core, scene, std::vector<engine::Pose>(poses.begin(), poses.end())));
    return std::move(r.views);
  };
  std::vector<size_t> order(views.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return score[a] > score[b]; });
  std::vector<core::ScoredView> out;
  std::vector<engine::Pose> from;
  int evaluations = 0;
  for (size_t i : order) {
    if (static_cast<int>(from.size()) == kReferenceClimbs) break;
    bool distinct = true;
    for (const auto& f : from) distinct = distinct && engine::GreatCircleAngle(f, views[i].pose) * kRad > core::kSameBasinDeg;
    if (!distinct) continue;
    from.push_back(views[i].pose);
    auto c = core::ClimbRobustScore(evaluate, core::DefaultSceneSettings().optimiser, {views[i], score[i]}, &evaluations);
    Check(c.status(), "reference climb");
    out.push_back(*c);
  }
  return out;
}

// How much the robust score of `best` changes when the camera moves by
// `deg` (8 directions: along theta, phi and the diagonals), as
// fractions of `range`: the mean absolute change and the largest drop. A
// target finer than this asks the search to tell apart views no viewer
// could, under the estimator's own noise at this image size.
struct Jitter {
  double mean_change = 0, max_drop = 0;
};
Jitter ScoreUnderJitter(core::SceneCore& core, const std::string& scene, engine::Pose best, double best_score,
                        double range, double deg) {
  const double d = deg / kRad, dt = d / std::max(0.05, std::cos(best.phi));
  std::vector<engine::Pose> poses;
  for (int a = -1; a <= 1; ++a) {
    for (int b = -1; b <= 1; ++b) {
      if (a == 0 && b == 0) continue;
      const double k = a != 0 && b != 0 ? 1 / std::sqrt(2.0) : 1.0;  // `deg` away on the diagonals too
      poses.push_back(engine::CanonicalPose({best.theta + a * k * dt, best.phi + b * k * d}));
    }
  }
  auto moved = core::EvaluateNow(core, scene, poses);
  Check(moved.status(), "jitter");
  Jitter j;
  for (double score : RobustScores(core, scene, moved->views)) {
    j.mean_change += std::abs(score - best_score) / range / poses.size();
    j.max_drop = std::max(j.max_drop, (best_score - score) / range);
  }
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  std::string engine_name = "cpu";
  bool verbose = false;
  int bins = 0, levels = 0, coarse = 0;  // 0: the defaults
  std::string binning_name, offset_name;  // empty: the scene's
  std::vector<steering_follow::Field> fields = steering_follow::ParseFields("orbiting,rigid");
  bool quick = false, sizes_given = false, images_given = false, margins_given = false, robust_given = false;
  bool robust = true;
  std::vector<double> sizes = {64, 128}, images = {64, 128}, margins = {0, 0.003, 0.01, 0.03},
                      max_turns = {60}, jitters = {0.1, 0.5}, budgets = {};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      quick = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "option %s needs a value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    if (a == "--engine") engine_name = v;
    else if (a == "--sizes") sizes = List(a, v), sizes_given = true;
    else if (a == "--images") images = List(a, v), images_given = true;
    else if (a == "--margins") margins = List(a, v), margins_given = true;
    else if (a == "--binning") (void)steering_follow::ParseBinning(v), binning_name = v;
    else if (a == "--sample-offset") (void)steering_follow::ParseSampleOffset(v), offset_name = v;
    else if (a == "--fields") fields = steering_follow::ParseFields(v);
    else if (a == "--robust") robust = v != "0", robust_given = true;
    else if (a == "--max-turns") max_turns = List(a, v);
    else if (a == "--budgets") budgets = List(a, v);
    else if (a == "--jitters") jitters = List(a, v);
    else if (a == "--verbose") verbose = v == "1";
    else if (a == "--bins") bins = std::atoi(v.c_str());
    else if (a == "--levels") levels = std::atoi(v.c_str());
    else if (a == "--coarse") coarse = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (quick) {
    if (!sizes_given) sizes = {64};
    if (!images_given) images = {64};
    if (!margins_given) margins = {core::DefaultSceneSettings().steering.switch_margin};
    if (!robust_given) robust = false;
  }
  if (!robust) jitters.clear();  // the noise floor is of the robust score
  if (coarse < 0) {
    std::fprintf(stderr, "--coarse %d: expected a positive count of scan views, or 0 for the scene's\n", coarse);
    return 2;
  }
  for (double j : jitters) {
    if (!(j >= 0 && j <= 10)) {
      std::fprintf(stderr, "--jitters %g: expected camera moves in [0, 10] degrees\n", j);
      return 2;
    }
  }
  auto kind = engine_name == "cuda" ? engine::EngineKind::kCuda : engine::EngineKind::kCpu;
  auto e = engine::CreateEngine(kind);
  if (!e.ok()) {
    std::fprintf(stderr, "engine: %s\n", e.status().message().c_str());
    return 1;
  }
  const std::string desc = (*e)->description();
  core::SceneCore core(std::move(e).value(), core::CoreOptions{});
  engine::MetricOptions metric = core::DefaultSceneSettings().view.metric;
  if (!binning_name.empty()) metric.binning = steering_follow::ParseBinning(binning_name);
  if (!offset_name.empty()) metric.sample_offset = steering_follow::ParseSampleOffset(offset_name);
  std::printf("engine: %s; %d steps of 36 deg; search scan F(%d); binning %s, sample_offset %s (estimator %s); "
              "loss: of the step's 36x18 map range\n", desc.c_str(), kSteps,
              coarse > 0 ? coarse : core::DefaultSceneSettings().optimiser.coarse_views, engine::ToString(metric.binning),
              engine::ToString(metric.sample_offset), engine::ToString(engine::EffectiveEstimator(metric)));
  const auto map_poses = engine::GridViews(36, 18);
  for (const auto& field : fields) {
    std::printf("\n### field: %s\n\n", field.name.c_str());
    std::printf("| volume | image | steering | max turn (deg) | mean loss (robust) | max loss (robust) | max loss (raw) | basin switches | ms/step | turn per step | robust loss per step (%%) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::vector<std::string> follow_rows;  // the second table's, printed after the first
    for (double nd : sizes) {
      for (double imgd : images) {
        const int n = static_cast<int>(nd), img = static_cast<int>(imgd);
        // One scene per margin, one for the cold global best, one for the map.
        std::vector<Series> series;
        std::vector<std::string> names;
        auto make = [&](const std::string& name, double margin, double max_turn = 0, double budget_ms = 0) {
          core::SceneSettings s = core::DefaultSceneSettings();
          s.view.camera.width = s.view.camera.height = img;
          if (bins > 0) s.view.metric.value_bins = bins;
          if (levels > 0) s.view.metric.colour_levels = levels;
          if (coarse > 0) s.optimiser.coarse_views = coarse;
          s.view.metric.binning = metric.binning;
          s.view.metric.sample_offset = metric.sample_offset;
          s.auto_search = core::AutoSearch::kNever;
          s.steering.switch_margin = margin;
          s.steering.max_turn_deg = max_turn;
          s.optimiser.pose_budget_ms = budget_ms;
          (void)core.DeleteScene(name);
          Check(core.CreateScene(name, s).status(), "scene " + name);
          names.push_back(name);
        };
        for (double m : margins) {
          make("m" + std::to_string(m), m);
          char b[48];
          std::snprintf(b, sizeof b, "margin %.3g", m);
          series.push_back({b});
        }
        for (double t : max_turns) {
          make("held" + std::to_string(t), core::DefaultSceneSettings().steering.switch_margin, t);
          char b[64];
          std::snprintf(b, sizeof b, "margin %.3g, max turn %.3g", core::DefaultSceneSettings().steering.switch_margin, t);
          series.push_back({b});
        }
        for (double b : budgets) {  // the default steering under a latency budget
          const core::SteeringOptions st = core::DefaultSceneSettings().steering;
          make("budget" + std::to_string(b), st.switch_margin, st.max_turn_deg, b);
          char label[80];
          std::snprintf(label, sizeof label, "margin %.3g, max turn %.3g, pose budget %.0f ms", st.switch_margin,
                        st.max_turn_deg, b);
          series.push_back({label});
        }
        make("cold", 0.01);
        series.push_back({"none (global best)"});
        std::vector<engine::Pose> previous(series.size());
        // Per step, the views seen (the map's and the answers') and their robust and raw loss.
        std::vector<std::vector<engine::Pose>> seen_pose;
        std::vector<std::vector<double>> seen_loss, seen_raw_loss;
        std::vector<std::vector<Jitter>> jitter(jitters.size());  // per jitter, per step, at the step's best
        std::vector<steering_follow::FollowSeries> follow(series.size());
        for (size_t k = 0; k < series.size(); ++k) follow[k].label = series[k].label;
        for (int step = 0; step < kSteps; ++step) {
          const engine::Volume v = field.make(n, step);
          for (const auto& name : names) {
            core::TimestepMeta meta;
            meta.step = step;
            Check(core::LandNow(core, name, v, meta).status(), "push to " + name);
          }
          auto map = core::MapNow(core, names.back(), map_poses);
          Check(map.status(), "map");
          double lo = 1e300, raw_best = -1e300;
          for (const auto& x : map->map.views) {
            lo = std::min(lo, x.mi.mi_bits);
            raw_best = std::max(raw_best, x.mi.mi_bits);
          }
          const double map_hi = raw_best;  // before the answers raise it
          std::vector<core::BestViewReply> answers;
          for (size_t k = 0; k < series.size(); ++k) {
            core::BestViewQuery q;
            q.warm_start = k + 1 < series.size();
            auto r = core::BestViewNow(core, names[k], q);
            if (!r.ok()) {
              std::fprintf(stderr, "%s\n", r.status().message().c_str());
              return 1;
            }
            raw_best = std::max({raw_best, r->best.mi.mi_bits, r->move.global_bits, r->answer.search.best.mi.mi_bits});
            answers.push_back(std::move(r).value());
          }
          // Robust scores: every view of the map and every answer.
          std::vector<engine::ViewResult> centres = map->map.views;
          for (const auto& r : answers) centres.push_back(r.best);
          std::vector<double> score = robust ? RobustScores(core, names.back(), centres) : std::vector<double>(centres.size(), 0.0);
          // The reference's own climbs, so that the best is the field's and
          // not only what the series happened to see (answers stay last).
          std::vector<engine::ViewResult> climbed_views;
          std::vector<double> climbed_scores;
          for (const auto& c : robust ? ReferenceClimbs(core, names.back(), centres, score) : std::vector<core::ScoredView>{}) {
            climbed_views.push_back(c.view);
            climbed_scores.push_back(c.score);
            raw_best = std::max(raw_best, c.view.mi.mi_bits);  // a view seen, so the raw best too
          }
          const size_t after_map = map->map.views.size();
          centres.insert(centres.begin() + after_map, climbed_views.begin(), climbed_views.end());
          score.insert(score.begin() + after_map, climbed_scores.begin(), climbed_scores.end());
          const size_t at_best = std::max_element(score.begin(), score.end()) - score.begin();
          const double robust_best = score[at_best];
          const double range = std::max(1e-12, robust_best - lo), raw_range = std::max(1e-12, raw_best - lo);
          for (size_t k = 0; k < jitters.size(); ++k) {
            jitter[k].push_back(ScoreUnderJitter(core, names.back(), centres[at_best].pose, robust_best, range, jitters[k]));
          }
          seen_pose.emplace_back();
          seen_loss.emplace_back();
          seen_raw_loss.emplace_back();
          for (size_t i = 0; i < centres.size(); ++i) {
            seen_pose.back().push_back(centres[i].pose);
            seen_loss.back().push_back(std::max(0.0, robust_best - score[i]) / range);
            seen_raw_loss.back().push_back((raw_best - centres[i].mi.mi_bits) / raw_range);
          }
          for (size_t k = 0; k < series.size(); ++k) {
            const auto& r = answers[k];
            Series& s = series[k];
            const size_t at = centres.size() - series.size() + k;  // r.best among the views seen
            const double own = score[at];
            s.turn.push_back(step == 0 ? 0 : engine::GreatCircleAngle(previous[k], r.pose) * kRad);
            s.loss.push_back(seen_loss.back()[at]);
            s.robust = robust;
            s.raw_loss.push_back(seen_raw_loss.back()[at]);
            s.switches += r.move.switched_basin ? 1 : 0;
            s.ms += r.engine_ms;
            previous[k] = r.pose;
            follow[k].Add(r.pose, r.best.mi.mi_bits, map_hi, lo);
            if (verbose) {
              std::fprintf(stderr, "%s step %d: theta %.1f phi %.1f mi %.4f score %.4f (best score %.4f, best raw %.4f, lo %.4f) %s\n",
                           s.label.c_str(), step, r.pose.theta * kRad, r.pose.phi * kRad, r.best.mi.mi_bits, own,
                           robust_best, raw_best, lo, r.move.reason.c_str());
            }
          }
        }
        for (const auto& s : series) Report(n, img, s);
        for (const auto& f : follow) follow_rows.push_back(steering_follow::Row(n, img, f, kTargetTurnDeg, kTargetLoss));
        for (size_t k = 0; k < jitters.size(); ++k) {
          double mean = 0, drop = 0;
          std::string per_step;
          char b[32];
          for (const auto& j : jitter[k]) {
            mean += j.mean_change / jitter[k].size();
            drop = std::max(drop, j.max_drop);
            std::snprintf(b, sizeof b, "%s%.1f", per_step.empty() ? "" : " ", 100 * j.max_drop);
            per_step += b;
          }
          std::printf("| %d^3 | %d^2 | the step's best moved %.1f deg (noise floor) | – | %.2f%% (mean change) | %.2f%% (largest drop) | – | – | – | – | %s |\n",
                      n, img, jitters[k], 100 * mean, 100 * drop, per_step.c_str());
        }
        // The frontier: the best paths over the views seen, under each target.
        auto report_path = [&](const std::string& label, const std::vector<size_t>& path) {
          if (path.empty()) return;  // none: LeastBound's upper bound always has one
          Series s{label};
          s.steered = false;
          for (size_t k = 0; k < path.size(); ++k) {
            s.turn.push_back(k == 0 ? 0 : engine::GreatCircleAngle(seen_pose[k - 1][path[k - 1]], seen_pose[k][path[k]]) * kRad);
            s.loss.push_back(seen_loss[k][path[k]]);
            s.raw_loss.push_back(seen_raw_loss[k][path[k]]);
          }
          Report(n, img, s);
        };
        if (!robust) continue;  // the frontier is of the robust loss
        char b[96];
        std::snprintf(b, sizeof b, "step by step, the best seen view within %.0f of the last", kTargetTurnDeg);
        report_path(b, GreedyPath(seen_pose, seen_loss, kTargetTurnDeg));
        std::snprintf(b, sizeof b, "best path over the views seen, turns <= %.0f", kTargetTurnDeg);
        report_path(b, LeastBound(0.0, 2.0, [&](double l) { return BestPath(seen_pose, seen_loss, l, kTargetTurnDeg); }));
        std::snprintf(b, sizeof b, "best path over the views seen, loss <= %.0f%%", 100 * kTargetLoss);
        // 181: every turn is at most 180 degrees, rounding included
        report_path(b, LeastBound(0.0, 181.0, [&](double t) { return BestPath(seen_pose, seen_loss, kTargetLoss, t); }));
      }
    }
    std::printf("\nfield %s: the restated targets (loss of the G(36,18) map's MI range; follow error: the pose against "
                "the last pose turned with the field, -36 deg in theta)\n\n", field.name.c_str());
    steering_follow::PrintHeader();
    for (const auto& row : follow_rows) std::printf("%s", row.c_str());
    std::fflush(stdout);
  }
  return 0;
}
