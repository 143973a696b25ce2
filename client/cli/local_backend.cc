#include "local_backend.h"

#include <chrono>

#include "vopt/engine/camera_terms.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

namespace vopt::cli {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

}  // namespace

StatusOr<std::unique_ptr<LocalBackend>> LocalBackend::Create(const SceneArgs& scene, std::string* engine_note) {
  std::unique_ptr<LocalBackend> b(new LocalBackend());
  b->scene_ = scene;
  VOPT_ASSIGN_OR_RETURN(b->engine_, engine::CreateEngine(scene.engine_kind, {}, engine_note));
  return b;
}

Status LocalBackend::Load(const engine::Volume& volume, const std::string& name) {
  auto up = engine_->Upload(volume, scene_.config.metric.nan_policy);
  if (!up.ok()) return up.status().WithContext(name);
  volume_ = std::move(up).value();
  name_ = name;
  origin_ = {volume.ox, volume.oy, volume.oz};
  return Status::Ok();
}

StatusOr<SceneFacts> LocalBackend::Facts() {
  SceneFacts f;
  f.name = name_;
  f.width = scene_.config.camera.width;
  f.height = scene_.config.camera.height;
  f.estimator = scene_.config.metric.estimator;
  return f;
}

StatusOr<std::vector<engine::ViewResult>> LocalBackend::EvaluateWithCameras(std::span<const engine::Pose> poses,
                                                                            int width, int height) {
  engine::ViewConfig config = scene_.config;
  if (width > 0 && height > 0) {
    config.camera.width = width;
    config.camera.height = height;
  }
  auto r = engine_->EvaluateViews(*volume_, config, poses);
  if (r.ok()) {
    for (auto& v : *r) v.camera = engine::ComputeCameraTerms(config.camera, *volume_, origin_, v.pose);
  }
  return r;
}

engine::BatchEvaluator LocalBackend::Evaluator(const std::function<void(size_t)>& on_batch, int width, int height) {
  return [this, on_batch, width, height](std::span<const engine::Pose> poses)
             -> StatusOr<std::vector<engine::ViewResult>> {
    auto r = EvaluateWithCameras(poses, width, height);
    if (r.ok() && on_batch) on_batch(poses.size());
    return r;
  };
}

StatusOr<std::vector<engine::ViewResult>> LocalBackend::Evaluate(std::span<const engine::Pose> poses, CallMeta* meta) {
  const auto t = Clock::now();
  auto r = EvaluateWithCameras(poses);
  meta->engine = engine_->description();
  meta->elapsed_ms = meta->engine_ms.emplace(MsSince(t));
  return r;
}

StatusOr<BestReply> LocalBackend::BestView(const BestQuery& query) {
  engine::OptimiserOptions options = engine::ApplyOverrides(engine::OptimiserOptions{}, query.overrides);
  options.seeds = query.seeds;
  VOPT_RETURN_IF_ERROR(engine::ValidateOptimiserOptions(options).WithContext("optimiser"));
  size_t done = 0;
  size_t expected = static_cast<size_t>(options.coarse_views) + 3 * static_cast<size_t>(options.plane_views) +
                    static_cast<size_t>(options.max_evals);
  if (query.reference) {
    expected += static_cast<size_t>(query.reference->scan_views) +
                static_cast<size_t>(query.reference->refine_starts) * (query.reference->refine_max_evals + 1);
  }
  auto on_batch = [&](size_t n) {
    done += n;
    if (query.progress) query.progress(done, expected);
  };
  auto evaluate = Evaluator(on_batch);
  auto scan_evaluate = Evaluator(on_batch, options.scan_width, options.scan_height);
  const auto t = Clock::now();
  VOPT_ASSIGN_OR_RETURN(engine::BestViewAnswer a,
                        engine::AnswerBestView(evaluate, options, query.reference, scan_evaluate));
  BestReply reply;
  reply.meta.engine = engine_->description();
  reply.meta.elapsed_ms = MsSince(t);
  reply.search = std::move(a.search);
  if (a.reference) {
    RegretReport g;
    g.regret = a.regret;
    g.reference_pose = a.reference->best_pose;
    g.reference_bits = a.reference->best_bits;
    g.min_bits = a.reference->min_bits;
    g.max_bits = a.reference->max_bits;
    g.evaluations = a.reference->evaluations;
    g.scan_views = query.reference->scan_views;
    reply.regret = g;
  }
  return reply;
}

StatusOr<MapReply> LocalBackend::Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) {
  const auto t = Clock::now();
  MapReply reply;
  VOPT_ASSIGN_OR_RETURN(reply.map, engine::AnswerMap(Evaluator(nullptr), set.poses, progress));
  reply.set_name = set.name;
  reply.label = set.name == "fibonacci" ? std::to_string(set.n) : std::to_string(set.n_theta) + "x" + std::to_string(set.n_phi);
  reply.meta.engine = engine_->description();
  reply.meta.elapsed_ms = MsSince(t);
  return reply;
}

StatusOr<std::vector<uint8_t>> LocalBackend::RenderPng(engine::Pose* pose, int width, int height, bool use_best,
                                                       CallMeta* meta) {
  if (use_best) return engine::InvalidArgument("option --best applies to remote render only (a scene's latest best pose)");
  engine::ViewConfig config = scene_.config;
  if (width > 0) config.camera.width = width;
  if (height > 0) config.camera.height = height;
  const auto t = Clock::now();
  VOPT_ASSIGN_OR_RETURN(engine::Image img, engine_->Render(*volume_, config, *pose));
  *pose = engine::CanonicalPose(*pose);
  meta->camera = engine::ComputeCameraTerms(config.camera, *volume_, origin_, *pose);
  meta->engine = engine_->description();
  meta->elapsed_ms = meta->engine_ms.emplace(MsSince(t));
  return engine::EncodePng(img);
}

}  // namespace vopt::cli
