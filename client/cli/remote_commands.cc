#include "remote_commands.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>

#include "remote_backend.h"
#include "vopt/client/client.h"
#include "vopt/engine/number_text.h"

#ifndef VOPT_SOURCE_DIR
#define VOPT_SOURCE_DIR ""  // the source tree this vopt was built from (CMake sets it)
#endif

namespace vopt::cli {
namespace {

using engine::StatusCode;

nlohmann::json StepJson(const client::StepResult& h) {
  nlohmann::json j = {{"step", h.step}, {"theta", h.pose.theta}, {"phi", h.pose.phi}, {"mi_bits", h.mi_bits},
                      {"evaluations", h.evaluations}, {"converged", h.converged}, {"elapsed_ms", h.elapsed_ms},
                      {"budget_limited", h.budget_limited}};
  AddCameraJson(h.camera, &j);
  AddMoveJson(h.move, &j);
  AddConfidenceJson(h.noise_bits, h.margin_bits, &j);
  return j;
}

// A display track's pose between two published ones (watch --rate).
void PrintTrackPose(const Output& out, const client::SteeringPose& p) {
  if (out.json()) {
    nlohmann::json j = {{"scene", p.scene}, {"step", p.step}, {"theta", p.pose.theta}, {"phi", p.pose.phi},
                        {"interpolated", true}};
    AddCameraJson(p.camera, &j);
    out.Print(j);
  } else {
    std::printf("  towards step %lld  theta %.6f phi %.6f  (interpolated)\n", static_cast<long long>(p.step),
                p.pose.theta, p.pose.phi);
    std::fflush(stdout);
  }
}

// A steering pose's landscape is flat when its search saw an MI range of 0
// (a warm move), or its view scores 0 bits (a first pose); unknown (unset)
// for a pose kept without a search. As the Python package's flat_landscape.
std::optional<bool> FlatPose(const client::StepResult& p) {
  if (p.move && !p.move->searched) return std::nullopt;
  if (p.move && p.move->warm) return p.move->range_bits <= 1e-12;
  return p.mi_bits <= 1e-12;
}

// vopt push --brick: one brick of step --timestep to the rank at --server
// (the scene exists on rank 0: scene options do not apply).
int RunPushBrick(const RemoteFlags& remote, const Output& out, const engine::Volume& v, const std::string& path,
                 const PushFlags& push) {
  client::BrickPlacement at;
  char extra = 0, x1 = 0, x2 = 0;
  if (push.brick.empty() || push.global_dims.empty()) {
    return out.Fail(engine::InvalidArgument("options --brick and --global-dims go together"));
  }
  if (std::sscanf(push.brick.c_str(), "%d,%d,%d%c", &at.x0, &at.y0, &at.z0, &extra) != 3) {
    return out.Fail(engine::InvalidArgument("option --brick value '" + engine::Printable(push.brick) +
                                            "' invalid: expected X0,Y0,Z0 (the brick's offset in the global grid)"));
  }
  if (std::sscanf(push.global_dims.c_str(), "%d%c%d%c%d%c", &at.global.nx, &x1, &at.global.ny, &x2, &at.global.nz,
                  &extra) != 5 ||
      x1 != 'x' || x2 != 'x') {
    return out.Fail(engine::InvalidArgument("option --global-dims value '" + engine::Printable(push.global_dims) +
                                            "' invalid: expected NXxNYxNZ"));
  }
  if (!push.timestep) {
    return out.Fail(engine::InvalidArgument("option --brick needs --timestep N (every rank's brick of a step "
                                            "carries the same number)"));
  }
  auto c = ConnectRemote(remote);
  if (!c.ok()) return out.Fail(c.status());
  ProgressBar bar("push " + remote.scene, out);
  auto pushed = (*c)->PushBrick(remote.scene, *push.timestep, v.data.data(), engine::DataType::kF32,
                                {v.nx, v.ny, v.nz}, at, {v.sx, v.sy, v.sz}, {v.ox, v.oy, v.oz},
                                [&](uint64_t done, uint64_t total) { bar.Update(done, total); });
  if (!pushed.ok()) return out.Fail(ExplainRemote(pushed.status(), (*c)->address(), remote.timeout));
  const auto& t = pushed->timestep;
  if (out.json()) {
    out.Print({{"scene", remote.scene},
               {"step", *push.timestep},
               {"brick", {at.x0, at.y0, at.z0, v.nx, v.ny, v.nz}},
               {"nx", t.dims.nx},
               {"ny", t.dims.ny},
               {"nz", t.dims.nz},
               {"bytes", t.bytes},
               {"server_ms", pushed->server_ms},
               {"elapsed_ms", pushed->elapsed_ms}});
  } else {
    std::printf("pushed %s as brick %dx%dx%d at %d,%d,%d of step %lld of scene %s: the step landed, %dx%dx%d, in "
                "%.1f ms\n",
                path.c_str(), v.nx, v.ny, v.nz, at.x0, at.y0, at.z0, static_cast<long long>(*push.timestep),
                remote.scene.c_str(), t.dims.nx, t.dims.ny, t.dims.nz, pushed->elapsed_ms);
  }
  return 0;
}

}  // namespace

int RunPush(const RemoteFlags& remote, const Output& out, const VolumeFlags& volume, const SceneFlags& scene_flags,
            const OptimiserFlags& optimiser, const PushFlags& push) {
  if (remote.scene.empty()) return out.Fail(engine::InvalidArgument("push needs --scene NAME"));
  if (volume.files.size() != 1) {
    return out.Fail(engine::InvalidArgument("push needs one volume FILE, got " + std::to_string(volume.files.size())));
  }
  if (push.history < 1 || push.history > 100000) {
    return out.Fail(engine::InvalidArgument("option --history value " + std::to_string(push.history) +
                                            " invalid: must be in [1, 100000]"));
  }
  auto scene_args = scene_flags.Resolve();
  if (!scene_args.ok()) return out.Fail(scene_args.status());
  auto overrides = optimiser.Overrides(scene_flags.preset);
  if (!overrides.ok()) return out.Fail(overrides.status());
  const engine::OptimiserOptions options = engine::ApplyOverrides(engine::OptimiserOptions{}, *overrides);
  if (auto st = engine::ValidateOptimiserOptions(options); !st.ok()) return out.Fail(st.WithContext("optimiser"));
  const std::string& path = volume.files[0];
  auto v = volume.Read(0);
  if (!v.ok()) return out.Fail(v.status());
  if (!push.brick.empty() || !push.global_dims.empty()) return RunPushBrick(remote, out, *v, path, push);
  auto c = ConnectRemote(remote);
  if (!c.ok()) return out.Fail(c.status());
  client::Client& cl = **c;
  const auto explain = [&](const Status& s) { return out.Fail(ExplainRemote(s, cl.address(), remote.timeout)); };
  if (!scene_flags.preset.empty()) {  // the preset's search fields are the server engine's
    auto stats = cl.GetStats();
    if (!stats.ok()) return explain(stats.status());
    overrides = optimiser.Overrides(scene_flags.preset, ServerEngineKind(*stats));
    if (!overrides.ok()) return out.Fail(overrides.status());
  }

  bool created = false;
  int64_t step = 0;
  auto scene = cl.GetScene(remote.scene);
  if (!scene.ok() && scene.status().code() == StatusCode::kNotFound) {
    client::SceneSettings s;
    s.tf = scene_args->tf_spec;
    s.camera = scene_args->config.camera;
    s.metric = scene_args->config.metric;
    s.optimiser = *overrides;  // unset: the server engine's default search
    s.history_size = push.history;
    auto when = core::ParseAutoSearch(push.no_auto_best ? "never" : push.auto_search, "--auto-search");
    if (!when.ok()) return explain(when.status());
    s.auto_search = *when;
    s.auto_budget_ms = push.auto_budget_ms;
    auto made = cl.CreateScene(remote.scene, s);
    if (!made.ok() && made.status().code() != StatusCode::kAlreadyExists) return explain(made.status());
    created = made.ok();
    if (created && !scene_args->tf_warning.empty()) out.Warn(scene_args->tf_warning);
  } else if (!scene.ok()) {
    return explain(scene.status());
  } else {
    // The same push command is typically run for every timestep: scene
    // options then describe the scene that already exists, and only apply
    // when it is created. Say so instead of applying them silently.
    const auto given = scene_flags.Given();
    if (!given.empty()) {
      out.Warn("scene " + remote.scene + " exists: " + given[0] +
               (given.size() > 1 ? " and the other scene options" : "") +
               " apply only when a scene is created; its configuration is unchanged");
    }
    if (scene->has_timestep) {
      if (scene->current.step == std::numeric_limits<int64_t>::max() && !push.timestep) {
        return out.Fail(engine::InvalidArgument("scene " + remote.scene + " is at the last timestep number " +
                                                std::to_string(scene->current.step) + ": give --timestep N"));
      }
      if (scene->current.step < std::numeric_limits<int64_t>::max()) step = scene->current.step + 1;
    }
  }
  if (push.timestep) step = *push.timestep;
  ProgressBar bar("push " + remote.scene, out);
  auto pushed = cl.PushTimestep(remote.scene, step, v->data.data(), engine::DataType::kF32, {v->nx, v->ny, v->nz},
                                {v->sx, v->sy, v->sz}, {v->ox, v->oy, v->oz}, client::PushOptions{.replace = push.replace},
                                [&](uint64_t done, uint64_t total) { bar.Update(done, total); });
  if (!pushed.ok()) return explain(pushed.status());
  const double mb_s = static_cast<double>(pushed->timestep.bytes) / 1e3 / std::max(1e-3, pushed->elapsed_ms);
  if (out.json()) {
    out.Print({{"scene", remote.scene},
               {"step", step},
               {"created", created},
               {"nx", v->nx},
               {"ny", v->ny},
               {"nz", v->nz},
               {"origin", {pushed->timestep.origin.ox, pushed->timestep.origin.oy, pushed->timestep.origin.oz}},
               {"bytes", pushed->timestep.bytes},
               {"value_min", pushed->timestep.value_min},
               {"value_max", pushed->timestep.value_max},
               {"nan_nodes", pushed->timestep.nan_nodes},
               {"server_ms", pushed->server_ms},
               {"elapsed_ms", pushed->elapsed_ms},
               {"mb_per_s", mb_s}});
  } else {
    std::printf("pushed %s as step %lld of scene %s%s: %dx%dx%d, %llu bytes in %.1f ms (%.0f MB/s)\n", path.c_str(),
                static_cast<long long>(step), remote.scene.c_str(), created ? " (created)" : "", v->nx, v->ny, v->nz,
                static_cast<unsigned long long>(pushed->timestep.bytes), pushed->elapsed_ms, mb_s);
  }
  return 0;
}

int RunFollow(const char* self, const std::vector<std::string>& args) {
  const Output out(false, false);
  // Debian's interpreter first: pyenv's or conda's cannot see Debian's
  // python3-grpcio and friends.
  const char* env = std::getenv("VOPT_PYTHON");
  const std::string python = env != nullptr && *env != '\0'              ? env
                             : access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3"
                                                                      : "python3";
  std::vector<std::string> words = {python};
  const std::string probe = "'" + python + "' -c 'import vopt.follow' >/dev/null 2>&1";
  // Without the package installed: the script of this build's source tree,
  // which finds its own package (its --help needs only the standard library).
  const std::string script = std::string(VOPT_SOURCE_DIR) + "/client/python/vopt/follow.py";
  if (std::system(probe.c_str()) == 0) {
    words.insert(words.end(), {"-m", "vopt.follow"});
  } else if (*VOPT_SOURCE_DIR != '\0' && access(script.c_str(), R_OK) == 0) {
    words.push_back(script);
  } else {
    return out.Fail(engine::FailedPrecondition(
        "vopt follow needs the Python package vopt: /usr/bin/python3 -m venv --system-site-packages ~/vopt-env && "
        "~/vopt-env/bin/pip install --no-index ./client/python, then VOPT_PYTHON=~/vopt-env/bin/python "
        "(client/python/README.md)"));
  }
  char resolved[4096];
  const ssize_t n = readlink("/proc/self/exe", resolved, sizeof resolved - 1);
  const std::string cli = n > 0 ? std::string(resolved, static_cast<size_t>(n)) : std::string(self);
  words.insert(words.end(), args.begin(), args.end());
  words.push_back("--vopt");
  words.push_back(cli);
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  execvp(argv[0], argv.data());
  return out.Fail(engine::Internal("cannot run " + python + ": " + std::strerror(errno)));
}

int RunScenes(const RemoteFlags& remote, const Output& out) {
  auto c = ConnectRemote(remote);
  if (!c.ok()) return out.Fail(c.status());
  auto list = (*c)->ListScenes();
  if (!list.ok()) return out.Fail(ExplainRemote(list.status(), (*c)->address(), remote.timeout));
  if (out.json()) {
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
    out.Print({{"server", (*c)->address()}, {"scenes", js}});
    return 0;
  }
  if (list->empty()) std::printf("no scenes on %s\n", (*c)->address().c_str());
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
      std::printf("  best theta %.4f phi %.4f mi %.4f bits %s (step %lld)", h.pose.theta, h.pose.phi, h.mi_bits,
                  MiTag(s.settings.camera.width, s.settings.camera.height, engine::EffectiveEstimator(s.settings.metric))
                      .c_str(),
                  static_cast<long long>(h.step));
    }
    std::printf("\n");
  }
  return 0;
}

int RunWatch(const RemoteFlags& remote, const Output& out, int count, bool latest, double rate_hz) {
  if (remote.scene.empty()) return out.Fail(engine::InvalidArgument("watch needs --scene NAME"));
  if (count < 0) return out.Fail(engine::InvalidArgument("option --count must be >= 0 (0: until the stream ends)"));
  auto c = ConnectRemote(remote);
  if (!c.ok()) return out.Fail(c.status());
  // The image and estimator the poses' MI is measured with (the scene's).
  auto info = (*c)->GetScene(remote.scene);
  if (!info.ok()) return out.Fail(ExplainRemote(info.status(), (*c)->address(), remote.timeout));
  const std::string tag = MiTag(info->settings.camera.width, info->settings.camera.height,
                                engine::EffectiveEstimator(info->settings.metric));
  int seen = 0;
  auto st = (*c)->WatchBestView(
      remote.scene,
      [&](const client::SteeringPose& p) {
        if (p.interpolated) {  // a display track's pose (--rate): not counted
          PrintTrackPose(out, p);
          return true;
        }
        const std::optional<bool> flat = FlatPose(p);
        if (out.json()) {
          nlohmann::json j = {{"scene", p.scene},         {"step", p.step},
                              {"theta", p.pose.theta},    {"phi", p.pose.phi},
                              {"mi_bits", p.mi_bits},     {"evaluations", p.evaluations},
                              {"converged", p.converged}, {"elapsed_ms", p.elapsed_ms},
                              {"budget_limited", p.budget_limited},
                              {"flat_landscape", flat ? nlohmann::json(*flat) : nlohmann::json()}};
          AddCameraJson(p.camera, &j);
          AddMoveJson(p.move, &j);
          AddConfidenceJson(p.noise_bits, p.margin_bits, &j);
          out.Print(j);
        } else {
          std::printf("step %lld  theta %.6f phi %.6f  mi %.6f bits %s  (%d evaluations, %.0f ms%s)\n",
                      static_cast<long long>(p.step), p.pose.theta, p.pose.phi, p.mi_bits, tag.c_str(),
                      p.evaluations, p.elapsed_ms, p.budget_limited ? ", budget-limited" : "");
          std::fflush(stdout);
        }
        if (flat && *flat) {
          out.Warn("step " + std::to_string(p.step) + ": the MI landscape is flat (every view the search saw scored " +
                   std::to_string(p.mi_bits) + " bits), so the pose is arbitrary: the field is constant, or the "
                   "scene's transfer function or fixed range hides it");
        }
        ++seen;
        return count <= 0 || seen < count;
      },
      latest, rate_hz);
  if (!st.ok()) return out.Fail(ExplainRemote(st, (*c)->address(), remote.timeout));
  return 0;
}

}  // namespace vopt::cli
