// libFuzzer harness for request handling without a server: the first byte
// picks a vopt.v1 request message, the rest is parsed as that message, and
// it goes through the wire conversion and validation the service applies
// (proto/src/convert.cc: CheckSceneName, FromProto(SceneConfig),
// MergeOptimiser, CheckPose, CheckFinite, FromProto(DataType)). What is
// accepted is then executed on a tiny CPU scene (an 8x8x6 volume, one
// engine thread) with small limits: images clamped to 24x24, histograms to
// 64 x 8^3 cells, the search to 16 scan views + 24 evaluations, map sets to
// 64 views; so that each input stays cheap while every accepted value
// reaches the engine. Properties checked (abort on failure): an accepted
// SceneConfig resolves (ToProto) to one that is accepted again and
// resolves to the same; refusals always say why; results have as many
// views as poses and finite-or-NaN MI.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "fuzz_util.h"
#include "vopt/core/scene_settings.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/view_sets.h"
#include "vopt/v1/view_optimiser.pb.h"
#include "vopt/wire/convert.h"

namespace {

namespace pb = ::vopt::v1;
namespace eng = ::vopt::engine;
namespace wire = ::vopt::wire;

// A refusal says why, with what the request held escaped.
void Refused(const eng::Status& s) {
  if (s.ok() || s.message().empty() || vopt::fuzz::HasControlBytes(s.message())) std::abort();
}

eng::Volume TinyVolume(bool with_nan) {
  eng::Volume v;
  v.nx = 8;
  v.ny = 8;
  v.nz = 6;
  v.sx = 1.0f;
  v.sy = 0.75f;
  v.sz = 1.5f;
  v.data.resize(v.voxel_count());
  for (int k = 0; k < v.nz; ++k)
    for (int j = 0; j < v.ny; ++j)
      for (int i = 0; i < v.nx; ++i) {
        const double r = std::hypot(i - 3.5, j - 3.5, k - 2.5);
        v.data[(static_cast<size_t>(k) * v.ny + j) * v.nx + i] = static_cast<float>(std::max(0.0, 4.0 - r) + 0.1 * i);
      }
  if (with_nan) v.data[5] = std::nanf("");
  return v;
}

struct Scene {
  std::unique_ptr<eng::Engine> engine;
  std::shared_ptr<const eng::ResidentVolume> volume, volume_nan;
};

Scene& GetScene() {
  static Scene* s = [] {
    // Parse failures (invalid UTF-8 in a string field) log a line each.
    google::protobuf::SetLogHandler(nullptr);
    auto* sc = new Scene;
    eng::EngineOptions o;
    o.threads = 1;
    auto e = eng::CreateEngine(eng::EngineKind::kCpu, o);
    if (!e.ok()) std::abort();
    sc->engine = std::move(e).value();
    auto v = sc->engine->Upload(TinyVolume(false), eng::NanPolicy::kReject);
    auto vn = sc->engine->Upload(TinyVolume(true), eng::NanPolicy::kEmpty);
    if (!v.ok() || !vn.ok()) std::abort();
    sc->volume = v.value();
    sc->volume_nan = vn.value();
    return sc;
  }();
  return *s;
}

// The scene's view config cut down to the small limits.
eng::ViewConfig Small(eng::ViewConfig c) {
  c.camera.width = std::min(c.camera.width, 24);
  c.camera.height = std::min(c.camera.height, 24);
  c.metric.value_bins = std::min(c.metric.value_bins, 64);
  c.metric.colour_levels = std::min(c.metric.colour_levels, 8);
  c.metric.step_factor = std::max(c.metric.step_factor, 0.1);
  return c;
}

const eng::ResidentVolume& VolumeFor(const eng::ViewConfig& c) {
  return c.metric.nan_policy == eng::NanPolicy::kEmpty ? *GetScene().volume_nan : *GetScene().volume;
}

void CheckResults(const eng::StatusOr<std::vector<eng::ViewResult>>& r, size_t n) {
  if (!r.ok()) return Refused(r.status());
  if (r.value().size() != n) std::abort();
  for (const auto& v : r.value()) {
    if (std::isinf(v.mi.mi_bits)) std::abort();
  }
}

void Evaluate(const eng::ViewConfig& config, std::vector<eng::Pose> poses) {
  if (poses.empty()) return;
  if (poses.size() > 8) poses.resize(8);
  const eng::ViewConfig c = Small(config);
  CheckResults(GetScene().engine->EvaluateViews(VolumeFor(c), c, poses), poses.size());
}

// A scene's settings from a config, checked the service's way.
bool Settings(const pb::SceneConfig& config, wire::SceneSettings* out) {
  auto s = wire::FromProto(config, "config");
  if (!s.ok()) {
    Refused(s.status());
    return false;
  }
  if (eng::Status st = vopt::core::ValidateSceneSettings(s.value()); !st.ok()) {  // the scene core's check
    Refused(st);
    return false;
  }
  // The resolved form is accepted again and resolves to itself.
  const pb::SceneConfig resolved = wire::ToProto(s.value());
  auto again = wire::FromProto(resolved, "config");
  if (!again.ok()) std::abort();
  if (wire::ToProto(again.value()).SerializeAsString() != resolved.SerializeAsString()) std::abort();
  *out = std::move(s).value();
  return true;
}

void SceneConfigRequest(const std::string& name, const pb::SceneConfig& config) {
  if (eng::Status st = wire::CheckSceneName(name, "name"); !st.ok()) Refused(st);
  wire::SceneSettings s;
  if (!Settings(config, &s)) return;
  Evaluate(s.view, {{0.3, 0.2}});
}

void BestView(const pb::BestViewRequest& req) {
  const wire::SceneSettings base = wire::DefaultSceneSettings();
  auto merged = wire::MergeOptimiser(base.optimiser, req.optimiser(), "optimiser");
  if (!merged.ok()) return Refused(merged.status());
  eng::OptimiserOptions opt = merged.value();
  for (int i = 0; i < req.seeds_size(); ++i) {
    if (eng::Status st = wire::CheckPose(req.seeds(i), "seeds[" + std::to_string(i) + "]"); !st.ok()) {
      return Refused(st);
    }
    if (opt.seeds.size() < 4) opt.seeds.push_back(wire::FromProto(req.seeds(i)));
  }
  if (eng::Status st = eng::ValidateOptimiserOptions(opt); !st.ok()) return Refused(st);
  // The echo the service sends back is accepted as a request again.
  if (!wire::MergeOptimiser(base.optimiser, wire::ToProto(opt), "effective_options").ok()) std::abort();
  opt.coarse_views = std::min(opt.coarse_views, 16);
  opt.starts = std::min(opt.starts, 3);
  opt.max_evals = std::min(opt.max_evals, 24);
  opt.plane_views = std::min(opt.plane_views, 8);   // still a multiple of 4
  opt.scan_width = opt.scan_height = 0;             // one evaluator: the scan at the query's size
  if (!eng::ValidateOptimiserOptions(opt).ok()) return;  // clamping removed every start
  const eng::ViewConfig c = Small(base.view);
  const eng::BatchEvaluator eval = [&](std::span<const eng::Pose> poses) {
    return GetScene().engine->EvaluateViews(VolumeFor(c), c, poses);
  };
  auto r = eng::FindBestView(eval, opt);
  if (!r.ok()) return Refused(r.status());
  // The scan (Fibonacci and the plane views, 3 circles sharing 6 axis views) in full, then max_evals.
  const int scan = opt.coarse_views + (opt.plane_views > 0 ? 3 * opt.plane_views - 6 : 0);
  if (r.value().evaluations > scan + opt.max_evals) std::abort();
  if (r.value().views.size() != static_cast<size_t>(r.value().evaluations)) std::abort();
}

void MapViews(const pb::MapViewsRequest& req) {
  std::vector<eng::Pose> poses;
  switch (req.view_set_case()) {
    case pb::MapViewsRequest::kGrid:
      if (req.grid().n_theta() < 1 || req.grid().n_phi() < 1 || req.grid().n_theta() > 8 ||
          req.grid().n_phi() > 8) {
        return;
      }
      poses = eng::GridViews(req.grid().n_theta(), req.grid().n_phi());
      break;
    case pb::MapViewsRequest::kFibonacci:
      if (req.fibonacci() < 1 || req.fibonacci() > 64) return;
      poses = eng::FibonacciViews(req.fibonacci());
      break;
    default:
      poses = eng::GridViews(6, 6);
  }
  const eng::ViewConfig c = Small(wire::DefaultSceneSettings().view);
  CheckResults(GetScene().engine->EvaluateViews(VolumeFor(c), c, poses), poses.size());
}

void Render(const pb::RenderViewRequest& req) {
  if (eng::Status st = wire::CheckPose(req.pose(), "pose"); !st.ok()) return Refused(st);
  if (req.width() < 0 || req.height() < 0 || req.width() > 32 || req.height() > 32) return;
  eng::ViewConfig c = Small(wire::DefaultSceneSettings().view);
  if (req.width() > 0) c.camera.width = req.width();
  if (req.height() > 0) c.camera.height = req.height();
  auto img = GetScene().engine->Render(VolumeFor(c), c, wire::FromProto(req.pose()));
  if (!img.ok()) return Refused(img.status());
  const auto& im = img.value();
  if (im.width != c.camera.width || im.height != c.camera.height ||
      im.rgba.size() != static_cast<size_t>(im.width) * im.height * 4) {
    std::abort();
  }
}

// A push: the header's wire checks, and a chunk's bytes as a small volume of
// a type picked by its length, through the range
// check, the conversion and the engine's upload (NaN policy, finiteness).
void Push(const pb::PushTimestepRequest& req) {
  eng::DataType dtype = eng::DataType::kF64;
  if (req.has_header()) {
    const auto& h = req.header();
    if (eng::Status st = wire::CheckSceneName(h.scene(), "header.scene"); !st.ok()) Refused(st);
    if (eng::Status st = wire::CheckGeometry(h); !st.ok()) Refused(st);
    auto t = wire::FromProto(h.dtype(), "header.dtype");
    if (!t.ok()) return Refused(t.status());
    dtype = t.value();
    if (wire::ToProto(dtype) != h.dtype()) std::abort();
    return;
  }
  const std::string& chunk = req.chunk();
  dtype = static_cast<eng::DataType>(chunk.size() % 6);  // u8 .. f64, by the chunk's length
  const size_t esize = eng::DataTypeSize(dtype);
  const size_t n = std::min<size_t>(chunk.size() / esize, 512);
  if (n < 8) return;
  eng::Volume v;  // 2 x 2 x (n / 4) nodes
  v.nx = 2;
  v.ny = 2;
  v.nz = static_cast<int>(n / 4);
  const size_t count = v.voxel_count();
  v.data.resize(count);
  if (eng::Status st = eng::CheckFloatRange(chunk.data(), dtype, count, v.nx, v.ny); !st.ok()) {
    return Refused(st);
  }
  eng::ConvertToFloat(chunk.data(), dtype, count, v.data.data());
  for (eng::NanPolicy policy : {eng::NanPolicy::kReject, eng::NanPolicy::kEmpty}) {
    auto r = GetScene().engine->Upload(v, policy);
    if (!r.ok()) {
      Refused(r.status());
      continue;
    }
    eng::ViewConfig c = Small(wire::DefaultSceneSettings().view);
    c.metric.nan_policy = policy;
    std::vector<eng::Pose> poses = {{0.1, 0.2}, {2.0, -1.0}};
    CheckResults(GetScene().engine->EvaluateViews(*r.value(), c, poses), poses.size());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  GetScene();
  if (size < 1) return 0;
  const int kind = data[0] % 9;
  const void* body = data + 1;
  const int n = static_cast<int>(size - 1);
  switch (kind) {
    case 0: {
      pb::CreateSceneRequest r;
      if (r.ParseFromArray(body, n)) SceneConfigRequest(r.name(), r.config());
      break;
    }
    case 1: {
      pb::UpdateSceneRequest r;
      if (r.ParseFromArray(body, n)) SceneConfigRequest(r.name(), r.config());
      break;
    }
    case 2: {
      pb::EvaluateViewRequest r;
      if (!r.ParseFromArray(body, n)) break;
      if (eng::Status st = wire::CheckSceneName(r.scene(), "scene"); !st.ok()) Refused(st);
      std::vector<eng::Pose> poses;
      bool ok = true;
      for (int i = 0; i < r.poses_size() && ok; ++i) {
        eng::Status st = wire::CheckPose(r.poses(i), "poses[" + std::to_string(i) + "]");
        if (!st.ok()) {
          Refused(st);
          ok = false;
        }
        poses.push_back(wire::FromProto(r.poses(i)));
      }
      if (ok) Evaluate(wire::DefaultSceneSettings().view, poses);
      break;
    }
    case 3: {
      pb::BestViewRequest r;
      if (r.ParseFromArray(body, n)) BestView(r);
      break;
    }
    case 4: {
      pb::MapViewsRequest r;
      if (r.ParseFromArray(body, n)) MapViews(r);
      break;
    }
    case 5: {
      pb::RenderViewRequest r;
      if (r.ParseFromArray(body, n)) Render(r);
      break;
    }
    case 6: {
      pb::PushTimestepRequest r;
      if (r.ParseFromArray(body, n)) Push(r);
      break;
    }
    case 7: {  // a scene config on its own (the scene-level merge base for BestView)
      pb::SceneConfig r;
      wire::SceneSettings s;
      if (r.ParseFromArray(body, n) && Settings(r, &s)) Evaluate(s.view, {{-1.0, 0.7}, {3.0, 1.5}});
      break;
    }
    case 8: {  // the name-only requests
      pb::GetSceneRequest r;
      if (r.ParseFromArray(body, n)) {
        if (eng::Status st = wire::CheckSceneName(r.name(), "name"); !st.ok()) Refused(st);
      }
      break;
    }
  }
  return 0;
}
