#include "commands.h"

#include <cmath>
#include <cstdio>
#include <fstream>

#include "vopt/plot/plot.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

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
  (*j)["metric"] = {{"binning", engine::ToString(facts.binning)},
                    {"sample_offset", engine::ToString(facts.sample_offset)},
                    {"estimator", engine::ToString(facts.estimator)}};
}

std::string StepSuffix(const CallMeta& meta) {
  return meta.step ? "  [step " + std::to_string(*meta.step) + "]" : "";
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
  if (out.json()) {
    auto facts = backend.Facts();
    if (!facts.ok()) return out.Fail(facts.status());
    auto j = ViewJson(v);
    AddMeta(backend, meta, &j);
    AddMetricJson(*facts, &j);
    out.Print(j);
  } else {
    std::printf("theta %.6f phi %.6f  mi %.6f bits (plug-in %.6f)  H(X) %.4f H(Y) %.4f  samples %llu%s%s\n",
                v.pose.theta, v.pose.phi, v.mi.mi_bits, v.mi.mi_plugin_bits, v.mi.h_x_bits, v.mi.h_y_bits,
                static_cast<unsigned long long>(v.mi.samples), v.mi.empty ? "  (empty view)" : "",
                StepSuffix(meta).c_str());
  }
  return 0;
}

int RunBest(Backend& backend, const Output& out, const BestQuery& query, const std::string& png) {
  ProgressBar bar(query.reference ? "best view + reference scan" : "best view", out);
  BestQuery q = query;
  q.progress = [&](size_t done, size_t total) { bar.Update(done, total); };
  auto b = backend.BestView(q);
  if (!b.ok()) return out.Fail(b.status());
  const engine::BestViewResult& s = b->search;
  if (!png.empty()) {
    Pose pose = s.pose;
    CallMeta render_meta;
    auto bytes = backend.RenderPng(&pose, 0, 0, false, &render_meta);
    if (!bytes.ok()) return out.Fail(bytes.status());
    if (auto st = WriteBytes(png, *bytes); !st.ok()) return out.Fail(st);
  }
  if (out.json()) {
    auto facts = backend.Facts();
    if (!facts.ok()) return out.Fail(facts.status());
    nlohmann::json views = nlohmann::json::array();
    for (const auto& v : s.views) views.push_back(PoseMiJson(v));
    nlohmann::json j = {{"theta", s.pose.theta},   {"phi", s.pose.phi},         {"mi_bits", s.best.mi.mi_bits},
                        {"evaluations", s.evaluations}, {"scan_evaluations", s.scan_evaluations},
                        {"launches", s.batches},   {"starts", s.starts},      {"converged", s.converged}, {"views", views}};
    AddCameraJson(s.best.camera, &j);
    if (backend.remote()) j["warm_started"] = b->warm_started;
    AddMoveJson(b->move, &j);
    AddConfidenceJson(s.noise_bits, s.margin_bits, &j);
    AddMeta(backend, b->meta, &j);
    AddMetricJson(*facts, &j);
    if (b->regret) {
      const RegretReport& g = *b->regret;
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
    if (b->setting) {
      const RegretReport& g = *b->setting;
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
    out.Print(j);
  } else {
    std::printf("best view theta %.6f phi %.6f  mi %.6f bits  (%d evaluations: %d scan + %d search, %d starts, %s%s, "
                "%.0f ms)%s\n",
                s.pose.theta, s.pose.phi, s.best.mi.mi_bits, s.evaluations, s.scan_evaluations,
                s.evaluations - s.scan_evaluations, s.starts, s.converged ? "converged" : "not converged",
                b->warm_started ? ", warm-started" : "", b->meta.elapsed_ms, StepSuffix(b->meta).c_str());
    // How sure the answer is (docs/spec.md §6): views closer in MI than the
    // noise are a tie at this image; a margin below it leaves the basin open.
    if (s.margin_bits) {
      const bool open = *s.margin_bits < s.noise_bits;
      std::printf("noise %.6f bits, margin %.6f bits over the best view a basin away%s\n", s.noise_bits,
                  *s.margin_bits, open ? " (below the noise: the best basin is not decided)" : "");
    } else {
      std::printf("noise %.6f bits, no margin (no view evaluated a basin away)\n", s.noise_bits);
    }
    if (b->regret) {
      const RegretReport& g = *b->regret;
      std::printf("reference theta %.6f phi %.6f  mi %.6f bits  (F(%d) refined, %d evaluations)\n"
                  "regret %.6f bits = %.4f%% of the sphere's range %.6f bits, %.2f deg from the reference best\n",
                  g.reference_pose.theta, g.reference_pose.phi, g.reference_bits, g.scan_views, g.evaluations,
                  g.regret.bits, 100.0 * g.regret.fraction, g.max_bits - g.min_bits, g.regret.angle_deg);
    }
    if (b->setting) {
      const RegretReport& g = *b->setting;
      const engine::ReferenceOptions& r = *query.reference;
      std::printf("setting error at %dx%d, step %g: the answer has %.6f bits, the reference best %.6f bits "
                  "(theta %.6f phi %.6f): %.6f bits = %.4f%% of that sphere's range %.6f bits\n",
                  r.setting_width, r.setting_height, r.setting_step_factor, g.returned_bits, g.reference_bits,
                  g.reference_pose.theta, g.reference_pose.phi, g.regret.bits, 100.0 * g.regret.fraction,
                  g.max_bits - g.min_bits);
    }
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
  if (out.json()) {
    nlohmann::json js = nlohmann::json::array();
    for (const auto& v : views) js.push_back(PoseMiJson(v));
    nlohmann::json j = {{m->set_name, m->label},
                        {"views", js},
                        {"best", PoseMiCameraJson(views[r.best])},
                        {"worst", PoseMiCameraJson(views[r.worst])},
                        {"median", PoseMiCameraJson(views[r.median])}};
    AddMeta(backend, m->meta, &j);
    auto facts = backend.Facts();
    if (!facts.ok()) return out.Fail(facts.status());
    AddMetricJson(*facts, &j);
    if (optimised) {
      j["optimiser_best"] = PoseMiCameraJson(optimised->search.best);
      nlohmann::json path = nlohmann::json::array();
      for (const Pose& p : engine::SearchPath(optimised->search)) path.push_back({p.theta, p.phi});
      j["optimiser_path"] = path;
    }
    out.Print(j);
  } else {
    std::printf("%s %s: %zu views in %.0f ms%s\n  best   theta %.6f phi %.6f mi %.6f\n"
                "  median theta %.6f phi %.6f mi %.6f\n  worst  theta %.6f phi %.6f mi %.6f\n",
                m->set_name.c_str(), m->label.c_str(), views.size(), m->meta.elapsed_ms, StepSuffix(m->meta).c_str(),
                views[r.best].pose.theta, views[r.best].pose.phi, views[r.best].mi.mi_bits,
                views[r.median].pose.theta, views[r.median].pose.phi, views[r.median].mi.mi_bits,
                views[r.worst].pose.theta, views[r.worst].pose.phi, views[r.worst].mi.mi_bits);
  }
  return 0;
}

int RunRender(Backend& backend, const Output& out, Pose pose, int width, int height, bool use_best,
              const std::string& png) {
  CallMeta meta;
  auto bytes = backend.RenderPng(&pose, width, height, use_best, &meta);
  if (!bytes.ok()) return out.Fail(bytes.status());
  if (auto st = WriteBytes(png, *bytes); !st.ok()) return out.Fail(st);
  if (out.json()) {
    nlohmann::json j = {{"theta", pose.theta}, {"phi", pose.phi}, {"png", png}};
    AddCameraJson(meta.camera, &j);
    AddMeta(backend, meta, &j);
    out.Print(j);
  } else {
    std::printf("wrote %s (theta %.6f phi %.6f)%s\n", png.c_str(), pose.theta, pose.phi, StepSuffix(meta).c_str());
  }
  return 0;
}

}  // namespace vopt::cli
