#include "remote_commands.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "local_commands.h"
#include "options.h"
#include "vopt/plot/plot.h"
#include "vopt/client/client.h"
#include "vopt/engine/io.h"

namespace vopt::cli {
namespace {

using namespace engine;
using namespace plot;  // the pictures (vopt_plot)
using client::Client;

void PrintJson(const nlohmann::json& j) { std::cout << j.dump() << std::endl; }

// Boolean options of remote mode only (IsBooleanOption knows them).
bool RemoteFlag(Args& args, const std::string& name) { return args.Flag(name); }

// Options every remote command takes.
struct Remote {
  std::unique_ptr<Client> client;
  std::string scene;
  bool json = false;
  bool quiet = false;
};

StatusOr<Remote> Open(Args& args, bool need_scene) {
  Remote r;
  r.json = args.Flag("json");
  r.quiet = args.Flag("quiet");
  client::ClientOptions o;
  if (auto s = args.Value("server")) o.address = *s;
  if (o.address.empty()) {
    const char* env = std::getenv("VOPT_SERVER");
    if (env == nullptr || *env == '\0') {
      return InvalidArgument("no server: give --server ADDR or set VOPT_SERVER");
    }
    o.address = env;
  }
  if (auto f = args.Value("token-file")) o.token_file = *f;
  if (auto f = args.Value("tls-ca")) o.tls_root_cert_file = *f;
  VOPT_ASSIGN_OR_RETURN(double timeout, args.Double("timeout", 600.0));
  if (timeout <= 0) return InvalidArgument("option --timeout must be > 0 seconds");
  o.deadline = std::chrono::milliseconds(static_cast<int64_t>(timeout * 1000));
  o.push_deadline = o.deadline;
  if (need_scene) {
    auto s = args.Value("scene");
    if (!s || s->empty()) return InvalidArgument("remote mode needs --scene NAME");
    r.scene = *s;
  }
  VOPT_ASSIGN_OR_RETURN(r.client, Client::Connect(o));
  return r;
}

// Scene options only apply where a scene is created: say so instead of
// "unknown option".
Status NoSceneOptions(Args& args, const std::string& command) {
  static const char* kSceneOptions[] = {"tf", "fov", "distance", "step", "bins", "levels", "estimator", "count",
                                        "colour", "ert", "range", "nan", "sampling", "preset"};
  for (const char* o : kSceneOptions) {
    if (args.Value(o)) {
      return InvalidArgument("option --" + std::string(o) + " does not apply to remote " + command +
                             ": the scene's configuration is set when it is created (vopt push --scene NAME ...)");
    }
  }
  if (args.Flag("no-skip")) return InvalidArgument("option --no-skip does not apply to remote " + command);
  args.Value("engine");  // the server's engine decides
  return Status::Ok();
}

StatusOr<Pose> PoseArgs(Args& args) {
  auto t = args.Value("theta"), p = args.Value("phi");
  if (!t || !p) return InvalidArgument("needs --theta RAD --phi RAD");
  VOPT_ASSIGN_OR_RETURN(double theta, args.Double("theta", 0));
  VOPT_ASSIGN_OR_RETURN(double phi, args.Double("phi", 0));
  return Pose{theta, phi};
}

Status WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) return Status(StatusCode::kUnknown, "cannot write " + path);
  return Status::Ok();
}

nlohmann::json StepJson(const client::StepResult& h) {
  return {{"step", h.step}, {"theta", h.pose.theta}, {"phi", h.pose.phi}, {"mi_bits", h.mi_bits},
          {"evaluations", h.evaluations}, {"converged", h.converged}, {"elapsed_ms", h.elapsed_ms}};
}

int Push(Args& args) {
  auto r = Open(args, true);
  if (!r.ok()) return Fail(r.status().message());
  if (args.positional().size() != 1) return Fail("push needs one volume FILE");
  const std::string path = args.positional()[0];
  auto step_arg = args.Value("step");
  auto scene_args = ParseSceneArgs(args);
  if (!scene_args.ok()) return Fail(scene_args.status().message());
  auto opt = ParseOptimiserArgs(args);
  if (!opt.ok()) return Fail(opt.status().message());
  auto history = args.Int("history", 64);
  if (!history.ok()) return Fail(history.status().message());
  const bool no_auto = RemoteFlag(args, "no-auto-best");
  auto volume = ReadVolumeArgs(args, path);
  if (!volume.ok()) return Fail(volume.status().message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());

  Client& c = *r->client;
  bool created = false;
  int64_t step = 0;
  auto scene = c.GetScene(r->scene);
  if (!scene.ok() && scene.status().code() == StatusCode::kNotFound) {
    client::SceneSettings s;
    s.tf = scene_args->tf_spec;
    s.camera = scene_args->config.camera;
    s.metric = scene_args->config.metric;
    s.optimiser = *opt;
    s.optimiser.seeds.clear();
    s.history_size = *history;
    s.auto_best_view = !no_auto;
    auto made = c.CreateScene(r->scene, s);
    if (!made.ok() && made.status().code() != StatusCode::kAlreadyExists) return Fail(made.status().message());
    created = made.ok();
  } else if (!scene.ok()) {
    return Fail(scene.status().message());
  } else if (scene->has_timestep) {
    step = scene->current.step + 1;
  }
  if (step_arg) {
    auto n = args.Int("step", 0);
    if (!n.ok()) return Fail(n.status().message());
    step = *n;
  }
  ProgressBar bar("push " + r->scene, r->quiet || r->json);
  const Volume& v = *volume;
  auto pushed = c.PushTimestep(r->scene, step, v.data.data(), DataType::kF32, {v.nx, v.ny, v.nz},
                               {v.sx, v.sy, v.sz}, [&](uint64_t done, uint64_t total) { bar.Update(done, total); });
  if (!pushed.ok()) return Fail(pushed.status().message());
  const double mb_s = static_cast<double>(pushed->timestep.bytes) / 1e3 / std::max(1e-3, pushed->elapsed_ms);
  if (r->json) {
    PrintJson({{"scene", r->scene},
               {"step", step},
               {"created", created},
               {"nx", v.nx},
               {"ny", v.ny},
               {"nz", v.nz},
               {"bytes", pushed->timestep.bytes},
               {"value_min", pushed->timestep.value_min},
               {"value_max", pushed->timestep.value_max},
               {"nan_nodes", pushed->timestep.nan_nodes},
               {"server_ms", pushed->server_ms},
               {"elapsed_ms", pushed->elapsed_ms},
               {"mb_per_s", mb_s}});
  } else {
    std::printf("pushed %s step %lld to scene %s%s: %dx%dx%d, %llu bytes in %.1f ms (%.0f MB/s)\n", path.c_str(),
                static_cast<long long>(step), r->scene.c_str(), created ? " (created)" : "", v.nx, v.ny, v.nz,
                static_cast<unsigned long long>(pushed->timestep.bytes), pushed->elapsed_ms, mb_s);
  }
  return 0;
}

int Scenes(Args& args) {
  auto r = Open(args, false);
  if (!r.ok()) return Fail(r.status().message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  auto list = r->client->ListScenes();
  if (!list.ok()) return Fail(list.status().message());
  if (r->json) {
    nlohmann::json js = nlohmann::json::array();
    for (const auto& s : *list) {
      nlohmann::json j = {{"name", s.name}, {"has_timestep", s.has_timestep}, {"engine", s.engine},
                          {"width", s.settings.camera.width}, {"height", s.settings.camera.height}};
      if (s.has_timestep) {
        j["step"] = s.current.step;
        j["dims"] = {s.current.dims.nx, s.current.dims.ny, s.current.dims.nz};
        j["bytes"] = s.current.bytes;
      }
      nlohmann::json h = nlohmann::json::array();
      for (const auto& x : s.history) h.push_back(StepJson(x));
      j["history"] = h;
      js.push_back(j);
    }
    PrintJson({{"server", r->client->address()}, {"scenes", js}});
  } else {
    if (list->empty()) std::printf("no scenes on %s\n", r->client->address().c_str());
    for (const auto& s : *list) {
      std::printf("%-24s", s.name.c_str());
      if (s.has_timestep) {
        std::printf(" step %-6lld %dx%dx%d", static_cast<long long>(s.current.step), s.current.dims.nx,
                    s.current.dims.ny, s.current.dims.nz);
      } else {
        std::printf(" (no timestep)");
      }
      if (!s.history.empty()) {
        const auto& h = s.history.back();
        std::printf("  best theta %.4f phi %.4f mi %.4f (step %lld)", h.pose.theta, h.pose.phi, h.mi_bits,
                    static_cast<long long>(h.step));
      }
      std::printf("\n");
    }
  }
  return 0;
}

int Eval(Args& args) {
  auto r = Open(args, true);
  if (!r.ok()) return Fail(r.status().message());
  auto pose = PoseArgs(args);
  if (!pose.ok()) return Fail(pose.status().message());
  if (auto st = NoSceneOptions(args, "eval"); !st.ok()) return Fail(st.message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  client::CallInfo info;
  auto v = r->client->EvaluateView(r->scene, *pose, &info);
  if (!v.ok()) return Fail(v.status().message());
  if (r->json) {
    auto j = ViewJson(*v);
    j["engine"] = info.engine;
    j["elapsed_ms"] = info.elapsed_ms;
    j["engine_ms"] = info.engine_ms;
    j["step"] = info.step;
    j["scene"] = r->scene;
    PrintJson(j);
  } else {
    std::printf("theta %.6f phi %.6f  mi %.6f bits (plug-in %.6f)  H(X) %.4f H(Y) %.4f  samples %llu%s  [step %lld]\n",
                v->pose.theta, v->pose.phi, v->mi.mi_bits, v->mi.mi_plugin_bits, v->mi.h_x_bits, v->mi.h_y_bits,
                static_cast<unsigned long long>(v->mi.samples), v->mi.empty ? "  (empty view)" : "",
                static_cast<long long>(info.step));
  }
  return 0;
}

int Best(Args& args) {
  auto r = Open(args, true);
  if (!r.ok()) return Fail(r.status().message());
  const bool reference = args.Flag("reference");
  auto reference_views = args.Int("reference-views", 0);
  if (!reference_views.ok()) return Fail(reference_views.status().message());
  const bool any_opt = args.Value("starts") || args.Value("coarse") || args.Value("max-evals") ||
                       args.Value("tol") || args.Flag("minimize");
  auto from = args.Value("from");
  auto opt = ParseOptimiserArgs(args);
  if (!opt.ok()) return Fail(opt.status().message());
  const bool no_warm = RemoteFlag(args, "no-warm-start");
  auto png = args.Value("png");
  if (auto st = NoSceneOptions(args, "best"); !st.ok()) return Fail(st.message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  client::BestViewRequest req;
  if (any_opt) {
    req.options = *opt;
    req.options->seeds.clear();
  }
  if (from) req.seeds = opt->seeds;
  req.warm_start = !no_warm;
  req.reference = reference;
  req.reference_views = *reference_views;
  ProgressBar bar("best " + r->scene, r->quiet || r->json);
  if (!r->quiet && !r->json && isatty(STDERR_FILENO)) {
    req.progress = [&](int done, int total, Pose, double) { bar.Update(done, total); };
  }
  auto b = r->client->BestView(r->scene, req);
  if (!b.ok()) return Fail(b.status().message());
  if (png) {
    auto img = r->client->RenderView(r->scene, b->pose);
    if (!img.ok()) return Fail(img.status().message());
    if (auto st = WriteBytes(*png, img->png); !st.ok()) return Fail(st.message());
  }
  if (r->json) {
    nlohmann::json views = nlohmann::json::array();
    for (const auto& v : b->views) views.push_back(PoseMiJson(v));
    nlohmann::json j = {{"theta", b->pose.theta},
                        {"phi", b->pose.phi},
                        {"mi_bits", b->best.mi.mi_bits},
                        {"evaluations", b->evaluations},
                        {"starts", b->starts},
                        {"converged", b->converged},
                        {"warm_started", b->warm_started},
                        {"engine", b->info.engine},
                        {"elapsed_ms", b->info.elapsed_ms},
                        {"engine_ms", b->info.engine_ms},
                        {"step", b->info.step},
                        {"scene", r->scene},
                        {"views", views}};
    if (b->regret) {  // the same fields as local mode's --reference
      const auto& g = *b->regret;
      j["regret_bits"] = g.bits;
      j["regret_fraction"] = std::isfinite(g.fraction) ? nlohmann::json(g.fraction) : nlohmann::json();
      j["angle_deg"] = g.angle_deg;
      j["reference_theta"] = g.reference_pose.theta;
      j["reference_phi"] = g.reference_pose.phi;
      j["reference_mi_bits"] = g.reference_mi_bits;
      j["reference_min_bits"] = g.min_bits;
      j["reference_max_bits"] = g.max_bits;
      j["reference_evaluations"] = g.reference_evaluations;
    }
    PrintJson(j);
  } else {
    std::printf("best theta %.6f phi %.6f  mi %.6f bits  (%d evaluations, %d starts%s%s, %.0f ms) [step %lld]\n",
                b->pose.theta, b->pose.phi, b->best.mi.mi_bits, b->evaluations, b->starts,
                b->converged ? ", converged" : "", b->warm_started ? ", warm-started" : "", b->info.elapsed_ms,
                static_cast<long long>(b->info.step));
  }
  return 0;
}

int Map(Args& args) {
  auto r = Open(args, true);
  if (!r.ok()) return Fail(r.status().message());
  std::string set_name, label;
  auto poses = ParseViewSet(args, &set_name, &label);  // validates; the server rebuilds the same set
  if (!poses.ok()) return Fail(poses.status().message());
  auto png = args.Value("png");
  if (auto st = NoSceneOptions(args, "map"); !st.ok()) return Fail(st.message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  client::ViewSet set;
  if (set_name == "fibonacci") {
    set.kind = client::ViewSet::kFibonacci;
    set.n = std::atoi(label.c_str());
  } else {
    std::sscanf(label.c_str(), "%dx%d", &set.n_theta, &set.n_phi);
  }
  ProgressBar bar("map " + r->scene, r->quiet || r->json);
  std::function<void(int64_t, int64_t)> progress;
  if (!r->quiet && !r->json && isatty(STDERR_FILENO)) {
    progress = [&](int64_t d, int64_t t) { bar.Update(static_cast<size_t>(d), static_cast<size_t>(t)); };
  }
  auto m = r->client->MapViews(r->scene, set, progress);
  if (!m.ok()) return Fail(m.status().message());
  if (m->views.empty()) return Fail("map returned no views");
  const ViewResult& best = m->views[m->best_index];
  const ViewResult& worst = m->views[m->worst_index];
  if (png) {
    std::vector<MapPoint> pts;
    for (const auto& v : m->views) pts.push_back({v.pose.theta, v.pose.phi, v.mi.mi_bits});
    const std::vector<MapMarker> marks = {{best.pose.theta, best.pose.phi, {255, 255, 255}, kMarkerCircle},
                                          {worst.pose.theta, worst.pose.phi, {255, 64, 64}, kMarkerCross}};
    if (auto st = WritePng(*png, DrawSphereMap(pts, marks, {})); !st.ok()) return Fail(st.message());
  }
  if (r->json) {
    nlohmann::json js = nlohmann::json::array();
    for (const auto& v : m->views) js.push_back(PoseMiJson(v));
    PrintJson({{m->set_name, m->label},
               {"views", js},
               {"best", PoseMiJson(best)},
               {"worst", PoseMiJson(worst)},
               {"engine", m->info.engine},
               {"elapsed_ms", m->info.elapsed_ms},
               {"engine_ms", m->info.engine_ms},
               {"step", m->info.step},
               {"scene", r->scene}});
  } else {
    std::printf("%s %s: %zu views in %.0f ms [step %lld]\n  best  theta %.6f phi %.6f mi %.6f\n  worst theta %.6f phi %.6f mi %.6f\n",
                m->set_name.c_str(), m->label.c_str(), m->views.size(), m->info.elapsed_ms,
                static_cast<long long>(m->info.step), best.pose.theta, best.pose.phi, best.mi.mi_bits,
                worst.pose.theta, worst.pose.phi, worst.mi.mi_bits);
  }
  return 0;
}

int Render(Args& args) {
  auto r = Open(args, true);
  if (!r.ok()) return Fail(r.status().message());
  const bool use_best = RemoteFlag(args, "best");
  Pose pose;
  if (!use_best) {
    auto p = PoseArgs(args);
    if (!p.ok()) return Fail(p.status().message() + " (or --best for the scene's latest best pose)");
    pose = *p;
  }
  auto png = args.Value("png");
  if (!png) return Fail("render needs --png OUT");
  auto w = args.Int("width", 0), h = args.Int("height", 0);
  if (!w.ok()) return Fail(w.status().message());
  if (!h.ok()) return Fail(h.status().message());
  if (auto st = NoSceneOptions(args, "render"); !st.ok()) return Fail(st.message());
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  auto img = r->client->RenderView(r->scene, pose, *w, *h, use_best);
  if (!img.ok()) return Fail(img.status().message());
  if (auto st = WriteBytes(*png, img->png); !st.ok()) return Fail(st.message());
  if (r->json) {
    PrintJson({{"png", *png}, {"width", img->width}, {"height", img->height}, {"theta", img->pose.theta},
               {"phi", img->pose.phi}, {"step", img->info.step}, {"engine_ms", img->info.engine_ms},
               {"elapsed_ms", img->info.elapsed_ms}, {"scene", r->scene}});
  } else {
    std::printf("wrote %s (%dx%d, theta %.6f phi %.6f, step %lld)\n", png->c_str(), img->width, img->height,
                img->pose.theta, img->pose.phi, static_cast<long long>(img->info.step));
  }
  return 0;
}

// One line per steering pose (with --json, one JSON object per line).
int Watch(Args& args) {
  auto r = Open(args, true);
  if (!r.ok()) return Fail(r.status().message());
  auto count = args.Int("count", 0);
  if (!count.ok()) return Fail(count.status().message());
  const bool latest = RemoteFlag(args, "latest");
  if (auto st = args.CheckAllUsed(); !st.ok()) return Fail(st.message());
  int seen = 0;
  auto st = r->client->WatchBestView(
      r->scene,
      [&](const client::SteeringPose& p) {
        if (r->json) {
          PrintJson({{"scene", p.scene}, {"step", p.step}, {"theta", p.pose.theta}, {"phi", p.pose.phi},
                     {"mi_bits", p.mi_bits}, {"evaluations", p.evaluations}, {"converged", p.converged},
                     {"elapsed_ms", p.elapsed_ms}});
        } else {
          std::printf("step %lld  theta %.6f phi %.6f  mi %.6f bits  (%d evaluations, %.0f ms)\n",
                      static_cast<long long>(p.step), p.pose.theta, p.pose.phi, p.mi_bits, p.evaluations,
                      p.elapsed_ms);
          std::fflush(stdout);
        }
        ++seen;
        return *count <= 0 || seen < *count;
      },
      latest);
  if (!st.ok()) return Fail(st.message());
  return 0;
}

}  // namespace

int RunRemote(const std::string& command, const std::vector<std::string>& argv) {
  auto args = Args::Parse(argv);
  if (!args.ok()) return Fail(args.status().message());
  if (command == "push") return Push(*args);
  if (command == "scenes") return Scenes(*args);
  if (command == "watch") return Watch(*args);
  if (command == "eval") return Eval(*args);
  if (command == "best") return Best(*args);
  if (command == "map") return Map(*args);
  if (command == "render") return Render(*args);
  return Fail("unknown remote command '" + command + "'");
}

}  // namespace vopt::cli
