#include "local_commands.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>

#include "options.h"
#include "vopt/plot/plot.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/reference.h"
#include "vopt/engine/view_sets.h"

namespace vopt::cli {
namespace {

using namespace engine;
using namespace plot;  // the pictures (vopt_plot)
using Clock = std::chrono::steady_clock;

// Why --engine auto fell back to the CPU engine, if it did.
std::string g_engine_note;

double NowSeconds() {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// Everything a local subcommand needs: the volume resident in an engine and
// the scene's configuration.
struct LocalScene {
  std::unique_ptr<Engine> engine;
  std::shared_ptr<const ResidentVolume> volume;
  SceneArgs scene;
  bool json = false;
  bool quiet = false;
};

StatusOr<LocalScene> OpenScene(Args& args) {
  LocalScene s;
  s.json = args.Flag("json");
  s.quiet = args.Flag("quiet");
  if (args.positional().size() != 1) {
    return InvalidArgument("expected one volume FILE, got " + std::to_string(args.positional().size()) +
                           " arguments");
  }
  const std::string path = args.positional()[0];
  VOPT_ASSIGN_OR_RETURN(s.scene, ParseSceneArgs(args));
  VOPT_ASSIGN_OR_RETURN(Volume volume, ReadVolumeArgs(args, path));
  std::string note;
  VOPT_ASSIGN_OR_RETURN(s.engine, CreateEngine(s.scene.engine_kind, {}, &note));
  if (CudaCompiledIn() && !s.quiet) g_engine_note = note;
  auto uploaded = s.engine->Upload(volume, s.scene.config.metric.nan_policy);
  if (!uploaded.ok()) return uploaded.status().WithContext(path);
  s.volume = std::move(uploaded).value();
  return s;
}

StatusOr<Pose> ParsePose(Args& args) {
  Pose p;
  auto theta = args.Value("theta");
  auto phi = args.Value("phi");
  if (!theta || !phi) return InvalidArgument("options --theta RAD and --phi RAD are required");
  VOPT_ASSIGN_OR_RETURN(p.theta, args.Double("theta", 0));
  VOPT_ASSIGN_OR_RETURN(p.phi, args.Double("phi", 0));
  return p;
}

void PrintJson(const nlohmann::json& j) { std::cout << j.dump() << std::endl; }

Status WriteImage(const LocalScene& s, Pose pose, const std::string& path) {
  VOPT_ASSIGN_OR_RETURN(Image img, s.engine->Render(*s.volume, s.scene.config, pose));
  return WritePng(path, img);
}

// The optimiser's path: the views of the winning start, in evaluation order
// (the best view alone when the best is a start point of the coarse scan).
std::vector<std::pair<double, double>> OptimiserPath(const BestViewResult& b) {
  std::vector<std::pair<double, double>> path;
  int winner = -1;
  for (size_t i = 0; i < b.views.size(); ++i) {
    if (b.views[i].pose.theta == b.best.pose.theta && b.views[i].pose.phi == b.best.pose.phi) {
      winner = b.start_of_view[i];
      break;
    }
  }
  if (winner >= 0) {
    for (size_t i = 0; i < b.views.size(); ++i) {
      if (b.start_of_view[i] == winner) path.emplace_back(b.views[i].pose.theta, b.views[i].pose.phi);
    }
  } else {
    path.emplace_back(b.best.pose.theta, b.best.pose.phi);
  }
  return path;
}

struct Ranked {
  const ViewResult* best;
  const ViewResult* worst;
  const ViewResult* median;
};

Ranked RankViews(const std::vector<ViewResult>& views) {
  std::vector<size_t> order(views.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return views[a].mi.mi_bits > views[b].mi.mi_bits; });
  return {&views[order.front()], &views[order.back()], &views[order[order.size() / 2]]};
}

// The sphere map with best (white circle), worst (red cross), median (blue
// square) and the optimiser's answer (yellow circle) and path.
Image MapImage(const std::vector<ViewResult>& views, const BestViewResult& optimised) {
  const Ranked r = RankViews(views);
  std::vector<MapPoint> pts;
  for (const auto& v : views) pts.push_back({v.pose.theta, v.pose.phi, v.mi.mi_bits});
  const std::vector<MapMarker> marks = {{r.best->pose.theta, r.best->pose.phi, {255, 255, 255}, 0},
                                        {r.worst->pose.theta, r.worst->pose.phi, {255, 64, 64}, 1},
                                        {r.median->pose.theta, r.median->pose.phi, {64, 200, 255}, 2},
                                        {optimised.pose.theta, optimised.pose.phi, {255, 220, 0}, 0}};
  return DrawSphereMap(pts, marks, OptimiserPath(optimised), {});
}

int Eval(Args& args) {
  auto s = OpenScene(args);
  if (!s.ok()) return Fail(s.status().message());
  auto pose = ParsePose(args);
  if (!pose.ok()) return Fail(pose.status().message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  const auto t = Clock::now();
  auto r = s->engine->EvaluateViews(*s->volume, s->scene.config, std::span(&*pose, 1));
  if (!r.ok()) return Fail(r.status().message());
  const ViewResult& v = (*r)[0];
  if (s->json) {
    auto j = ViewJson(v);
    j["engine"] = s->engine->description();
    j["elapsed_ms"] = MsSince(t);
    PrintJson(j);
  } else {
    std::printf("theta %.6f phi %.6f  mi %.6f bits (plug-in %.6f)  H(X) %.4f H(Y) %.4f  samples %llu%s\n",
                v.pose.theta, v.pose.phi, v.mi.mi_bits, v.mi.mi_plugin_bits, v.mi.h_x_bits,
                v.mi.h_y_bits, static_cast<unsigned long long>(v.mi.samples),
                v.mi.empty ? "  (empty view)" : "");
  }
  return 0;
}

int Best(Args& args) {
  auto s = OpenScene(args);
  if (!s.ok()) return Fail(s.status().message());
  auto opts = ParseOptimiserArgs(args);
  if (!opts.ok()) return Fail(opts.status().message());
  const auto png = args.Value("png");
  const bool with_reference = args.Flag("reference");
  ReferenceOptions ref_opts;
  ref_opts.objective = opts->objective;
  {
    auto n = args.Int("reference-views", ref_opts.scan_views);
    if (!n.ok()) return Fail(n.status().message());
    ref_opts.scan_views = *n;
    auto k = args.Int("reference-starts", ref_opts.refine_starts);
    if (!k.ok()) return Fail(k.status().message());
    ref_opts.refine_starts = *k;
    if (auto st = ValidateReferenceOptions(ref_opts); !st.ok()) return Fail(st.message());
  }
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  ProgressBar bar("best view", s->quiet);
  size_t done = 0;
  const auto t = Clock::now();
  BatchEvaluator eval = [&](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
    auto r = s->engine->EvaluateViews(*s->volume, s->scene.config, poses);
    done += poses.size();
    bar.Update(done, static_cast<size_t>(opts->max_evals));
    return r;
  };
  auto best = FindBestView(eval, *opts);
  if (!best.ok()) return Fail(best.status().message());
  const double ms = MsSince(t);
  // The dense reference scan, under the same metric as the answer.
  std::optional<ReferenceResult> reference;
  Regret regret;
  double reference_ms = 0.0;
  if (with_reference) {
    ProgressBar ref_bar("reference scan", s->quiet);
    size_t ref_done = 0;
    const size_t ref_total = ref_opts.scan_views + ref_opts.refine_starts * (ref_opts.refine_max_evals + 1);
    BatchEvaluator ref_eval = [&](std::span<const Pose> poses) -> StatusOr<std::vector<ViewResult>> {
      EvalControl control;
      const size_t base = ref_done;
      control.progress = [&](size_t d, size_t) { ref_bar.Update(base + d, ref_total); };
      auto r = s->engine->EvaluateViews(*s->volume, s->scene.config, poses, control);
      ref_done += poses.size();
      return r;
    };
    const auto rt = Clock::now();
    auto r = ReferenceScan(ref_eval, ref_opts);
    if (!r.ok()) return Fail(r.status().WithContext("reference scan").message());
    reference_ms = MsSince(rt);
    reference = std::move(r).value();
    regret = ComputeRegret(*reference, best->pose, best->best.mi.mi_bits, opts->objective);
  }
  if (png) {
    if (auto st = WriteImage(*s, best->pose, *png); !st.ok()) return Fail(st.message());
  }
  if (s->json) {
    nlohmann::json views = nlohmann::json::array();
    for (const auto& v : best->views) views.push_back(PoseMiJson(v));
    nlohmann::json j = {{"theta", best->pose.theta},
                        {"phi", best->pose.phi},
                        {"mi_bits", best->best.mi.mi_bits},
                        {"evaluations", best->evaluations},
                        {"starts", best->starts},
                        {"converged", best->converged},
                        {"engine", s->engine->description()},
                        {"elapsed_ms", ms},
                        {"views", views}};
    if (reference) {
      j["regret_bits"] = regret.bits;
      // JSON has no infinity: a zero-range sphere with positive regret gives null.
      j["regret_fraction"] = std::isfinite(regret.fraction) ? nlohmann::json(regret.fraction) : nlohmann::json();
      j["angle_deg"] = regret.angle_deg;
      j["reference_theta"] = reference->best_pose.theta;
      j["reference_phi"] = reference->best_pose.phi;
      j["reference_mi_bits"] = reference->best_bits;
      j["reference_min_bits"] = reference->min_bits;
      j["reference_max_bits"] = reference->max_bits;
      j["reference_views"] = ref_opts.scan_views;
      j["reference_evaluations"] = reference->evaluations;
      j["reference_elapsed_ms"] = reference_ms;
    }
    PrintJson(j);
  } else {
    std::printf("best view theta %.6f phi %.6f  mi %.6f bits  (%d evaluations, %d starts, %s, %.0f ms)\n",
                best->pose.theta, best->pose.phi, best->best.mi.mi_bits, best->evaluations,
                best->starts, best->converged ? "converged" : "not converged", ms);
    if (reference) {
      std::printf("reference  theta %.6f phi %.6f  mi %.6f bits  (F(%d) + %d local searches, %d evaluations, %.0f ms)\n"
                  "regret %.6f bits = %.4f%% of the sphere's range %.6f bits, %.2f deg from the reference best\n",
                  reference->best_pose.theta, reference->best_pose.phi, reference->best_bits,
                  ref_opts.scan_views, ref_opts.refine_starts, reference->evaluations, reference_ms,
                  regret.bits, 100.0 * regret.fraction, reference->range_bits(), regret.angle_deg);
    }
  }
  return 0;
}

int Map(Args& args) {
  auto s = OpenScene(args);
  if (!s.ok()) return Fail(s.status().message());
  std::string set_name, set_label;
  auto poses = ParseViewSet(args, &set_name, &set_label);
  if (!poses.ok()) return Fail(poses.status().message());
  const auto png = args.Value("png");
  // With --png the optimiser runs too and its path is drawn on the map.
  auto opts = ParseOptimiserArgs(args);
  if (!opts.ok()) return Fail(opts.status().message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  ProgressBar bar("map " + set_label, s->quiet);
  EvalControl control;
  control.progress = [&](size_t d, size_t n) { bar.Update(d, n); };
  const auto t = Clock::now();
  auto r = s->engine->EvaluateViews(*s->volume, s->scene.config, *poses, control);
  if (!r.ok()) return Fail(r.status().message());
  const double ms = MsSince(t);
  const auto& views = *r;
  std::vector<size_t> order(views.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return views[a].mi.mi_bits > views[b].mi.mi_bits; });
  const ViewResult& best = views[order.front()];
  const ViewResult& worst = views[order.back()];
  const ViewResult& median = views[order[order.size() / 2]];
  std::optional<BestViewResult> optimised;
  if (png) {
    BatchEvaluator eval = [&](std::span<const Pose> ps) { return s->engine->EvaluateViews(*s->volume, s->scene.config, ps); };
    auto b = FindBestView(eval, *opts);
    if (!b.ok()) return Fail(b.status().message());
    optimised = std::move(b).value();
    auto st = WritePng(*png, MapImage(views, *optimised));
    if (!st.ok()) return Fail(st.message());
  }
  if (s->json) {
    nlohmann::json js = nlohmann::json::array();
    for (const auto& v : views) js.push_back(PoseMiJson(v));
    nlohmann::json j = {{set_name, set_label},
                        {"views", js},
                        {"best", PoseMiJson(best)},
                        {"worst", PoseMiJson(worst)},
                        {"median", PoseMiJson(median)},
                        {"engine", s->engine->description()},
                        {"elapsed_ms", ms}};
    if (optimised) {
      j["optimiser_best"] = PoseMiJson(optimised->best);
      nlohmann::json path = nlohmann::json::array();
      for (const auto& [th, ph] : OptimiserPath(*optimised)) path.push_back({th, ph});
      j["optimiser_path"] = path;
    }
    PrintJson(j);
  } else {
    std::printf("%s %s: %zu views in %.0f ms\n  best  theta %.6f phi %.6f mi %.6f\n  worst theta %.6f phi %.6f mi %.6f\n",
                set_name.c_str(), set_label.c_str(), views.size(), ms, best.pose.theta,
                best.pose.phi, best.mi.mi_bits, worst.pose.theta, worst.pose.phi, worst.mi.mi_bits);
  }
  return 0;
}

int Render(Args& args) {
  auto s = OpenScene(args);
  if (!s.ok()) return Fail(s.status().message());
  auto pose = ParsePose(args);
  if (!pose.ok()) return Fail(pose.status().message());
  const auto png = args.Value("png");
  if (!png) return Fail("option --png OUT is required for render");
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  const auto t = Clock::now();
  if (auto st = WriteImage(*s, *pose, *png); !st.ok()) return Fail(st.message());
  if (s->json) {
    const Pose c = CanonicalPose(*pose);
    PrintJson({{"theta", c.theta}, {"phi", c.phi}, {"png", *png}, {"engine", s->engine->description()},
               {"elapsed_ms", MsSince(t)}});
  }
  return 0;
}

// vopt report FILE... --out DIR: a markdown page (DIR/index.md) with the
// sphere map of the first FILE (optimiser path drawn), its best, worst and
// median views rendered, and with several FILEs (timesteps, in order) the
// optimiser's best MI per timestep as a plot.
int Report(Args& args) {
  const bool json = args.Flag("json");
  const bool quiet = args.Flag("quiet");
  const auto out_dir = args.Value("out");
  if (!out_dir) return Fail("option --out DIR is required for report");
  const std::vector<std::string> files = args.positional();
  if (files.empty()) return Fail("expected at least one volume FILE for report");
  auto scene = ParseSceneArgs(args);
  if (!scene.ok()) return Fail(scene.status().message());
  auto opts = ParseOptimiserArgs(args);
  if (!opts.ok()) return Fail(opts.status().message());
  std::string set_name, set_label;
  auto poses = ParseViewSet(args, &set_name, &set_label);
  if (!poses.ok()) return Fail(poses.status().message());
  auto raw = ParseRawVolumeArgs(args);
  if (!raw.ok()) return Fail(raw.status().message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  std::error_code ec;
  std::filesystem::create_directories(*out_dir, ec);
  if (ec) return Fail("creating report folder " + *out_dir + ": " + ec.message());
  auto engine = CreateEngine(scene->engine_kind);
  if (!engine.ok()) return Fail(engine.status().message());
  const ViewConfig& config = scene->config;
  const auto t = Clock::now();

  struct Step {
    std::string file;
    BestViewResult best;
  };
  std::vector<Step> steps;
  std::vector<ViewResult> map;
  std::shared_ptr<const ResidentVolume> first;
  for (size_t f = 0; f < files.size(); ++f) {
    auto volume = *raw ? ReadRawVolume(files[f], **raw) : ReadVolume(files[f]);
    if (!volume.ok()) return Fail(volume.status().message());
    auto up = (*engine)->Upload(*volume, config.metric.nan_policy);
    if (!up.ok()) return Fail(up.status().WithContext(files[f]).message());
    const auto resident = std::move(up).value();
    BatchEvaluator eval = [&](std::span<const Pose> ps) { return (*engine)->EvaluateViews(*resident, config, ps); };
    auto b = FindBestView(eval, *opts);
    if (!b.ok()) return Fail(b.status().WithContext(files[f]).message());
    steps.push_back({files[f], std::move(b).value()});
    if (f == 0) {
      first = resident;
      ProgressBar bar("map " + set_label, quiet);
      EvalControl control;
      control.progress = [&](size_t d, size_t n) { bar.Update(d, n); };
      auto r = (*engine)->EvaluateViews(*resident, config, *poses, control);
      if (!r.ok()) return Fail(r.status().WithContext(files[f]).message());
      map = std::move(r).value();
    }
  }
  const std::filesystem::path dir(*out_dir);
  auto write = [&](const std::string& name, const Image& img) -> Status {
    return WritePng((dir / name).string(), img);
  };
  const Ranked ranked = RankViews(map);
  if (auto st = write("map.png", MapImage(map, steps[0].best)); !st.ok()) return Fail(st.message());
  struct Shot { const char* name; Pose pose; double mi; };
  const Shot shots[] = {{"optimiser", steps[0].best.pose, steps[0].best.best.mi.mi_bits},
                        {"best", ranked.best->pose, ranked.best->mi.mi_bits},
                        {"median", ranked.median->pose, ranked.median->mi.mi_bits},
                        {"worst", ranked.worst->pose, ranked.worst->mi.mi_bits}};
  for (const Shot& sh : shots) {
    auto img = (*engine)->Render(*first, config, sh.pose);
    if (!img.ok()) return Fail(img.status().message());
    if (auto st = write(std::string("view_") + sh.name + ".png", *img); !st.ok()) return Fail(st.message());
  }
  const bool series = steps.size() > 1;
  if (series) {
    PlotSeries ps;
    ps.label = "best mi";
    for (size_t i = 0; i < steps.size(); ++i) {
      ps.x.push_back(static_cast<double>(i));
      ps.y.push_back(steps[i].best.best.mi.mi_bits);
    }
    PlotStyle style;
    style.title = "best-view mi over time";
    style.x_label = "timestep";
    style.y_label = "mi (bits)";
    if (auto st = write("mi_over_time.png", DrawLinePlot({ps}, style)); !st.ok()) return Fail(st.message());
  }
  // The page.
  std::ofstream md(dir / "index.md");
  char line[512];
  md << "# View report: " << files[0] << (series ? " (+" + std::to_string(files.size() - 1) + " timesteps)" : "")
     << "\n\nEngine " << (*engine)->description() << "; image " << config.camera.width << "x"
     << config.camera.height << ", " << config.metric.value_bins << " value bins, " << config.metric.colour_levels
     << " colour levels, step " << config.metric.step_factor << ", estimator " << ToString(config.metric.estimator)
     << ", TF " << scene->tf_source << ".\n\n";
  md << "## Sphere map (" << set_name << " " << set_label << ")\n\n"
     << "![sphere map](map.png)\n\n"
     << "theta from -pi (left) to pi (right), phi from -pi/2 (bottom) to pi/2 (top). White circle: best view of the "
        "map; red cross: worst; blue square: median; yellow circle and white line: the optimiser's answer and the "
        "path of its winning start.\n\n";
  md << "## Views\n\n| view | theta | phi | MI (bits) | image |\n|---|---|---|---|---|\n";
  for (const Shot& sh : shots) {
    const Pose c = CanonicalPose(sh.pose);
    std::snprintf(line, sizeof line, "| %s | %.4f | %.4f | %.5f | ![%s](view_%s.png) |\n", sh.name, c.theta, c.phi,
                  sh.mi, sh.name, sh.name);
    md << line;
  }
  if (series) {
    md << "\n## MI over time\n\n![MI over time](mi_over_time.png)\n\n| step | file | theta | phi | best MI (bits) |\n|---|---|---|---|---|\n";
    for (size_t i = 0; i < steps.size(); ++i) {
      std::snprintf(line, sizeof line, "| %zu | %s | %.4f | %.4f | %.5f |\n", i, steps[i].file.c_str(),
                    steps[i].best.pose.theta, steps[i].best.pose.phi, steps[i].best.best.mi.mi_bits);
      md << line;
    }
  }
  md.close();
  if (!md) return Fail("writing " + (dir / "index.md").string() + " failed");
  const double ms = MsSince(t);
  if (json) {
    nlohmann::json ts = nlohmann::json::array();
    for (const auto& st : steps) {
      ts.push_back({{"file", st.file}, {"theta", st.best.pose.theta}, {"phi", st.best.pose.phi},
                    {"mi_bits", st.best.best.mi.mi_bits}});
    }
    PrintJson({{"page", (dir / "index.md").string()},
               {"best", PoseMiJson(*ranked.best)},
               {"worst", PoseMiJson(*ranked.worst)},
               {"median", PoseMiJson(*ranked.median)},
               {"timesteps", ts},
               {"engine", (*engine)->description()},
               {"elapsed_ms", ms}});
  } else {
    std::printf("report %s: %zu timestep(s), map %s %s, %.0f ms\n", (dir / "index.md").string().c_str(), steps.size(),
                set_name.c_str(), set_label.c_str(), ms);
  }
  return 0;
}

}  // namespace

int Fail(const std::string& message) {
  std::cerr << "vopt: " << message << std::endl;
  return 1;
}

ProgressBar::ProgressBar(std::string label, bool quiet)
    : label_(std::move(label)), enabled_(!quiet && isatty(STDERR_FILENO)), start_(NowSeconds()) {}

ProgressBar::~ProgressBar() {
  if (drawn_) std::fprintf(stderr, "\n");
}

void ProgressBar::Update(size_t done, size_t total) {
  if (!enabled_ || total == 0) return;
  const double elapsed = NowSeconds() - start_;
  if (elapsed < 1.0) return;  // only scans that take more than a second
  const double f = std::min(1.0, static_cast<double>(done) / total);
  const int width = 30, filled = static_cast<int>(f * width);
  const double eta = f > 0 ? elapsed * (1 - f) / f : 0;
  std::fprintf(stderr, "\r%s [%s%s] %zu/%zu %.0fs left ", label_.c_str(), std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), done, total, eta);
  std::fflush(stderr);
  drawn_ = true;
}

int RunLocal(const std::string& command, const std::vector<std::string>& argv) {
  auto args = Args::Parse(argv);
  if (!args.ok()) return Fail(args.status().message());
  int code;
  if (command == "eval") {
    code = Eval(*args);
  } else if (command == "best") {
    code = Best(*args);
  } else if (command == "map") {
    code = Map(*args);
  } else if (command == "render") {
    code = Render(*args);
  } else if (command == "report") {
    code = Report(*args);
  } else {
    return Fail("unknown command '" + command + "'");
  }
  // The engine fallback is logged only when the command succeeded: a
  // failure leaves exactly one line on stderr.
  if (code == 0 && !g_engine_note.empty()) std::cerr << "vopt: " << g_engine_note << "\n";
  return code;
}

}  // namespace vopt::cli
