#include "service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "status_map.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/queries.h"
#include "vopt/engine/reference.h"
#include "vopt/engine/view_sets.h"

namespace vopt::server {

using engine::Status;
using engine::StatusOr;
using Clock = std::chrono::steady_clock;

namespace {

// docs/spec.md §2's camera terms of a pose on the snapshot's timestep (its
// dims, spacing and pushed origin) under camera options cam.
engine::CameraTerms CameraOf(const Snapshot& snap, const engine::CameraOptions& cam, engine::Pose pose) {
  return engine::ComputeCameraTerms(cam, *snap.volume, snap.origin, pose);
}

void AttachCameras(const Snapshot& snap, std::vector<engine::ViewResult>* views) {
  for (auto& v : *views) v.camera = CameraOf(snap, snap.settings.view.camera, v.pose);
}

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

int64_t UnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Constant-time comparison of the bearer token.
bool SameToken(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

grpc::ServerUnaryReactor* FinishNow(grpc::CallbackServerContext* ctx, const Status& s) {
  auto* r = ctx->DefaultReactor();
  r->Finish(ToGrpcStatus(s));
  return r;
}

// Cancellation and deadline, polled by the engine between evaluations.
engine::EvalControl MakeControl(grpc::CallbackServerContext* ctx) {
  engine::EvalControl c;
  const auto deadline = ctx->deadline();
  c.cancelled = [ctx, deadline] {
    return ctx->IsCancelled() || std::chrono::system_clock::now() > deadline;
  };
  return c;
}

// A CANCELLED from the engine becomes DEADLINE_EXCEEDED when the deadline
// was the reason.
Status Explain(std::chrono::system_clock::time_point deadline, Status s) {
  if (s.code() == engine::StatusCode::kCancelled && std::chrono::system_clock::now() > deadline) {
    return engine::DeadlineExceeded("deadline exceeded: " + s.message());
  }
  return s;
}
Status Explain(grpc::CallbackServerContext* ctx, Status s) { return Explain(ctx->deadline(), std::move(s)); }

}  // namespace

// ------------------------------------------------------------ latency stats

void LatencyRecorder::Add(double ms) {
  std::lock_guard<std::mutex> lock(mu_);
  ++count_;
  sum_ += ms;
  max_ = std::max(max_, ms);
  constexpr size_t kWindow = 4096;
  if (window_.size() < kWindow) {
    window_.push_back(ms);
  } else {
    window_[next_] = ms;
    next_ = (next_ + 1) % kWindow;
  }
}

void LatencyRecorder::Fill(pb::LatencyStats* out) const {
  std::vector<double> w;
  {
    std::lock_guard<std::mutex> lock(mu_);
    out->set_count(count_);
    out->set_mean_ms(count_ ? sum_ / static_cast<double>(count_) : 0.0);
    out->set_max_ms(max_);
    w = window_;
  }
  if (w.empty()) return;
  std::sort(w.begin(), w.end());
  out->set_p50_ms(w[w.size() / 2]);
  out->set_p99_ms(w[std::min(w.size() - 1, static_cast<size_t>(w.size() * 0.99))]);
}

// ------------------------------------------------------------ lifecycle

ServiceImpl::ServiceImpl(const ServerOptions& options)
    : options_(options), executor_(static_cast<size_t>(std::max(1, options.max_concurrent_queries))) {
  staging_limits_.max_volume_bytes = options.max_volume_bytes;
  staging_limits_.max_staging_bytes = std::max<uint64_t>(2 * options.max_volume_bytes, uint64_t{1} << 30);
}

ServiceImpl::~ServiceImpl() { executor_.Stop(); }

Status ServiceImpl::Init() {
  std::string note;
  auto e = engine::CreateEngine(options_.engine, options_.engine_options, &note);
  if (!e.ok()) return e.status().WithContext("creating the engine");
  engine_ = std::move(e).value();
  engine_desc_ = engine_->description();
  if (!note.empty()) spdlog::warn("event=engine_fallback requested={} note=\"{}\"", engine::ToString(options_.engine), note);
  spdlog::info("event=engine_ready engine=\"{}\"", engine_desc_);
  metrics_.SetGaugeSource([this] { return SampleGauges(); });
  ready_ = true;
  return Status::Ok();
}

void ServiceImpl::BeginDrain() {
  draining_ = true;
  std::vector<std::shared_ptr<SceneState>> scenes;
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    for (auto& [k, s] : scenes_) scenes.push_back(s);
  }
  for (auto& s : scenes) {
    std::vector<std::shared_ptr<WriteStream<pb::SteeringPose>>> w;
    {
      std::lock_guard<std::mutex> lock(s->mu);
      w.swap(s->watchers);
    }
    for (auto& stream : w) stream->Close(grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is draining"));
  }
}

bool ServiceImpl::WaitInFlight(std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  while (in_flight_.load() > 0) {
    if (Clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  executor_.WaitIdle();
  return true;
}

Status ServiceImpl::Admit(grpc::CallbackServerContext* ctx) const {
  if (!options_.auth_token.empty()) {
    const auto& md = ctx->client_metadata();
    auto it = md.find("authorization");
    if (it == md.end()) {
      return Status(engine::StatusCode::kUnauthenticated,
                    "missing 'authorization: Bearer <token>' metadata (the server was started with --auth-token-file)");
    }
    std::string_view v(it->second.data(), it->second.size());
    constexpr std::string_view kBearer = "Bearer ";
    if (v.substr(0, kBearer.size()) != kBearer || !SameToken(v.substr(kBearer.size()), options_.auth_token)) {
      return Status(engine::StatusCode::kUnauthenticated, "bearer token rejected");
    }
  }
  if (!ready_) return engine::Unavailable("server is starting");
  if (draining_) return engine::Unavailable("server is draining");
  return Status::Ok();
}

StatusOr<std::shared_ptr<SceneState>> ServiceImpl::FindScene(const std::string& name,
                                                             const std::string& field) const {
  VOPT_RETURN_IF_ERROR(wire::CheckSceneName(name, field));
  std::lock_guard<std::mutex> lock(scenes_mu_);
  auto it = scenes_.find(name);
  if (it == scenes_.end()) return engine::NotFound("scene '" + name + "' not found");
  return it->second;
}

StatusOr<Snapshot> ServiceImpl::Take(const std::shared_ptr<SceneState>& scene) const {
  Snapshot s;
  std::lock_guard<std::mutex> lock(scene->mu);
  if (scene->deleted) return engine::NotFound("scene '" + scene->name + "' was deleted");
  if (!scene->volume) {
    return engine::FailedPrecondition("scene '" + scene->name + "' has no timestep yet: push one first");
  }
  s.scene = scene;
  s.volume = scene->volume;
  s.settings = scene->settings;
  s.step = scene->info.step();
  s.origin = wire::FromProto(scene->info.origin());
  s.generation = scene->generation;
  s.last_best = scene->last_best;
  return s;
}

void ServiceImpl::FillScene(SceneState& s, pb::Scene* out) const {
  out->set_name(s.name);
  *out->mutable_config() = wire::ToProto(s.settings);
  out->set_has_timestep(s.volume != nullptr);
  if (s.volume) *out->mutable_current() = s.info;
  for (const auto& h : s.history) *out->add_history() = h;
  out->set_engine(engine_desc_);
  out->set_created_unix_ms(s.created_unix_ms);
}

void ServiceImpl::Submit(grpc::CallbackServerContext* ctx, grpc::ServerUnaryReactor* reactor,
                         LatencyRecorder* lat, const char* what, Work work) {
  const auto t0 = Clock::now();
  ++in_flight_;
  ++stats_.queries;
  auto task = [this, ctx, reactor, lat, what, t0, work = std::move(work)] {
    Status s;
    if (ctx->IsCancelled()) {
      s = engine::Cancelled("cancelled while queued");
    } else if (std::chrono::system_clock::now() > ctx->deadline()) {
      s = engine::DeadlineExceeded("deadline exceeded while queued");
    } else {
      s = Explain(ctx, work(MakeControl(ctx)));
    }
    const double ms = MsSince(t0);
    if (s.ok()) {
      lat->Add(ms);
    } else {
      ++stats_.queries_failed;
      spdlog::info("event=query_failed rpc={} code={} ms={:.2f} message=\"{}\"", what,
                   engine::StatusCodeName(s.code()), ms, s.message());
    }
    reactor->Finish(ToGrpcStatus(s));
    --in_flight_;
  };
  if (!executor_.Submit(std::move(task), /*bounded=*/true)) {
    ++stats_.queries_rejected;
    --in_flight_;
    reactor->Finish(ToGrpcStatus(engine::ResourceExhausted(
        std::string(what) + " refused: " + std::to_string(executor_.max_queued()) +
        " queries already waiting or running (--max-concurrent-queries)")));
  }
}

template <class T>
void ServiceImpl::SubmitStream(grpc::CallbackServerContext* ctx, std::shared_ptr<WriteStream<T>> stream,
                               LatencyRecorder* lat, const char* what, Work work) {
  const auto t0 = Clock::now();
  ++in_flight_;
  ++stats_.queries;
  // gRPC frees ctx (and the request) once the reactor's OnDone runs, which a
  // client's cancel brings on while this task may still be queued or
  // running: the task never touches ctx. The deadline is taken now; a cancel
  // is seen through the stream, which lives as long as the task holds it.
  const auto deadline = ctx->deadline();
  auto task = [this, deadline, stream, lat, what, t0, work = std::move(work)] {
    Status s;
    if (stream->closed()) {
      s = engine::Cancelled("cancelled while queued");
    } else if (std::chrono::system_clock::now() > deadline) {
      s = engine::DeadlineExceeded("deadline exceeded while queued");
    } else {
      engine::EvalControl c;
      c.cancelled = [stream, deadline] {
        return stream->closed() || std::chrono::system_clock::now() > deadline;
      };
      s = Explain(deadline, work(c));
    }
    if (s.ok()) {
      lat->Add(MsSince(t0));
    } else {
      ++stats_.queries_failed;
      spdlog::info("event=query_failed rpc={} code={} message=\"{}\"", what,
                   engine::StatusCodeName(s.code()), s.message());
    }
    stream->Close(ToGrpcStatus(s));
    --in_flight_;
  };
  if (!executor_.Submit(std::move(task), true)) {
    ++stats_.queries_rejected;
    --in_flight_;
    stream->Close(ToGrpcStatus(engine::ResourceExhausted(
        std::string(what) + " refused: " + std::to_string(executor_.max_queued()) +
        " queries already waiting or running (--max-concurrent-queries)")));
  }
}

// ------------------------------------------------------------ scenes

grpc::ServerUnaryReactor* ServiceImpl::CreateScene(grpc::CallbackServerContext* ctx,
                                                   const pb::CreateSceneRequest* req, pb::Scene* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  if (Status s = wire::CheckSceneName(req->name(), "name"); !s.ok()) return FinishNow(ctx, s);
  auto settings = wire::FromProto(req->config(), "config");
  if (!settings.ok()) return FinishNow(ctx, settings.status());
  auto scene = std::make_shared<SceneState>();
  scene->name = req->name();
  scene->created_unix_ms = UnixMs();
  scene->settings = std::move(settings).value();
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    if (scenes_.count(req->name())) {
      return FinishNow(ctx, Status(engine::StatusCode::kAlreadyExists, "scene '" + req->name() + "' already exists"));
    }
    if (static_cast<int>(scenes_.size()) >= options_.max_scenes) {
      return FinishNow(ctx, engine::ResourceExhausted("scene '" + req->name() + "' refused: the server already holds " +
                                                      std::to_string(scenes_.size()) + " scenes (--max-scenes " +
                                                      std::to_string(options_.max_scenes) + ")"));
    }
    scenes_[req->name()] = scene;
    metrics_.OnSceneCreated(req->name());
  }
  {
    std::lock_guard<std::mutex> lock(scene->mu);
    FillScene(*scene, resp);
  }
  spdlog::info("event=scene_created scene={}", req->name());
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::GetScene(grpc::CallbackServerContext* ctx,
                                                const pb::GetSceneRequest* req, pb::Scene* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->name(), "name");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  std::lock_guard<std::mutex> lock((*scene)->mu);
  FillScene(**scene, resp);
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::ListScenes(grpc::CallbackServerContext* ctx,
                                                  const pb::ListScenesRequest*, pb::ListScenesResponse* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  std::vector<std::shared_ptr<SceneState>> scenes;
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    for (auto& [k, s] : scenes_) scenes.push_back(s);
  }
  for (auto& s : scenes) {
    std::lock_guard<std::mutex> lock(s->mu);
    FillScene(*s, resp->add_scenes());
  }
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::UpdateScene(grpc::CallbackServerContext* ctx,
                                                   const pb::UpdateSceneRequest* req, pb::Scene* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->name(), "name");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  auto settings = wire::FromProto(req->config(), "config");
  if (!settings.ok()) return FinishNow(ctx, settings.status());
  std::lock_guard<std::mutex> lock((*scene)->mu);
  const bool nan_changed = (*scene)->settings.view.metric.nan_policy != settings->view.metric.nan_policy;
  (*scene)->settings = std::move(settings).value();
  while (static_cast<int>((*scene)->history.size()) > (*scene)->settings.history_size) (*scene)->history.pop_front();
  if (nan_changed) {
    spdlog::info("event=scene_updated scene={} note=\"nan policy applies from the next push\"", req->name());
  } else {
    spdlog::info("event=scene_updated scene={}", req->name());
  }
  FillScene(**scene, resp);
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::DeleteScene(grpc::CallbackServerContext* ctx,
                                                   const pb::DeleteSceneRequest* req, pb::DeleteSceneResponse*) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->name(), "name");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    scenes_.erase(req->name());
    metrics_.OnSceneDeleted(req->name());
  }
  std::vector<std::shared_ptr<WriteStream<pb::SteeringPose>>> w;
  {
    std::lock_guard<std::mutex> lock((*scene)->mu);
    (*scene)->deleted = true;
    (*scene)->volume.reset();  // freed once the queries holding it finish
    (*scene)->spare = std::vector<float>();
    w.swap((*scene)->watchers);
  }
  for (auto& stream : w) stream->Close(grpc::Status::OK);
  spdlog::info("event=scene_deleted scene={}", req->name());
  return FinishNow(ctx, Status::Ok());
}

// ------------------------------------------------------------ push

class PushReactor : public grpc::ServerReadReactor<pb::PushTimestepRequest> {
 public:
  PushReactor(ServiceImpl* svc, grpc::CallbackServerContext* ctx, pb::PushTimestepResponse* resp)
      : svc_(svc), ctx_(ctx), resp_(resp), t0_(Clock::now()) {
    ++svc_->in_flight_;
    StartRead(&req_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      End();
      return;
    }
    if (!staged_) {
      if (!req_.has_header()) {
        Fail(engine::InvalidArgument("the first PushTimestep message must be the header"));
        return;
      }
      auto scene = svc_->FindScene(req_.header().scene(), "header.scene");
      if (!scene.ok()) {
        Fail(scene.status());
        return;
      }
      scene_ = std::move(scene).value();
      std::vector<float> recycled;
      {
        std::lock_guard<std::mutex> lock(scene_->mu);
        recycled.swap(scene_->spare);
      }
      auto staged = StagedPush::Begin(req_.header(), svc_->staging_limits_, &svc_->staging_, &recycled);
      if (!recycled.empty()) {  // not used: give it back
        std::lock_guard<std::mutex> lock(scene_->mu);
        if (scene_->spare.empty()) scene_->spare.swap(recycled);
      }
      if (!staged.ok()) {
        Fail(staged.status());
        return;
      }
      staged_ = std::move(staged).value();
    } else {
      if (!req_.has_chunk()) {
        Fail(engine::InvalidArgument("PushTimestep message after the header must be a chunk, got a second header"));
        return;
      }
      if (Status s = staged_->Append(req_.chunk()); !s.ok()) {
        Fail(s);
        return;
      }
    }
    req_.Clear();
    StartRead(&req_);
  }

  void OnDone() override {
    staged_.reset();
    --svc_->in_flight_;
    delete this;
  }

 private:
  void Fail(const Status& s) {
    staged_.reset();  // frees the buffer now
    ++svc_->stats_.pushes_failed;
    spdlog::warn("event=push_failed code={} message=\"{}\"", engine::StatusCodeName(s.code()), s.message());
    Finish(ToGrpcStatus(s));
  }

  void End() {
    if (!staged_) {
      Fail(engine::InvalidArgument("PushTimestep stream ended before its header"));
      return;
    }
    if (ctx_->IsCancelled()) {
      Fail(engine::Cancelled("push of step " + std::to_string(staged_->header().step()) + " cancelled after " +
                             std::to_string(staged_->received()) + " of " + std::to_string(staged_->total()) + " bytes"));
      return;
    }
    auto volume = staged_->Finish();
    const pb::TimestepHeader header = staged_->header();
    const uint64_t bytes = staged_->received();
    staged_.reset();
    if (!volume.ok()) {
      Fail(volume.status());
      return;
    }
    // Upload and swap on the executor: pushes are never refused for a full
    // query queue.
    auto v = std::make_shared<engine::Volume>(std::move(volume).value());
    const double receive_ms = MsSince(t0_);
    const bool queued = svc_->executor_.Submit(
        [this, v, header, bytes, receive_ms] {
          const auto l0 = Clock::now();
          Status s = svc_->LandTimestep(scene_, v.get(), header, resp_);
          const double land_ms = MsSince(l0);
          if (s.ok()) {  // keep the buffer for the scene's next push
            std::lock_guard<std::mutex> lock(scene_->mu);
            // Left here by engines that copy (CUDA); the CPU engine took it.
            if (!scene_->deleted && !v->data.empty()) scene_->spare = std::move(v->data);
          }
          v->data = std::vector<float>();
          if (s.ok()) {
            const double ms = MsSince(t0_);
            resp_->set_elapsed_ms(ms);
            resp_->set_receive_ms(receive_ms);
            resp_->set_land_ms(land_ms);
            ++svc_->stats_.pushes;
            svc_->stats_.push_bytes += bytes;
            svc_->stats_.push.Add(ms);
            svc_->metrics_.OnTimestepLanded(header.scene(), bytes, ms, land_ms);
            spdlog::info("event=push scene={} step={} bytes={} ms={:.1f} receive_ms={:.1f} land_ms={:.1f} mb_per_s={:.0f}",
                         header.scene(), header.step(), bytes, ms, receive_ms, land_ms, bytes / 1e3 / std::max(ms, 1e-3));
            Finish(grpc::Status::OK);
          } else {
            Fail(s);
          }
        },
        /*bounded=*/false);
    if (!queued) Fail(engine::Unavailable("server is stopping"));
  }

  ServiceImpl* svc_;
  grpc::CallbackServerContext* ctx_;
  pb::PushTimestepResponse* resp_;
  Clock::time_point t0_;
  pb::PushTimestepRequest req_;
  std::shared_ptr<SceneState> scene_;
  std::unique_ptr<StagedPush> staged_;
};

grpc::ServerReadReactor<pb::PushTimestepRequest>* ServiceImpl::PushTimestep(grpc::CallbackServerContext* ctx,
                                                                            pb::PushTimestepResponse* resp) {
  if (Status s = Admit(ctx); !s.ok()) return new RejectedRead<pb::PushTimestepRequest>(ToGrpcStatus(s));
  return new PushReactor(this, ctx, resp);
}

Status ServiceImpl::LandTimestep(const std::shared_ptr<SceneState>& scene, engine::Volume* volume,
                                 const pb::TimestepHeader& header, pb::PushTimestepResponse* resp) {
  engine::NanPolicy nan;
  {
    std::lock_guard<std::mutex> lock(scene->mu);
    if (scene->deleted) return engine::NotFound("scene '" + scene->name + "' was deleted during the push");
    nan = scene->settings.view.metric.nan_policy;
  }
  // The CPU engine takes the pushed buffer as its resident copy; the CUDA
  // engine copies it to the device and leaves it for the next push's spare.
  auto resident = engine_->UploadOwned(std::move(*volume), nan);
  if (!resident.ok()) return resident.status().WithContext("step " + std::to_string(header.step()));
  const auto& r = **resident;
  pb::TimestepInfo info;
  info.set_step(header.step());
  info.set_nx(r.nx);
  info.set_ny(r.ny);
  info.set_nz(r.nz);
  info.set_sx(r.sx);
  info.set_sy(r.sy);
  info.set_sz(r.sz);
  info.set_dtype(header.dtype());
  info.set_bytes(header.total_bytes());
  info.set_value_min(r.value_min);
  info.set_value_max(r.value_max);
  info.set_nan_nodes(r.nan_nodes);
  info.set_device_bytes(r.device_bytes);
  info.set_received_unix_ms(UnixMs());
  *info.mutable_origin() = header.origin();
  uint64_t generation;
  bool auto_best;
  std::shared_ptr<const engine::ResidentVolume> old;  // released outside the lock
  {
    std::lock_guard<std::mutex> lock(scene->mu);
    old = std::move(scene->volume);
    scene->volume = std::move(resident).value();  // the atomic swap
    scene->info = info;
    generation = ++scene->generation;
    auto_best = scene->settings.auto_best_view;
  }
  *resp->mutable_timestep() = info;
  // The replaced timestep's storage, if no query still holds it, becomes the
  // next push's staging buffer (no page faults on a steady stream).
  std::vector<float> reclaimed = engine_->ReclaimStorage(std::move(old));
  if (!reclaimed.empty()) {
    std::lock_guard<std::mutex> lock(scene->mu);
    if (!scene->deleted && scene->spare.empty()) scene->spare = std::move(reclaimed);
  }
  if (auto_best) {
    executor_.Submit([this, scene, generation, work = metrics_.BeginWork(scene->name)] { AutoBestView(scene, generation); },
                     false);
  }
  return Status::Ok();
}

// ------------------------------------------------------------ queries

grpc::ServerUnaryReactor* ServiceImpl::EvaluateView(grpc::CallbackServerContext* ctx,
                                                    const pb::EvaluateViewRequest* req,
                                                    pb::EvaluateViewResponse* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  if (req->poses_size() < 1 || req->poses_size() > 100000) {
    return FinishNow(ctx, engine::InvalidArgument("poses has " + std::to_string(req->poses_size()) +
                                                  " entries: expected 1 to 100000"));
  }
  for (int i = 0; i < req->poses_size(); ++i) {
    if (Status s = wire::CheckPose(req->poses(i), "poses[" + std::to_string(i) + "]"); !s.ok()) return FinishNow(ctx, s);
  }
  if (auto snap = Take(*scene); !snap.ok()) return FinishNow(ctx, snap.status());
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  Submit(ctx, reactor, &stats_.evaluate, "EvaluateView",
         [this, req, resp, scene = *scene, t0](const engine::EvalControl& control) -> Status {
           VOPT_ASSIGN_OR_RETURN(Snapshot snap, Take(scene));
           std::vector<engine::Pose> poses;
           poses.reserve(req->poses_size());
           for (const auto& p : req->poses()) poses.push_back(wire::FromProto(p));
           const auto e0 = Clock::now();
           VOPT_ASSIGN_OR_RETURN(auto views, engine_->EvaluateViews(*snap.volume, snap.settings.view, poses, control));
           resp->set_engine_ms(metrics_.EngineTime(Metrics::kEvaluate, MsSince(e0)));
           stats_.evaluations += views.size();
           AttachCameras(snap, &views);
           for (const auto& v : views) wire::ToProto(v, resp->add_views());
           resp->set_step(snap.step);
           resp->set_engine(engine_desc_);
           resp->set_server_ms(MsSince(t0));
           return Status::Ok();
         });
  return reactor;
}

StatusOr<ServiceImpl::BestViewOut> ServiceImpl::RunBestView(
    const Snapshot& snap, const pb::BestViewRequest& req, const engine::EvalControl& control,
    const std::function<void(const pb::BestViewProgress&)>& progress) {
  if (req.reference_views() < 0 || req.reference_views() > 1000000) {
    return engine::InvalidArgument("reference_views " + std::to_string(req.reference_views()) +
                                   " invalid: must be in [0, 1000000] (0: 2000)");
  }
  // The scene's options with each field the request sets in its place
  // (field presence); unset fields keep the scene's.
  VOPT_ASSIGN_OR_RETURN(engine::OptimiserOptions opt,
                        wire::MergeOptimiser(snap.settings.optimiser, req.optimiser(), "optimiser"));
  BestViewOut out;
  out.effective = opt;
  out.effective.seeds.clear();
  for (const auto& p : req.seeds()) opt.seeds.push_back(wire::FromProto(p));
  if (!req.no_warm_start() && snap.last_best) {
    opt.seeds.push_back(*snap.last_best);
    out.warm_started = true;
  }
  VOPT_RETURN_IF_ERROR(engine::ValidateOptimiserOptions(opt).WithContext("optimiser"));
  int evaluations = 0;
  pb::BestViewProgress prog;
  prog.set_max_evals(opt.max_evals);
  prog.set_scan_views(opt.starts > 0 ? opt.coarse_views : 0);
  bool have_best = false;
  const bool maximise = opt.objective == engine::Objective::kMaximize;
  // The scan may run at its own image size (optimiser scan_width x scan_height).
  // A lower-resolution scan's values are not the query's: they count as
  // evaluations but never as the progress's best.
  auto make_evaluator = [&](const engine::ViewConfig& view, bool comparable) -> engine::BatchEvaluator {
    return [&, view, comparable](std::span<const engine::Pose> poses)
               -> StatusOr<std::vector<engine::ViewResult>> {
      if (control.cancelled && control.cancelled()) return engine::Cancelled("best-view search cancelled");
      const auto e0 = Clock::now();
      auto r = engine_->EvaluateViews(*snap.volume, view, poses, control);
      out.engine_ms += metrics_.EngineTime(Metrics::kBestView, MsSince(e0));
      if (r.ok()) {
        evaluations += static_cast<int>(r->size());
        stats_.evaluations += r->size();
        if (progress) {
          for (const auto& v : *r) {
            if (!comparable) break;
            const bool better = maximise ? v.mi.mi_bits > prog.best_mi_bits() : v.mi.mi_bits < prog.best_mi_bits();
            if (!have_best || better) {
              have_best = true;
              prog.set_best_mi_bits(v.mi.mi_bits);
              wire::ToProto(v.pose, prog.mutable_best_pose());
            }
          }
          prog.set_evaluations(evaluations);
          progress(prog);
        }
      }
      return r;
    };
  };
  const engine::BatchEvaluator evaluate = make_evaluator(snap.settings.view, true);
  engine::ViewConfig scan_view = snap.settings.view;
  if (opt.scan_width > 0 && opt.scan_height > 0) {
    scan_view.camera.width = opt.scan_width;
    scan_view.camera.height = opt.scan_height;
  }
  const engine::BatchEvaluator scan_evaluate = make_evaluator(scan_view, false);
  std::optional<engine::ReferenceOptions> reference;
  if (req.reference()) {
    reference.emplace();
    if (req.reference_views() > 0) reference->scan_views = req.reference_views();
  }
  VOPT_ASSIGN_OR_RETURN(engine::BestViewAnswer answer, engine::AnswerBestView(evaluate, opt, reference, scan_evaluate));
  out.result = std::move(answer.search);
  AttachCameras(snap, &out.result.views);
  out.result.best.camera = CameraOf(snap, snap.settings.view.camera, out.result.best.pose);
  if (answer.reference) {
    const engine::ReferenceResult& ref = *answer.reference;
    out.has_regret = true;
    out.regret.set_regret_bits(answer.regret.bits);
    out.regret.set_regret_fraction(answer.regret.fraction);
    out.regret.set_angle_deg(answer.regret.angle_deg);
    wire::ToProto(ref.best_pose, out.regret.mutable_reference_pose());
    out.regret.set_reference_mi_bits(ref.best_bits);
    out.regret.set_min_bits(ref.min_bits);
    out.regret.set_max_bits(ref.max_bits);
    out.regret.set_reference_evaluations(ref.evaluations);
  }
  return out;
}

void ServiceImpl::RecordBest(const Snapshot& snap, const BestViewOut& out, double elapsed_ms, bool notify) {
  pb::StepResult r;
  r.set_step(snap.step);
  wire::ToProto(out.result.pose, r.mutable_pose());
  r.set_mi_bits(out.result.best.mi.mi_bits);
  r.set_evaluations(out.result.evaluations);
  r.set_converged(out.result.converged);
  r.set_elapsed_ms(elapsed_ms);
  r.set_unix_ms(UnixMs());
  wire::ToProto(out.result.best.camera ? *out.result.best.camera
                                       : CameraOf(snap, snap.settings.view.camera, out.result.pose),
                r.mutable_camera());
  std::vector<std::shared_ptr<WriteStream<pb::SteeringPose>>> watchers;
  {
    std::lock_guard<std::mutex> lock(snap.scene->mu);
    if (snap.scene->deleted) return;
    if (snap.scene->generation == snap.generation) snap.scene->last_best = out.result.pose;
    auto& h = snap.scene->history;
    auto it = std::find_if(h.begin(), h.end(), [&](const pb::StepResult& x) { return x.step() == snap.step; });
    if (it != h.end()) {
      *it = r;
    } else {
      h.push_back(r);
      while (static_cast<int>(h.size()) > snap.scene->settings.history_size) h.pop_front();
    }
    if (notify) {
      auto& w = snap.scene->watchers;
      w.erase(std::remove_if(w.begin(), w.end(), [](const auto& s) { return s->closed(); }), w.end());
      watchers = w;
    }
  }
  if (!notify) return;
  pb::SteeringPose pose;
  pose.set_scene(snap.scene->name);
  pose.set_step(r.step());
  *pose.mutable_pose() = r.pose();
  pose.set_mi_bits(r.mi_bits());
  pose.set_evaluations(r.evaluations());
  pose.set_converged(r.converged());
  pose.set_elapsed_ms(r.elapsed_ms());
  pose.set_unix_ms(r.unix_ms());
  *pose.mutable_camera() = r.camera();
  for (auto& w : watchers) w->Send(pose);
}

void ServiceImpl::AutoBestView(std::shared_ptr<SceneState> scene, uint64_t generation) {
  auto snap = Take(scene);
  if (!snap.ok() || snap->generation != generation) return;  // a newer step has its own search
  const auto t0 = Clock::now();
  pb::BestViewRequest req;
  engine::EvalControl control;
  control.cancelled = [this, scene, generation] {
    std::lock_guard<std::mutex> lock(scene->mu);
    return scene->deleted || draining_.load();
  };
  auto out = RunBestView(*snap, req, control, nullptr);
  if (!out.ok()) {
    spdlog::warn("event=auto_best_view_failed scene={} step={} message=\"{}\"", scene->name, snap->step,
                 out.status().message());
    return;
  }
  const double ms = MsSince(t0);
  stats_.best.Add(ms);
  RecordBest(*snap, *out, ms, /*notify=*/true);
  spdlog::info("event=steering_pose scene={} step={} theta={:.4f} phi={:.4f} mi_bits={:.4f} evals={} ms={:.1f}",
               scene->name, snap->step, out->result.pose.theta, out->result.pose.phi, out->result.best.mi.mi_bits,
               out->result.evaluations, ms);
}

namespace {
void FillBestResponse(const ServiceImpl::BestViewOut& out, bool omit_views, pb::BestViewResponse* resp) {
  const engine::BestViewResult& r = out.result;
  wire::ToProto(r.pose, resp->mutable_pose());
  wire::ToProto(r.best, resp->mutable_best());
  resp->set_evaluations(r.evaluations);
  resp->set_scan_evaluations(r.scan_evaluations);
  *resp->mutable_effective_options() = wire::ToProto(out.effective);
  resp->set_starts(r.starts);
  resp->set_converged(r.converged);
  if (!omit_views) {
    for (const auto& v : r.views) wire::ToProto(v, resp->add_views());
  }
  resp->set_engine_ms(out.engine_ms);
  resp->set_warm_started(out.warm_started);
  if (out.has_regret) *resp->mutable_regret() = out.regret;
}
}  // namespace

grpc::ServerUnaryReactor* ServiceImpl::BestView(grpc::CallbackServerContext* ctx, const pb::BestViewRequest* req,
                                                pb::BestViewResponse* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  for (int i = 0; i < req->seeds_size(); ++i) {
    if (Status s = wire::CheckPose(req->seeds(i), "seeds[" + std::to_string(i) + "]"); !s.ok()) return FinishNow(ctx, s);
  }
  if (auto snap = Take(*scene); !snap.ok()) return FinishNow(ctx, snap.status());
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  Submit(ctx, reactor, &stats_.best, "BestView",
         [this, req, resp, scene = *scene, t0](const engine::EvalControl& control) -> Status {
           VOPT_ASSIGN_OR_RETURN(Snapshot snap, Take(scene));
           VOPT_ASSIGN_OR_RETURN(BestViewOut out, RunBestView(snap, *req, control, nullptr));
           FillBestResponse(out, req->omit_views(), resp);
           resp->set_step(snap.step);
           resp->set_engine(engine_desc_);
           resp->set_server_ms(MsSince(t0));
           RecordBest(snap, out, MsSince(t0), false);
           return Status::Ok();
         });
  return reactor;
}

grpc::ServerWriteReactor<pb::BestViewEvent>* ServiceImpl::BestViewStream(grpc::CallbackServerContext* ctx,
                                                                         const pb::BestViewRequest* req) {
  auto reject = [](const Status& s) { return new RejectedWrite<pb::BestViewEvent>(ToGrpcStatus(s)); };
  if (Status s = Admit(ctx); !s.ok()) return reject(s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return reject(scene.status());
  for (int i = 0; i < req->seeds_size(); ++i) {
    if (Status s = wire::CheckPose(req->seeds(i), "seeds[" + std::to_string(i) + "]"); !s.ok()) return reject(s);
  }
  if (auto snap = Take(*scene); !snap.ok()) return reject(snap.status());
  auto stream = WriteStream<pb::BestViewEvent>::Create(16);
  const auto t0 = Clock::now();
  SubmitStream<pb::BestViewEvent>(
      ctx, stream, &stats_.best, "BestViewStream",
      // A copy: *req goes with the call, which a cancel may end mid-search.
      [this, req = std::make_shared<const pb::BestViewRequest>(*req), stream, scene = *scene,
       t0](const engine::EvalControl& control) -> Status {
        VOPT_ASSIGN_OR_RETURN(Snapshot snap, Take(scene));
        auto progress = [&](const pb::BestViewProgress& p) {
          pb::BestViewEvent e;
          *e.mutable_progress() = p;
          stream->Send(std::move(e), /*replace_last=*/true);
        };
        VOPT_ASSIGN_OR_RETURN(BestViewOut out, RunBestView(snap, *req, control, progress));
        pb::BestViewEvent e;
        auto* resp = e.mutable_result();
        FillBestResponse(out, req->omit_views(), resp);
        resp->set_step(snap.step);
        resp->set_engine(engine_desc_);
        resp->set_server_ms(MsSince(t0));
        RecordBest(snap, out, MsSince(t0), false);
        stream->Send(std::move(e));
        return Status::Ok();
      });
  return stream.get();
}

Status ServiceImpl::RunMap(const Snapshot& snap, const pb::MapViewsRequest& req, const engine::EvalControl& control,
                           pb::MapViewsResponse* resp, const std::function<void(int64_t, int64_t)>& progress) {
  std::vector<engine::Pose> poses;
  if (req.view_set_case() == pb::MapViewsRequest::kFibonacci) {
    poses = engine::FibonacciViews(req.fibonacci());
    resp->set_set_name("fibonacci");
    resp->set_label(std::to_string(req.fibonacci()));
  } else {
    const int nt = req.has_grid() ? req.grid().n_theta() : 36;
    const int np = req.has_grid() ? req.grid().n_phi() : 36;
    poses = engine::GridViews(nt, np);
    resp->set_set_name("grid");
    resp->set_label(std::to_string(nt) + "x" + std::to_string(np));
  }
  double engine_ms = 0;
  engine::BatchEvaluator evaluate = [&](std::span<const engine::Pose> batch)
      -> StatusOr<std::vector<engine::ViewResult>> {
    if (control.cancelled && control.cancelled()) return engine::Cancelled("map cancelled");
    const auto e0 = Clock::now();
    auto views = engine_->EvaluateViews(*snap.volume, snap.settings.view, batch, control);
    engine_ms += metrics_.EngineTime(Metrics::kMap, MsSince(e0));
    if (views.ok()) stats_.evaluations += views->size();
    return views;
  };
  std::function<void(size_t, size_t)> on_batch;
  if (progress) on_batch = [&](size_t d, size_t n) { progress(static_cast<int64_t>(d), static_cast<int64_t>(n)); };
  VOPT_ASSIGN_OR_RETURN(engine::MapAnswer map, engine::AnswerMap(evaluate, poses, on_batch));
  AttachCameras(snap, &map.views);
  for (const auto& v : map.views) wire::ToProto(v, resp->add_views());
  const int best = map.ranking.best, worst = map.ranking.worst;
  resp->set_best_index(best);
  resp->set_worst_index(worst);
  resp->set_step(snap.step);
  resp->set_engine(engine_desc_);
  resp->set_engine_ms(engine_ms);
  return Status::Ok();
}

namespace {
Status CheckMapRequest(const pb::MapViewsRequest& req) {
  if (req.view_set_case() == pb::MapViewsRequest::kFibonacci) {
    if (req.fibonacci() < 1 || req.fibonacci() > 1000000) {
      return engine::InvalidArgument("fibonacci " + std::to_string(req.fibonacci()) + " invalid: must be in [1, 1000000]");
    }
  } else if (req.has_grid()) {
    const auto& g = req.grid();
    if (g.n_theta() < 1 || g.n_phi() < 1 || static_cast<int64_t>(g.n_theta()) * g.n_phi() > 1000000) {
      return engine::InvalidArgument("grid " + std::to_string(g.n_theta()) + "x" + std::to_string(g.n_phi()) +
                                     " invalid: each side >= 1, at most 1000000 views");
    }
  }
  return Status::Ok();
}
}  // namespace

grpc::ServerUnaryReactor* ServiceImpl::MapViews(grpc::CallbackServerContext* ctx, const pb::MapViewsRequest* req,
                                                pb::MapViewsResponse* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  if (Status s = CheckMapRequest(*req); !s.ok()) return FinishNow(ctx, s);
  if (auto snap = Take(*scene); !snap.ok()) return FinishNow(ctx, snap.status());
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  Submit(ctx, reactor, &stats_.map, "MapViews",
         [this, req, resp, scene = *scene, t0](const engine::EvalControl& control) -> Status {
           VOPT_ASSIGN_OR_RETURN(Snapshot snap, Take(scene));
           VOPT_RETURN_IF_ERROR(RunMap(snap, *req, control, resp, nullptr));
           resp->set_server_ms(MsSince(t0));
           return Status::Ok();
         });
  return reactor;
}

grpc::ServerWriteReactor<pb::MapViewsEvent>* ServiceImpl::MapViewsStream(grpc::CallbackServerContext* ctx,
                                                                         const pb::MapViewsRequest* req) {
  auto reject = [](const Status& s) { return new RejectedWrite<pb::MapViewsEvent>(ToGrpcStatus(s)); };
  if (Status s = Admit(ctx); !s.ok()) return reject(s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return reject(scene.status());
  if (Status s = CheckMapRequest(*req); !s.ok()) return reject(s);
  if (auto snap = Take(*scene); !snap.ok()) return reject(snap.status());
  auto stream = WriteStream<pb::MapViewsEvent>::Create(16);
  const auto t0 = Clock::now();
  SubmitStream<pb::MapViewsEvent>(
      ctx, stream, &stats_.map, "MapViewsStream",
      [this, req = std::make_shared<const pb::MapViewsRequest>(*req), stream, scene = *scene,
       t0](const engine::EvalControl& control) -> Status {
        VOPT_ASSIGN_OR_RETURN(Snapshot snap, Take(scene));
        pb::MapViewsEvent e;
        auto* resp = e.mutable_result();
        VOPT_RETURN_IF_ERROR(RunMap(snap, *req, control, resp, [&](int64_t done, int64_t total) {
          pb::MapViewsEvent p;
          p.mutable_progress()->set_done(done);
          p.mutable_progress()->set_total(total);
          stream->Send(std::move(p), true);
        }));
        resp->set_server_ms(MsSince(t0));
        stream->Send(std::move(e));
        return Status::Ok();
      });
  return stream.get();
}

grpc::ServerUnaryReactor* ServiceImpl::RenderView(grpc::CallbackServerContext* ctx, const pb::RenderViewRequest* req,
                                                  pb::RenderViewResponse* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return FinishNow(ctx, scene.status());
  if (Status s = wire::CheckPose(req->pose(), "pose"); !s.ok()) return FinishNow(ctx, s);
  if (req->width() < 0 || req->width() > 16384 || req->height() < 0 || req->height() > 16384) {
    return FinishNow(ctx, engine::InvalidArgument("width x height " + std::to_string(req->width()) + "x" +
                                                  std::to_string(req->height()) +
                                                  " invalid: each in [1, 16384] (0: the scene's)"));
  }
  if (auto snap = Take(*scene); !snap.ok()) return FinishNow(ctx, snap.status());
  auto* reactor = ctx->DefaultReactor();
  Submit(ctx, reactor, &stats_.render, "RenderView",
         [this, req, resp, scene = *scene](const engine::EvalControl& control) -> Status {
           VOPT_ASSIGN_OR_RETURN(Snapshot snap, Take(scene));
           engine::ViewConfig view = snap.settings.view;
           if (req->width() > 0) view.camera.width = req->width();
           if (req->height() > 0) view.camera.height = req->height();
           engine::Pose pose = wire::FromProto(req->pose());
           if (req->use_best_pose()) {
             if (!snap.last_best) {
               return engine::FailedPrecondition("use_best_pose: scene '" + snap.scene->name + "' has no best pose yet");
             }
             pose = *snap.last_best;
           }
           const auto e0 = Clock::now();
           VOPT_ASSIGN_OR_RETURN(engine::Image img, engine_->Render(*snap.volume, view, pose, control));
           resp->set_engine_ms(metrics_.EngineTime(Metrics::kRender, MsSince(e0)));
           VOPT_ASSIGN_OR_RETURN(auto png, engine::EncodePng(img));
           resp->set_png(png.data(), png.size());
           resp->set_width(img.width);
           resp->set_height(img.height);
           wire::ToProto(engine::CanonicalPose(pose), resp->mutable_pose());
           wire::ToProto(CameraOf(snap, view.camera, pose), resp->mutable_camera());
           resp->set_step(snap.step);
           return Status::Ok();
         });
  return reactor;
}

grpc::ServerWriteReactor<pb::SteeringPose>* ServiceImpl::WatchBestView(grpc::CallbackServerContext* ctx,
                                                                       const pb::WatchBestViewRequest* req) {
  auto reject = [](const Status& s) { return new RejectedWrite<pb::SteeringPose>(ToGrpcStatus(s)); };
  if (Status s = Admit(ctx); !s.ok()) return reject(s);
  auto scene = FindScene(req->scene(), "scene");
  if (!scene.ok()) return reject(scene.status());
  auto stream = WriteStream<pb::SteeringPose>::Create(64);
  std::optional<pb::SteeringPose> latest;
  {
    std::lock_guard<std::mutex> lock((*scene)->mu);
    if (req->send_latest() && !(*scene)->history.empty()) {
      const auto& h = (*scene)->history.back();
      pb::SteeringPose p;
      p.set_scene((*scene)->name);
      p.set_step(h.step());
      *p.mutable_pose() = h.pose();
      p.set_mi_bits(h.mi_bits());
      p.set_evaluations(h.evaluations());
      p.set_converged(h.converged());
      p.set_elapsed_ms(h.elapsed_ms());
      p.set_unix_ms(h.unix_ms());
      *p.mutable_camera() = h.camera();
      latest = p;
    }
    (*scene)->watchers.push_back(stream);
  }
  if (latest) stream->Send(*latest);
  spdlog::info("event=watch_started scene={}", req->scene());
  return stream.get();
}

grpc::ServerUnaryReactor* ServiceImpl::GetStats(grpc::CallbackServerContext* ctx, const pb::GetStatsRequest*,
                                                pb::Stats* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  resp->set_engine(engine_desc_);
  resp->set_pushes(stats_.pushes);
  resp->set_pushes_failed(stats_.pushes_failed);
  resp->set_push_bytes(stats_.push_bytes);
  resp->set_queries(stats_.queries);
  resp->set_queries_failed(stats_.queries_failed);
  resp->set_queries_rejected(stats_.queries_rejected);
  resp->set_evaluations(stats_.evaluations);
  stats_.push.Fill(resp->mutable_push_latency());
  stats_.evaluate.Fill(resp->mutable_evaluate_latency());
  stats_.best.Fill(resp->mutable_best_view_latency());
  stats_.map.Fill(resp->mutable_map_latency());
  stats_.render.Fill(resp->mutable_render_latency());
  const engine::MemoryInfo mem = engine_->Memory();
  resp->set_device_total_bytes(mem.total_bytes);
  resp->set_device_free_bytes(mem.free_bytes);
  uint64_t held = 0;  // the scenes' current timesteps (the engine may count more)
  uint64_t spare = 0;
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    for (auto& [k, s] : scenes_) {
      std::lock_guard<std::mutex> l2(s->mu);
      if (s->volume) held += s->volume->device_bytes;
      spare += s->spare.size() * sizeof(float);
    }
  }
  resp->set_resident_bytes(std::max<uint64_t>(mem.resident_bytes, held));
  resp->set_spare_bytes(spare);
  resp->set_staging_bytes(staging_.bytes.load());
  resp->set_pushes_in_progress(staging_.pushes.load());
  int watchers = 0;
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    resp->set_scenes(static_cast<int>(scenes_.size()));
    for (auto& [k, s] : scenes_) {
      std::lock_guard<std::mutex> l2(s->mu);
      for (auto& w : s->watchers) watchers += w->closed() ? 0 : 1;
    }
  }
  resp->set_watchers(watchers);
  resp->set_queue_depth(static_cast<int>(executor_.depth()));
  resp->set_uptime_s(std::chrono::duration<double>(Clock::now() - started_).count());
  return FinishNow(ctx, Status::Ok());
}

// ------------------------------------------------------------ metrics

// Read at each /metrics scrape (on the exposer's thread), as GetStats reads
// them.
Metrics::Gauges ServiceImpl::SampleGauges() const {
  Metrics::Gauges g;
  const engine::MemoryInfo mem = engine_->Memory();
  g.device_total_bytes = mem.total_bytes;
  g.device_free_bytes = mem.free_bytes;
  uint64_t held = 0;
  {
    std::lock_guard<std::mutex> lock(scenes_mu_);
    g.scenes = static_cast<int64_t>(scenes_.size());
    for (auto& [k, s] : scenes_) {
      std::lock_guard<std::mutex> l2(s->mu);
      if (s->volume) held += s->volume->device_bytes;
    }
  }
  g.resident_bytes = std::max<uint64_t>(mem.resident_bytes, held);
  g.staging_bytes = staging_.bytes.load();
  g.executor_depth = static_cast<int64_t>(executor_.depth());
  return g;
}

}  // namespace vopt::server
