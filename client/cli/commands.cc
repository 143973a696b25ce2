#include "commands.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numbers>
#include <span>

#include "vopt/plot/plot.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"

namespace vopt::cli {
namespace {

using engine::Pose;
using engine::ViewResult;

Status WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) return Status(engine::StatusCode::kUnknown, "cannot write " + path);
  return Status::Ok();
}

// The fields every answer carries about where it ran.
void AddMeta(const Backend& backend, const CallMeta& meta, nlohmann::json* j) {
  (*j)["engine"] = meta.engine;
  (*j)["elapsed_ms"] = meta.elapsed_ms;
  if (meta.engine_ms) (*j)["engine_ms"] = *meta.engine_ms;
  if (meta.step) (*j)["step"] = *meta.step;
  if (backend.remote()) (*j)["scene"] = backend.scene();
}

// "metric": the answer's metric choices (binning, sample offset and the
// estimator in effect, never auto), from the scene's facts.
void AddMetricJson(const SceneFacts& facts, nlohmann::json* j) {
  (*j)["metric"] = {{"name", engine::ToString(facts.metric)},
                    {"binning", engine::ToString(facts.binning)},
                    {"sample_offset", engine::ToString(facts.sample_offset)},
                    {"estimator", engine::ToString(facts.estimator)}};
}

std::string StepSuffix(const CallMeta& meta) {
  return meta.step ? "  [step " + std::to_string(*meta.step) + "]" : "";
}

// Beside every MI of the text output: the image and the estimator it was
// measured with.
std::string Tag(const SceneFacts& f) { return MiTag(f.width, f.height, f.estimator); }

std::string RangeText(const std::pair<double, double>& r) {
  char b[96];
  std::snprintf(b, sizeof b, "[%g, %g]", r.first, r.second);
  return b;
}

// An MI range at most this wide is flat (a constant field scores exactly 0
// in every view; rounding leaves at most a few ulps).
constexpr double kFlatBits = 1e-12;

// Why every view scores the same, from what the CLI knows of the data.
std::string FlatCause(const SceneFacts& f, bool remote) {
  if (f.data_range && f.data_range->first == f.data_range->second) {
    char b[96];
    std::snprintf(b, sizeof b, "The field is constant (every value is %g).", f.data_range->first);
    return b;
  }
  std::string where = f.data_range ? " over " + RangeText(*f.data_range) : "";
  if (remote) {
    return "The field varies" + where + ", but the scene's transfer function or fixed range hides it: they are "
           "set when the scene is created (vopt push FILE --scene NAME --tf FILE --range LO:HI).";
  }
  return "The field varies" + where + ", but the transfer function (" + f.tf_source + ")" +
         (f.fixed_range ? " or --range " + RangeText(*f.value_range) : std::string()) +
         " hides it: check --tf and --range.";
}

std::string FlatWarning(const std::string& what, double bits, const SceneFacts& f, bool remote) {
  char b[256];
  std::snprintf(b, sizeof b, "the MI landscape is flat: %s scored %.6g bits, so the pose is arbitrary. ", what.c_str(),
                bits);
  return b + FlatCause(f, remote);
}

// Whether a search saw a flat landscape: the MI range of the views it saw
// is 0 (a warm steering move's range, else the views returned), or, under
// maximize, its best view scores 0 bits.
bool FlatSearch(const engine::BestViewResult& s, const std::optional<core::SteeringMove>& move, bool maximize) {
  bool flat = false;
  if (move && move->warm && move->searched) {
    flat = move->range_bits <= kFlatBits;
  } else if (!s.views.empty()) {
    double lo = s.views[0].mi.mi_bits, hi = lo;
    for (const auto& v : s.views) {
      lo = std::min(lo, v.mi.mi_bits);
      hi = std::max(hi, v.mi.mi_bits);
    }
    flat = hi - lo <= kFlatBits;
  }
  return flat || (maximize && s.best.mi.mi_bits <= kFlatBits);
}

// Fewer than this share of the ray samples visible: the transfer function
// hides most of the data.
constexpr double kFewVisible = 0.01;

// The warning when fewer than 1 % of the ray samples of `views` are
// visible (opacity above 0), saying which option to change; empty when
// they are not, or when it cannot be told (count all counts every sample,
// early ray termination skips samples behind opaque ones).
std::string HiddenDataWarning(std::span<const engine::ViewResult> views, const std::string& which,
                              const SceneFacts& f, bool remote) {
  if (f.count != engine::CountMode::kVisible || f.ert > 0) return "";
  double visible = 0, all = 0;
  for (const auto& v : views) {
    visible += static_cast<double>(v.mi.samples);
    all += static_cast<double>(v.samples_marched + v.samples_skipped);
  }
  if (all <= 0 || visible >= kFewVisible * all) return "";
  char b[160];
  std::snprintf(b, sizeof b, "only %.2f%% of the ray samples of %s are visible (opacity above 0): ",
                100.0 * visible / all, which.c_str());
  const std::string range = f.value_range ? " " + RangeText(*f.value_range) : "";
  if (remote) {
    return b + std::string("the scene's transfer function is transparent over most of its value range") + range +
           ", so faint data is not seen: give the scene a transfer function with opacity at the low values, or a "
           "fixed range around the data to see, when it is created (vopt push FILE --scene NAME --tf FILE --range "
           "LO:HI)";
  }
  if (f.tf_source == "built-in") {
    return b + std::string("the built-in transfer function is transparent below 15% of the value range") + range +
           ", so faint data (a thin gas, a low-density cloud) is not seen: give --tf FILE with opacity at the low "
           "values, or --range LO:HI around the values to see";
  }
  return b + std::string("the transfer function ") + f.tf_source + " is transparent over most of the value range" +
         range + ": give its low values opacity, or --range LO:HI around the values to see";
}

// What "not converged" means and what to change, from the options that
// ran: the Nelder-Mead run that found the best view stopped before its
// simplex shrank below tol_deg, because the search's budget (max_evals) was
// spent, or because the run hit its own cap (evals_per_start, polish_evals)
// or was pruned (prune_rounds).
std::string NotConvergedNote(const engine::BestViewResult& s, const std::optional<engine::OptimiserOptions>& o) {
  if (!o) {
    return "not converged: the Nelder-Mead run that found the best view stopped before its simplex shrank below "
           "--tol (its budget ran out); the pose is the best view evaluated. Raise --max-evals or "
           "--evals-per-start, or loosen --tol.";
  }
  const int search = s.evaluations - s.scan_evaluations;
  char tol[64];
  std::snprintf(tol, sizeof tol, "%g", o->tol_deg);
  std::string why, change;
  // A step takes up to 2 evaluations: fewer left and the runs stop.
  if (o->max_evals - search < 3) {
    why = "the search's budget is spent (" + std::to_string(search) + " of --max-evals " +
          std::to_string(o->max_evals) + " evaluations after the scan)";
    change = "raise --max-evals (e.g. " + std::to_string(2 * o->max_evals) + ")";
    if (o->evals_per_start > 0) change += " or --evals-per-start (now " + std::to_string(o->evals_per_start) + ")";
  } else {
    std::string caps;
    if (o->evals_per_start > 0) caps += "--evals-per-start " + std::to_string(o->evals_per_start) + " per start";
    if (o->polish_evals > 0) caps += (caps.empty() ? "" : ", ") + std::string("--polish ") +
                                     std::to_string(o->polish_evals) + " for the final run";
    why = "only " + std::to_string(search) + " of --max-evals " + std::to_string(o->max_evals) +
          " evaluations were used, so the run hit its own budget" + (caps.empty() ? "" : " (" + caps + ")") +
          (o->prune_rounds > 0 ? " or was pruned (--prune-rounds " + std::to_string(o->prune_rounds) + ")" : "");
    change = o->evals_per_start > 0 ? "raise --evals-per-start (0: no cap)" : "raise --polish";
    if (o->prune_rounds > 0) change += ", turn pruning off (--prune-rounds 0)";
  }
  return "not converged: the Nelder-Mead run that found the best view stopped before its simplex spanned less than "
         "--tol " + std::string(tol) + " deg: " + why + ". The pose is the best view evaluated, not a located "
         "maximum; for a converged answer " + change + ", or loosen --tol.";
}

bool Maximize(const std::optional<engine::OptimiserOptions>& o) {
  return !o || o->objective == engine::Objective::kMaximize;
}

// ---- The pictures' annotations (render --png, best --png, the top views'
// contact sheet): plot::AnnotateView over the engine's render.

// What a score measures (docs/spec.md §5 "Other metrics"): "mi", or the
// other metric's name; a search's, from its effective options.
std::string MetricName(engine::ViewMetric m) {
  return m == engine::ViewMetric::kDataColourMi ? "mi" : engine::ToString(m);
}
engine::ViewMetric MetricOf(const std::optional<engine::OptimiserOptions>& o) {
  return o ? o->metric : engine::ViewMetric::kDataColourMi;
}
std::string ScoreName(const std::optional<engine::OptimiserOptions>& o) { return MetricName(MetricOf(o)); }

// The score's unit and tag: "bits [256x256 plugin]" for the MI, "bits
// [256x256]" for another entropy, "[256x256]" for dds (a fraction).
std::string Unit(engine::ViewMetric m, const SceneFacts& facts) {
  if (m == engine::ViewMetric::kDataColourMi) return "bits " + Tag(facts);
  const std::string image = "[" + std::to_string(facts.width) + "x" + std::to_string(facts.height) + "]";
  return m == engine::ViewMetric::kDds ? image : "bits " + image;
}
std::string Unit(const std::optional<engine::OptimiserOptions>& o, const SceneFacts& facts) {
  return Unit(MetricOf(o), facts);
}

// A score as a picture's title gives it: "mi 3.1234 bits", "dds 0.1234".
std::string ScoreText(engine::ViewMetric metric, double value) {
  char b[64];
  std::snprintf(b, sizeof b, " %.4f", value);
  return MetricName(metric) + b + (metric == engine::ViewMetric::kDds ? "" : " bits");
}

// "NAME · step N · θ 30.0° φ 20.0° · SCORE": the file's name without its
// folder, the step where known; the score's image where the picture has
// another size than the image the score was measured at.
std::string PictureTitle(const SceneFacts& facts, std::optional<int64_t> step, Pose pose, const std::string& score,
                         int width, int height) {
  std::string name = facts.name;
  if (const auto slash = name.find_last_of('/'); slash != std::string::npos && slash + 1 < name.size()) {
    name = name.substr(slash + 1);
  }
  char angles[96];
  std::snprintf(angles, sizeof angles, "θ %.1f° φ %.1f°", pose.theta * 180.0 / std::numbers::pi,
                pose.phi * 180.0 / std::numbers::pi);
  std::string t = name + (step ? " · step " + std::to_string(*step) : std::string()) + " · " + angles;
  if (!score.empty()) {
    t += " · " + score;
    if (width != facts.width || height != facts.height) {
      t += " at " + std::to_string(facts.width) + "×" + std::to_string(facts.height);
    }
  }
  return t;
}

// The transfer function's colour bar over the value range in use.
plot::TfBar ColourBar(const SceneFacts& facts) {
  plot::TfBar bar;
  if (facts.tf) {
    if (auto built = engine::BuildTransferFunction(*facts.tf); built.ok()) bar.table = std::move(built->table);
  }
  bar.range = facts.value_range;
  return bar;
}

// The annotations of a view rendered with `camera`: the volume box in world
// coordinates is the focal point (o + c, docs/spec.md §2) -/+ half its
// extent (n - 1) s; no camera: no outline and no triad.
plot::ViewAnnotation Annotation(const SceneFacts& facts, const std::optional<engine::CameraTerms>& camera,
                                bool bar) {
  plot::ViewAnnotation a;
  a.camera = camera;
  if (camera && facts.dims) {
    std::array<std::array<double, 3>, 2> box{};
    for (int k = 0; k < 3; ++k) {
      const double half = 0.5 * ((*facts.dims)[k] - 1) * facts.spacing[k];
      box[0][k] = camera->focal_point[k] - half;
      box[1][k] = camera->focal_point[k] + half;
    }
    a.box = box;
  }
  if (bar) a.bar = ColourBar(facts);
  return a;
}

// A render's PNG bytes decoded and annotated, titled by `title_of` (given
// the picture's size; none: no title).
StatusOr<engine::Image> Annotated(const std::vector<uint8_t>& png, plot::ViewAnnotation a, const std::string& what,
                                  const std::function<std::string(int, int)>& title_of) {
  VOPT_ASSIGN_OR_RETURN(engine::Image image, engine::DecodePng(png, what));
  if (title_of) a.title = title_of(image.width, image.height);
  return plot::AnnotateView(image, a);
}

}  // namespace

std::string FactsTitle(const SceneFacts& facts) {
  std::string t = facts.name;
  if (facts.step) t += " · step " + std::to_string(*facts.step);
  t += " · " + std::to_string(facts.width) + "×" + std::to_string(facts.height) + " · " +
       engine::ToString(facts.estimator);
  // The estimator options only where they are not the defaults.
  const engine::MetricOptions defaults;
  if (facts.binning != defaults.binning) t += std::string(" · ") + engine::ToString(facts.binning) + " binning";
  if (facts.sample_offset != defaults.sample_offset) {
    t += std::string(" · ") + engine::ToString(facts.sample_offset) + " offsets";
  }
  return t;
}

engine::Image MapPicture(const MapReply& map, const engine::BestViewResult* search, const SceneFacts& facts) {
  using plot::MarkerRole;
  const auto& views = map.map.views;
  const auto& r = map.map.ranking;
  std::vector<plot::MapPoint> pts;
  for (const auto& v : views) pts.push_back({v.pose.theta, v.pose.phi, v.mi.mi_bits});
  std::vector<plot::MapMarker> marks = {
      plot::RoleMarker(MarkerRole::kBestOfMap, views[r.best].pose.theta, views[r.best].pose.phi),
      plot::RoleMarker(MarkerRole::kMedian, views[r.median].pose.theta, views[r.median].pose.phi),
      plot::RoleMarker(MarkerRole::kWorst, views[r.worst].pose.theta, views[r.worst].pose.phi)};
  std::vector<std::pair<double, double>> path;
  if (search != nullptr) {
    marks.push_back(plot::RoleMarker(MarkerRole::kSearchAnswer, search->pose.theta, search->pose.phi));
    for (const Pose& p : engine::SearchPath(*search)) path.emplace_back(p.theta, p.phi);
  }
  plot::SphereMapStyle style;
  style.title = "MI sphere map (" + map.set_name + " " + map.label + ") · " + FactsTitle(facts);
  return plot::DrawSphereMap(pts, marks, path, style);
}

int RunEval(Backend& backend, const Output& out, Pose pose) {
  CallMeta meta;
  auto r = backend.Evaluate(std::span<const Pose>(&pose, 1), &meta);
  if (!r.ok()) return out.Fail(r.status());
  const ViewResult& v = (*r)[0];
  auto facts = backend.Facts();
  if (!facts.ok()) return out.Fail(facts.status());
  if (out.json()) {
    auto j = ViewJson(v);
    out.AddDegreesJson(v.pose, &j);
    AddMeta(backend, meta, &j);
    AddMetricJson(*facts, &j);
    out.Print(j);
  } else {
    std::printf("%s  %s %.6f %s (plug-in mi %.6f)  H(X) %.4f H(Y) %.4f  samples %llu%s%s\n",
                out.PoseText(v.pose).c_str(), MetricName(facts->metric).c_str(), v.mi.mi_bits,
                Unit(facts->metric, *facts).c_str(), v.mi.mi_plugin_bits, v.mi.h_x_bits,
                v.mi.h_y_bits, static_cast<unsigned long long>(v.mi.samples), v.mi.empty ? "  (empty view)" : "",
                StepSuffix(meta).c_str());
  }
  if (facts->data_range && facts->data_range->first == facts->data_range->second) {
    out.Warn(FlatCause(*facts, backend.remote()) + " Every view scores 0 bits.");
  }
  if (auto w = HiddenDataWarning(*r, "this view", *facts, backend.remote()); !w.empty()) out.Warn(w);
  return 0;
}

namespace {

// Whether the answer shows its best distinct views: more than one found, or more asked for.
bool ShowsTop(const BestReply& reply) {
  return reply.search.top_views.size() > 1 || (reply.effective && reply.effective->top > 1);
}

// The best distinct views (--top), best first.
void PrintTopViews(const Output& out, const engine::BestViewResult& s, const std::optional<engine::OptimiserOptions>& o,
                   const SceneFacts& facts) {
  const std::string apart = o ? " at least " + engine::NumberText(o->min_separation_deg, 6) + " deg apart" : "";
  std::printf("top %zu distinct views%s:\n", s.top_views.size(), apart.c_str());
  for (size_t i = 0; i < s.top_views.size(); ++i) {
    const engine::ViewResult& v = s.top_views[i];
    const double from = engine::GreatCircleAngle(s.top_views[0].pose, v.pose) * 180.0 / std::numbers::pi;
    std::printf("  %zu. %s  %s %.6f %s  %.1f deg from the best\n", i + 1, out.PoseText(v.pose).c_str(),
                ScoreName(o).c_str(), v.mi.mi_bits, Unit(o, facts).c_str(), from);
  }
  if (o && static_cast<int>(s.top_views.size()) < o->top) {
    std::printf("%d asked: the search's runs end closer than that (more --starts, or a smaller --min-separation)\n",
                o->top);
  }
}

// The contact sheet of the best distinct views (--top with --png): each
// rendered at the picture's size (0: the scene's image), captioned with
// its rank, pose and MI; annotated unless plain (each tile its box outline
// and triad, the sheet one colour bar).
Status WriteTopSheet(Backend& backend, const engine::BestViewResult& s, const SceneFacts& facts,
                     const std::optional<engine::OptimiserOptions>& o, const std::string& png,
                     const PictureOptions& picture) {
  std::vector<plot::SheetTile> tiles;
  for (size_t i = 0; i < s.top_views.size(); ++i) {
    Pose pose = s.top_views[i].pose;
    CallMeta meta;
    VOPT_ASSIGN_OR_RETURN(auto bytes, backend.RenderPng(&pose, picture.width, picture.height, false, picture.transparent, &meta));
    const std::string what = "the render of top view " + std::to_string(i + 1);
    VOPT_ASSIGN_OR_RETURN(engine::Image image, picture.plain ? engine::DecodePng(bytes, what)
                                                             : Annotated(bytes, Annotation(facts, meta.camera, false),
                                                                         what, nullptr));
    char caption[160];
    std::snprintf(caption, sizeof caption, "%zu. θ %.1f° φ %.1f° · %s %.4f%s", i + 1,
                  s.top_views[i].pose.theta * 180.0 / std::numbers::pi, s.top_views[i].pose.phi * 180.0 / std::numbers::pi,
                  ScoreName(o).c_str(), s.top_views[i].mi.mi_bits,
                  MetricOf(o) == engine::ViewMetric::kDds ? "" : " bits");
    tiles.push_back({std::move(image), caption});
  }
  plot::SheetStyle style;
  style.title = "top " + std::to_string(tiles.size()) + " views" +
                (o ? " ≥ " + engine::NumberText(o->min_separation_deg, 6) + "° apart" : std::string()) + " · " +
                FactsTitle(facts);
  if (!picture.plain) style.bar = ColourBar(facts);
  return engine::WritePng(png, plot::DrawContactSheet(tiles, style));
}

// The best view's JSON (vopt best --json).
nlohmann::json BestJson(const Backend& backend, const Output& out, const BestQuery& query, const BestReply& reply,
                        const SceneFacts& facts, bool flat) {
  const engine::BestViewResult& s = reply.search;
  nlohmann::json views = nlohmann::json::array();
  for (const auto& v : s.views) views.push_back(PoseMiJson(v));
  nlohmann::json j = {{"theta", s.pose.theta},   {"phi", s.pose.phi},         {"mi_bits", s.best.mi.mi_bits},
                      {"evaluations", s.evaluations}, {"scan_evaluations", s.scan_evaluations},
                      {"launches", s.batches},   {"starts", s.starts},      {"converged", s.converged}, {"views", views},
                      {"flat_landscape", flat}, {"budget_limited", s.budget_limited}};
  out.AddDegreesJson(s.pose, &j);
  AddCameraJson(s.best.camera, &j);
  if (backend.remote()) j["warm_started"] = reply.warm_started;
  AddMoveJson(reply.move, &j);
  AddConfidenceJson(s.noise_bits, s.margin_bits, &j);
  AddMeta(backend, reply.meta, &j);
  AddMetricJson(facts, &j);
  if (reply.effective) j["metric"]["name"] = engine::ToString(reply.effective->metric);  // the query's
  if (reply.regret) {
    const RegretReport& g = *reply.regret;
    j["regret_bits"] = g.regret.bits;
    // JSON has no infinity: a zero-range sphere with positive regret gives null.
    j["regret_fraction"] = std::isfinite(g.regret.fraction) ? nlohmann::json(g.regret.fraction) : nlohmann::json();
    j["angle_deg"] = g.regret.angle_deg;
    j["reference_theta"] = g.reference_pose.theta;
    j["reference_phi"] = g.reference_pose.phi;
    j["reference_mi_bits"] = g.reference_bits;
    j["reference_min_bits"] = g.min_bits;
    j["reference_max_bits"] = g.max_bits;
    j["reference_views"] = g.scan_views;
    j["reference_evaluations"] = g.evaluations;
  }
  if (reply.setting) {
    const RegretReport& g = *reply.setting;
    const engine::ReferenceOptions& r = *query.reference;
    j["setting_error"] = {
        {"bits", g.regret.bits},
        {"fraction", std::isfinite(g.regret.fraction) ? nlohmann::json(g.regret.fraction) : nlohmann::json()},
        {"angle_deg", g.regret.angle_deg},
        {"returned_mi_bits", g.returned_bits},
        {"reference_theta", g.reference_pose.theta},
        {"reference_phi", g.reference_pose.phi},
        {"reference_mi_bits", g.reference_bits},
        {"reference_min_bits", g.min_bits},
        {"reference_max_bits", g.max_bits},
        {"reference_evaluations", g.evaluations},
        {"width", r.setting_width},
        {"height", r.setting_height},
        {"step_factor", r.setting_step_factor}};
  }
  if (ShowsTop(reply)) {
    nlohmann::json top = nlohmann::json::array();
    for (const auto& v : s.top_views) {
      nlohmann::json t = PoseMiJson(v);
      out.AddDegreesJson(v.pose, &t);
      AddCameraJson(v.camera, &t);
      top.push_back(t);
    }
    j["top_views"] = top;
  }
  return j;
}

// The best view as text.
void PrintBest(const Output& out, const BestQuery& query, const BestReply& reply, const SceneFacts& facts) {
  const engine::BestViewResult& s = reply.search;
  std::printf("best view %s  %s %.6f %s  (%d evaluations: %d scan + %d search, %d starts, %s%s, "
              "%.0f ms)%s\n",
              out.PoseText(s.pose).c_str(), ScoreName(reply.effective).c_str(), s.best.mi.mi_bits,
              Unit(reply.effective, facts).c_str(), s.evaluations,
              s.scan_evaluations, s.evaluations - s.scan_evaluations, s.starts,
              s.converged ? "converged" : "not converged", reply.warm_started ? ", warm-started" : "",
              reply.meta.elapsed_ms, StepSuffix(reply.meta).c_str());
  if (s.budget_limited) {
    const std::string ms = reply.effective ? engine::NumberText(reply.effective->pose_budget_ms, 6) + " ms " : "";
    std::printf("pose budget %sspent: the best view after %d evaluations (--pose-budget)\n", ms.c_str(),
                s.evaluations);
  } else if (!s.converged) {
    std::printf("%s\n", NotConvergedNote(s, reply.effective).c_str());
  }
  // How sure the answer is (docs/spec.md §6): views closer in MI than the
  // noise are a tie at this image; a margin below it leaves the basin open.
  if (s.margin_bits) {
    const bool open = *s.margin_bits < s.noise_bits;
    std::printf("noise %.6f bits, margin %.6f bits over the best view a basin away%s\n", s.noise_bits,
                *s.margin_bits, open ? " (below the noise: the best basin is not decided)" : "");
  } else {
    std::printf("noise %.6f bits, no margin (no view evaluated a basin away)\n", s.noise_bits);
  }
  if (reply.regret) {
    const RegretReport& g = *reply.regret;
    std::printf("reference %s  mi %.6f bits %s  (F(%d) refined, %d evaluations)\n"
                "regret %.6f bits = %.4f%% of the sphere's range %.6f bits, %.2f deg from the reference best\n",
                out.PoseText(g.reference_pose).c_str(), g.reference_bits, Tag(facts).c_str(), g.scan_views,
                g.evaluations,
                g.regret.bits, 100.0 * g.regret.fraction, g.max_bits - g.min_bits, g.regret.angle_deg);
  }
  if (reply.setting) {
    const RegretReport& g = *reply.setting;
    const engine::ReferenceOptions& r = *query.reference;
    const std::string tag = MiTag(r.setting_width, r.setting_height, facts.estimator);
    std::printf("setting error at %dx%d, step %g: the answer has %.6f bits %s, the reference best %.6f bits %s "
                "(%s): %.6f bits = %.4f%% of that sphere's range %.6f bits\n",
                r.setting_width, r.setting_height, r.setting_step_factor, g.returned_bits, tag.c_str(),
                g.reference_bits, tag.c_str(), out.PoseText(g.reference_pose).c_str(), g.regret.bits,
                100.0 * g.regret.fraction, g.max_bits - g.min_bits);
  }
  if (ShowsTop(reply)) PrintTopViews(out, s, reply.effective, facts);
}

}  // namespace

int RunBest(Backend& backend, const Output& out, const BestQuery& query, const std::string& png,
            const PictureOptions& picture) {
  ProgressBar bar(query.reference ? "best view + reference scan" : "best view", out);
  BestQuery q = query;
  q.progress = [&](size_t done, size_t total) { bar.Update(done, total); };
  auto b = backend.BestView(q);
  if (!b.ok()) return out.Fail(b.status());
  const engine::BestViewResult& s = b->search;
  auto facts = backend.Facts();
  if (!facts.ok()) return out.Fail(facts.status());
  if (!png.empty() && s.top_views.size() > 1) {
    if (Status st = WriteTopSheet(backend, s, *facts, b->effective, png, picture); !st.ok()) return out.Fail(st);
  } else if (!png.empty()) {
    Pose pose = s.pose;
    CallMeta render_meta;
    auto bytes = backend.RenderPng(&pose, picture.width, picture.height, false, picture.transparent, &render_meta);
    if (!bytes.ok()) return out.Fail(bytes.status());
    if (picture.plain) {
      if (auto st = WriteBytes(png, *bytes); !st.ok()) return out.Fail(st);
    } else {
      const engine::ViewMetric metric = b->effective ? b->effective->metric : engine::ViewMetric::kDataColourMi;
      // The search's score, unless (remote) the render ran on another step.
      const std::string score =
          render_meta.step == b->meta.step ? ScoreText(metric, s.best.mi.mi_bits) : std::string();
      const std::optional<int64_t> step = render_meta.step ? render_meta.step : facts->step;
      auto image = Annotated(*bytes, Annotation(*facts, render_meta.camera, true), "the render of the best view",
                             [&](int w, int h) { return PictureTitle(*facts, step, pose, score, w, h); });
      if (!image.ok()) return out.Fail(image.status());
      if (auto st = engine::WritePng(png, *image); !st.ok()) return out.Fail(st);
    }
  }
  const bool flat = FlatSearch(s, b->move, Maximize(b->effective));
  if (out.json()) {
    out.Print(BestJson(backend, out, query, *b, *facts, flat));
  } else {
    PrintBest(out, query, *b, *facts);
  }
  if (flat) {
    const std::string what = s.views.empty() ? std::string("the best view the search found")
                                             : "every one of the " + std::to_string(s.views.size()) +
                                                   " views the search evaluated";
    out.Warn(FlatWarning(what, s.best.mi.mi_bits, *facts, backend.remote()));
  }
  if (auto w = HiddenDataWarning(std::span<const ViewResult>(&s.best, 1), "the best view", *facts, backend.remote());
      !w.empty()) {
    out.Warn(w);
  }
  return 0;
}

int RunMap(Backend& backend, const Output& out, const ViewSetSpec& set, const BestQuery& search,
           const std::string& png) {
  ProgressBar bar("map " + set.name, out);
  auto m = backend.Map(set, [&](size_t d, size_t n) { bar.Update(d, n); });
  if (!m.ok()) return out.Fail(m.status());
  const auto& views = m->map.views;
  const auto& r = m->map.ranking;
  std::optional<BestReply> optimised;
  if (!png.empty()) {
    auto b = backend.BestView(search);
    if (!b.ok()) return out.Fail(b.status());
    optimised = std::move(b).value();
    auto facts = backend.Facts();
    if (!facts.ok()) return out.Fail(facts.status());
    if (auto st = engine::WritePng(png, MapPicture(*m, &optimised->search, *facts)); !st.ok()) return out.Fail(st);
  }
  auto facts = backend.Facts();
  if (!facts.ok()) return out.Fail(facts.status());
  const bool flat = FlatMap(*m);
  if (out.json()) {
    nlohmann::json js = nlohmann::json::array();
    for (const auto& v : views) js.push_back(PoseMiJson(v));
    nlohmann::json j = {{m->set_name, m->label},
                        {"views", js},
                        {"best", PoseMiCameraJson(views[r.best])},
                        {"worst", PoseMiCameraJson(views[r.worst])},
                        {"median", PoseMiCameraJson(views[r.median])},
                        {"flat_landscape", flat}};
    AddMeta(backend, m->meta, &j);
    AddMetricJson(*facts, &j);
    if (optimised) {
      j["optimiser_best"] = PoseMiCameraJson(optimised->search.best);
      nlohmann::json path = nlohmann::json::array();
      for (const Pose& p : engine::SearchPath(optimised->search)) path.push_back({p.theta, p.phi});
      j["optimiser_path"] = path;
    }
    out.Print(j);
  } else {
    const std::string tag = Tag(*facts);
    std::printf("%s %s: %zu views in %.0f ms%s\n", m->set_name.c_str(), m->label.c_str(), views.size(),
                m->meta.elapsed_ms, StepSuffix(m->meta).c_str());
    for (const auto& [name, i] : {std::pair<const char*, size_t>{"best  ", r.best}, {"median", r.median},
                                  {"worst ", r.worst}}) {
      std::printf("  %s %s mi %.6f bits %s\n", name, out.PoseText(views[i].pose).c_str(), views[i].mi.mi_bits,
                  tag.c_str());
    }
  }
  WarnAboutMap(*m, *facts, backend.remote(), out);
  return 0;
}

bool FlatMap(const MapReply& map) {
  const auto& views = map.map.views;
  if (views.empty()) return false;
  const double best = views[map.map.ranking.best].mi.mi_bits, worst = views[map.map.ranking.worst].mi.mi_bits;
  return std::fabs(best - worst) <= kFlatBits || std::max(best, worst) <= kFlatBits;
}

void WarnAboutMap(const MapReply& map, const SceneFacts& facts, bool remote, const Output& out) {
  const auto& views = map.map.views;
  if (FlatMap(map)) {
    out.Warn(FlatWarning("every one of the " + std::to_string(views.size()) + " views of the map",
                         views[map.map.ranking.best].mi.mi_bits, facts, remote));
  }
  if (auto w = HiddenDataWarning(views, "the map's views", facts, remote); !w.empty()) out.Warn(w);
}

namespace {

// render's annotated picture: titled with the pose's score, from one
// evaluation at the scene's image (left out if that fails or, remote, ran
// on another step than the render).
Status WriteAnnotatedRender(Backend& backend, Pose pose, const CallMeta& meta, const std::vector<uint8_t>& bytes,
                            const std::string& png) {
  VOPT_ASSIGN_OR_RETURN(SceneFacts facts, backend.Facts());
  std::string score;
  CallMeta eval_meta;
  if (auto v = backend.Evaluate(std::span<const Pose>(&pose, 1), &eval_meta);
      v.ok() && !v->empty() && eval_meta.step == meta.step) {
    score = ScoreText(facts.metric, (*v)[0].mi.mi_bits);
  }
  const std::optional<int64_t> step = meta.step ? meta.step : facts.step;
  VOPT_ASSIGN_OR_RETURN(engine::Image image,
                        Annotated(bytes, Annotation(facts, meta.camera, true), "the render",
                                  [&](int w, int h) { return PictureTitle(facts, step, pose, score, w, h); }));
  return engine::WritePng(png, image);
}

}  // namespace

int RunRender(Backend& backend, const Output& out, Pose pose, bool use_best, const std::string& png,
              const PictureOptions& picture) {
  CallMeta meta;
  auto bytes = backend.RenderPng(&pose, picture.width, picture.height, use_best, picture.transparent, &meta);
  if (!bytes.ok()) return out.Fail(bytes.status());
  if (auto st = picture.plain ? WriteBytes(png, *bytes) : WriteAnnotatedRender(backend, pose, meta, *bytes, png); !st.ok()) {
    return out.Fail(st);
  }
  if (out.json()) {
    nlohmann::json j = {{"theta", pose.theta}, {"phi", pose.phi}, {"png", png}};
    out.AddDegreesJson(pose, &j);
    AddCameraJson(meta.camera, &j);
    AddMeta(backend, meta, &j);
    out.Print(j);
  } else {
    std::printf("wrote %s (%s)%s\n", png.c_str(), out.PoseText(pose).c_str(), StepSuffix(meta).c_str());
  }
  return 0;
}

}  // namespace vopt::cli
