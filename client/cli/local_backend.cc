#include "local_backend.h"

#include <chrono>

#include "vopt/engine/io.h"

namespace vopt::cli {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// The core's one scene.
constexpr const char* kScene = "local";

}  // namespace

StatusOr<std::unique_ptr<LocalBackend>> LocalBackend::Create(const SceneArgs& scene, std::string* engine_note,
                                                             engine::ViewMetric metric) {
  std::unique_ptr<LocalBackend> b(new LocalBackend());
  b->scene_ = scene;
  b->metric_ = metric;
  VOPT_ASSIGN_OR_RETURN(auto engine, engine::CreateEngine(scene.engine_kind, {}, engine_note));
  b->core_ = std::make_unique<core::SceneCore>(std::move(engine), core::CoreOptions{});
  core::SceneSettings s = core::DefaultSceneSettings();
  s.tf_spec = scene.tf_spec;
  s.view = scene.config;
  s.optimiser = b->core_->DefaultSearch();
  s.optimiser.metric = metric;
  s.auto_search = core::AutoSearch::kNever;
  VOPT_RETURN_IF_ERROR(b->core_->CreateScene(kScene, std::move(s)).status());
  return b;
}

Status LocalBackend::Load(const engine::Volume& volume, const std::string& name) {
  auto landed = core::LandNow(*core_, kScene, volume, core::TimestepMeta{});
  if (!landed.ok()) return landed.status().WithContext(name);
  name_ = name;
  data_range_ = std::make_pair(landed->info.value_min, landed->info.value_max);
  dims_ = std::array<int, 3>{landed->info.nx, landed->info.ny, landed->info.nz};
  spacing_ = {landed->info.sx, landed->info.sy, landed->info.sz};
  return Status::Ok();
}

StatusOr<SceneFacts> LocalBackend::Facts() {
  SceneFacts f;
  f.name = name_;
  f.width = scene_.config.camera.width;
  f.height = scene_.config.camera.height;
  f.estimator = engine::EffectiveEstimator(scene_.config.metric);
  f.binning = scene_.config.metric.binning;
  f.sample_offset = scene_.config.metric.sample_offset;
  const engine::MetricOptions& m = scene_.config.metric;
  f.count = m.count;
  f.ert = m.ert;
  f.tf_source = scene_.tf_source;
  f.fixed_range = m.fixed_range;
  f.data_range = data_range_;
  f.value_range = m.fixed_range ? std::make_optional(std::make_pair(m.range_lo, m.range_hi)) : data_range_;
  f.dims = dims_;
  f.spacing = spacing_;
  f.tf = scene_.tf_spec;
  f.metric = metric_;
  return f;
}

StatusOr<std::vector<engine::ViewResult>> LocalBackend::Evaluate(std::span<const engine::Pose> poses, CallMeta* meta) {
  const auto t = Clock::now();
  VOPT_ASSIGN_OR_RETURN(core::EvaluateReply r,
                        core::EvaluateNow(*core_, kScene, std::vector<engine::Pose>(poses.begin(), poses.end())));
  meta->engine = core_->engine_description();
  meta->elapsed_ms = MsSince(t);
  meta->engine_ms = r.engine_ms;
  return std::move(r.views);
}

StatusOr<BestReply> LocalBackend::BestView(const BestQuery& query) {
  const engine::OptimiserOptions options = engine::ApplyOverrides(core_->DefaultSearch(), query.overrides);
  size_t expected = static_cast<size_t>(options.coarse_views) + 3 * static_cast<size_t>(options.plane_views) +
                    static_cast<size_t>(options.max_evals);
  if (query.reference) {
    expected += static_cast<size_t>(query.reference->scan_views) +
                static_cast<size_t>(query.reference->refine_starts) * (query.reference->refine_max_evals + 1);
  }
  core::BestViewQuery q;
  q.overrides = query.overrides;
  q.seeds = query.seeds;
  q.warm_start = false;  // a file has no previous pose: always the global best
  q.reference = query.reference;
  if (query.progress) {
    q.progress = [&](const core::BestViewProgress& p) { query.progress(static_cast<size_t>(p.evaluations), expected); };
  }
  const auto t = Clock::now();
  VOPT_ASSIGN_OR_RETURN(core::BestViewReply a, core::BestViewNow(*core_, kScene, std::move(q)));
  BestReply reply;
  reply.meta.engine = core_->engine_description();
  reply.meta.elapsed_ms = MsSince(t);
  reply.meta.engine_ms = a.engine_ms;
  reply.search = std::move(a.answer.search);
  reply.effective = a.effective;
  auto report = [&](const engine::ReferenceResult& ref, const engine::Regret& regret, double returned) {
    RegretReport g;
    g.regret = regret;
    g.reference_pose = ref.best_pose;
    g.reference_bits = ref.best_bits;
    g.min_bits = ref.min_bits;
    g.max_bits = ref.max_bits;
    g.evaluations = ref.evaluations;
    g.scan_views = query.reference->scan_views;
    g.returned_bits = returned;
    return g;
  };
  if (a.answer.reference) reply.regret = report(*a.answer.reference, a.answer.regret, a.best.mi.mi_bits);
  if (a.answer.setting) {
    reply.setting = report(a.answer.setting->reference, a.answer.setting->regret, a.answer.setting->returned_bits);
  }
  return reply;
}

StatusOr<MapReply> LocalBackend::Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) {
  const auto t = Clock::now();
  MapReply reply;
  VOPT_ASSIGN_OR_RETURN(core::MapReply m, core::MapNow(*core_, kScene, set.poses, progress));
  reply.map = std::move(m.map);
  reply.set_name = set.name;
  reply.label = set.name == "fibonacci" ? std::to_string(set.n) : std::to_string(set.n_theta) + "x" + std::to_string(set.n_phi);
  reply.meta.engine = core_->engine_description();
  reply.meta.elapsed_ms = MsSince(t);
  reply.meta.engine_ms = m.engine_ms;
  return reply;
}

StatusOr<std::vector<uint8_t>> LocalBackend::RenderPng(engine::Pose* pose, int width, int height, bool use_best,
                                                       bool transparent, CallMeta* meta) {
  if (use_best) return engine::InvalidArgument("option --best applies to remote render only (a scene's latest best pose)");
  core::RenderQuery q;
  q.pose = *pose;
  q.width = width;
  q.height = height;
  q.transparent = transparent;
  const auto t = Clock::now();
  VOPT_ASSIGN_OR_RETURN(core::RenderReply r, core::RenderNow(*core_, kScene, q));
  *pose = r.pose;
  meta->camera = r.camera;
  meta->engine = core_->engine_description();
  meta->elapsed_ms = MsSince(t);
  meta->engine_ms = r.engine_ms;
  return engine::EncodePng(r.image);
}

}  // namespace vopt::cli
