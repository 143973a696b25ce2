#include "local_commands.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "options.h"
#include "sphere_map.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"

namespace vopt::cli {
namespace {

using namespace engine;
using Clock = std::chrono::steady_clock;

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

StatusOr<RawVolumeSpec> ParseRawSpec(Args& args, const std::string& dims) {
  RawVolumeSpec spec;
  char x1 = 0, x2 = 0, extra = 0;
  if (std::sscanf(dims.c_str(), "%d%c%d%c%d%c", &spec.nx, &x1, &spec.ny, &x2, &spec.nz, &extra) != 5 ||
      x1 != 'x' || x2 != 'x') {
    return InvalidArgument("option --dims value '" + dims + "' invalid: expected NXxNYxNZ");
  }
  auto dtype = args.Value("dtype");
  if (!dtype) return InvalidArgument("raw volume needs --dtype u8|u16|i16|i32|f32|f64 with --dims");
  VOPT_ASSIGN_OR_RETURN(spec.dtype, ParseDataType(*dtype));
  if (auto s = args.Value("spacing")) {
    double sx = 0, sy = 0, sz = 0;
    if (std::sscanf(s->c_str(), "%lf,%lf,%lf%c", &sx, &sy, &sz, &extra) != 3) {
      return InvalidArgument("option --spacing value '" + *s + "' invalid: expected SX,SY,SZ");
    }
    spec.sx = static_cast<float>(sx);
    spec.sy = static_cast<float>(sy);
    spec.sz = static_cast<float>(sz);
  }
  return spec;
}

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
  Volume volume;
  if (auto dims = args.Value("dims")) {
    VOPT_ASSIGN_OR_RETURN(auto spec, ParseRawSpec(args, *dims));
    VOPT_ASSIGN_OR_RETURN(volume, ReadRawVolume(path, spec));
  } else {
    if (args.Value("dtype") || args.Value("spacing")) {
      return InvalidArgument("options --dtype and --spacing need --dims (raw volumes only)");
    }
    VOPT_ASSIGN_OR_RETURN(volume, ReadVolume(path));
  }
  std::string note;
  VOPT_ASSIGN_OR_RETURN(s.engine, CreateEngine(s.scene.engine_kind, {}, &note));
  if (!note.empty() && CudaCompiledIn() && !s.quiet) {
    std::cerr << "vopt: " << note << "\n";
  }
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
  if (png) {
    if (auto st = WriteImage(*s, best->pose, *png); !st.ok()) return Fail(st.message());
  }
  if (s->json) {
    nlohmann::json views = nlohmann::json::array();
    for (const auto& v : best->views) views.push_back(PoseMiJson(v));
    PrintJson({{"theta", best->pose.theta},
               {"phi", best->pose.phi},
               {"mi_bits", best->best.mi.mi_bits},
               {"evaluations", best->evaluations},
               {"starts", best->starts},
               {"converged", best->converged},
               {"engine", s->engine->description()},
               {"elapsed_ms", ms},
               {"views", views}});
  } else {
    std::printf("best view theta %.6f phi %.6f  mi %.6f bits  (%d evaluations, %d starts, %s, %.0f ms)\n",
                best->pose.theta, best->pose.phi, best->best.mi.mi_bits, best->evaluations,
                best->starts, best->converged ? "converged" : "not converged", ms);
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
  if (png) {
    std::vector<MapPoint> pts;
    for (const auto& v : views) pts.push_back({v.pose.theta, v.pose.phi, v.mi.mi_bits});
    const std::vector<MapMarker> marks = {{best.pose.theta, best.pose.phi, {255, 255, 255}, 0},
                                          {worst.pose.theta, worst.pose.phi, {255, 64, 64}, 1},
                                          {median.pose.theta, median.pose.phi, {64, 200, 255}, 2}};
    const Image img = DrawSphereMap(pts, marks, {});
    if (auto st = WritePng(*png, img); !st.ok()) return Fail(st.message());
  }
  if (s->json) {
    nlohmann::json js = nlohmann::json::array();
    for (const auto& v : views) js.push_back(PoseMiJson(v));
    PrintJson({{set_name, set_label},
               {"views", js},
               {"best", PoseMiJson(best)},
               {"worst", PoseMiJson(worst)},
               {"median", PoseMiJson(median)},
               {"engine", s->engine->description()},
               {"elapsed_ms", ms}});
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
  if (command == "eval") return Eval(*args);
  if (command == "best") return Best(*args);
  if (command == "map") return Map(*args);
  if (command == "render") return Render(*args);
  return Fail("unknown command '" + command + "'");
}

}  // namespace vopt::cli
