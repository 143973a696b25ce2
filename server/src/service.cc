#include "service.h"
#include "vopt/engine/number_text.h"

#include <spdlog/spdlog.h>

#include <unistd.h>

#include <algorithm>
#include <thread>

#include "auth.h"
#include "core_convert.h"
#include "vopt/core/paced_sink.h"
#include "status_map.h"
#include "vopt/engine/io.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/view_sets.h"

namespace vopt::server {

using engine::Status;
using engine::StatusOr;
using Clock = std::chrono::steady_clock;

namespace {

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

grpc::ServerUnaryReactor* FinishNow(grpc::CallbackServerContext* ctx, const Status& s) {
  auto* r = ctx->DefaultReactor();
  r->Finish(ToGrpcStatus(s));
  return r;
}

// A unary call's cancellation and deadline (ctx lives until Finish), and
// its client (ClientOf: whose share it counts against).
core::QueryControl ControlOf(grpc::CallbackServerContext* ctx, std::string client) {
  core::QueryControl c;
  c.cancelled = [ctx] { return ctx->IsCancelled(); };
  c.deadline = ctx->deadline();
  c.client = std::move(client);
  return c;
}

// A streaming call's: gRPC frees ctx once the reactor's OnDone runs, which a
// client's cancel brings on while the query may still be queued or running,
// so the query never touches ctx: the deadline is taken now, a cancel is
// seen through the stream (kept alive by the query).
template <class T>
core::QueryControl ControlOf(grpc::CallbackServerContext* ctx, const std::shared_ptr<WriteStream<T>>& stream,
                             std::string client) {
  core::QueryControl c;
  c.cancelled = [stream] { return stream->closed(); };
  c.deadline = ctx->deadline();
  c.client = std::move(client);
  return c;
}

Status CheckSeeds(const pb::BestViewRequest& req) {
  for (int i = 0; i < req.seeds_size(); ++i) {
    VOPT_RETURN_IF_ERROR(wire::CheckPose(req.seeds(i), "seeds[" + std::to_string(i) + "]"));
  }
  return Status::Ok();
}

// The request's query: its optimiser fields over the scene's, its seeds,
// warm start and reference scan.
StatusOr<core::BestViewQuery> QueryOf(const pb::BestViewRequest& req) {
  VOPT_RETURN_IF_ERROR(CheckSeeds(req));
  if (req.reference_views() < 0 || req.reference_views() > engine::kMaxReferenceViews) {
    return engine::InvalidArgument("reference_views " + std::to_string(req.reference_views()) + " invalid: must be in [0, " +
                                   std::to_string(engine::kMaxReferenceViews) + "] (0: 2000)");
  }
  core::BestViewQuery q;
  VOPT_ASSIGN_OR_RETURN(q.overrides, wire::FromProto(req.optimiser(), "optimiser"));
  for (const auto& p : req.seeds()) q.seeds.push_back(wire::FromProto(p));
  q.warm_start = !req.no_warm_start();
  if (req.reference()) {
    q.reference.emplace();
    if (req.reference_views() > 0) q.reference->scan_views = req.reference_views();
    q.reference->setting_width = req.setting_width();
    q.reference->setting_height = req.setting_height();
    if (req.setting_step_factor() != 0) q.reference->setting_step_factor = req.setting_step_factor();
    VOPT_RETURN_IF_ERROR(engine::ValidateReferenceOptions(*q.reference));
  } else if (req.setting_width() != 0 || req.setting_height() != 0) {
    return engine::InvalidArgument("setting_width " + std::to_string(req.setting_width()) + " x setting_height " +
                                   std::to_string(req.setting_height()) + " needs reference: the setting error is "
                                   "measured with the reference scan");
  }
  return q;
}

// The map request's view set, checked.
StatusOr<std::vector<engine::Pose>> PosesOf(const pb::MapViewsRequest& req, pb::MapViewsResponse* resp) {
  const std::string most = std::to_string(engine::kMaxMapViews);
  if (req.view_set_case() == pb::MapViewsRequest::kFibonacci) {
    if (req.fibonacci() < 1 || req.fibonacci() > engine::kMaxMapViews) {
      return engine::InvalidArgument("fibonacci " + std::to_string(req.fibonacci()) + " invalid: must be in [1, " + most + "]");
    }
    resp->set_set_name("fibonacci");
    resp->set_label(std::to_string(req.fibonacci()));
    return engine::FibonacciViews(req.fibonacci());
  }
  const int nt = req.has_grid() ? req.grid().n_theta() : 36;
  const int np = req.has_grid() ? req.grid().n_phi() : 36;
  if (nt < 1 || np < 1 || static_cast<int64_t>(nt) * np > engine::kMaxMapViews) {
    return engine::InvalidArgument("grid " + std::to_string(nt) + "x" + std::to_string(np) +
                                   " invalid: each side >= 1, at most " + most + " views");
  }
  resp->set_set_name("grid");
  resp->set_label(std::to_string(nt) + "x" + std::to_string(np));
  return engine::GridViews(nt, np);
}

void FillMap(const core::MapReply& r, const std::string& engine, pb::MapViewsResponse* resp) {
  for (const auto& v : r.map.views) wire::ToProto(v, resp->add_views());
  resp->set_best_index(r.map.ranking.best);
  resp->set_worst_index(r.map.ranking.worst);
  resp->set_step(r.step);
  resp->set_engine(engine);
  resp->set_engine_ms(r.engine_ms);
}

// WatchBestView's stream as the core's sink.
class WatchSink : public core::SteeringSink {
 public:
  WatchSink(std::shared_ptr<WriteStream<pb::SteeringPose>> s, Metrics* metrics)
      : stream_(std::move(s)), metrics_(metrics) {}
  void OnPose(const std::string& scene, const core::StepResult& r) override {
    pb::SteeringPose p;
    ToProto(scene, r, &p);
    if (stream_->Send(std::move(p)) && !r.interpolated) metrics_->OnPosePublished(scene);
  }
  void OnEnd(const Status& s) override { stream_->Close(ToGrpcStatus(s)); }
  bool closed() const override { return stream_->closed(); }

 private:
  std::shared_ptr<WriteStream<pb::SteeringPose>> stream_;
  Metrics* metrics_;
};

}  // namespace

// ------------------------------------------------------------ lifecycle

ServiceImpl::ServiceImpl(const ServerOptions& options, Gate gate, MpiRole* role)
    : options_(options), gate_(std::move(gate)), role_(role), push_(options, role, &in_flight_, &metrics_) {}

ServiceImpl::~ServiceImpl() {
  metrics_.SetGaugeSource(nullptr);  // no scrape reads the core from here on
  core_.reset();                     // its workers report to metrics_
}

Status ServiceImpl::Init() {
  if (role_ && role_->rank() > 0) {  // bricks only: no engine calls, no scenes here
    ready_ = true;
    return Status::Ok();
  }
  std::string note;
  auto e = role_ ? StatusOr<std::unique_ptr<engine::Engine>>(role_->TakeEngine())
                 : engine::CreateEngine(options_.engine, options_.engine_options, &note);
  if (!e.ok()) return e.status().WithContext("creating the engine");
  engine_desc_ = (*e)->description();
  if (!note.empty()) spdlog::warn("event=engine_fallback requested={} note=\"{}\"", engine::ToString(options_.engine), note);
  core::CoreOptions co;
  co.max_scenes = options_.max_scenes;
  co.max_resident_bytes = options_.max_resident_bytes;
  if (co.max_resident_bytes == 0) {
    const engine::MemoryInfo mem = (*e)->Memory();
    const uint64_t host = static_cast<uint64_t>(sysconf(_SC_PHYS_PAGES)) * static_cast<uint64_t>(sysconf(_SC_PAGE_SIZE));
    co.max_resident_bytes = mem.total_bytes > 0 ? mem.total_bytes / 10 * 9 : host / 10 * 8;
  }
  max_resident_bytes_ = co.max_resident_bytes;
  co.max_queued_queries = std::max(1, options_.max_concurrent_queries);
  co.max_client_queries = MaxClientQueries(options_);
  co.on_engine_call = [this](core::CoreOptions::Call call, double ms, size_t) {
    static constexpr Metrics::EngineCall kKinds[] = {Metrics::kEvaluate, Metrics::kBestView, Metrics::kMap,
                                                     Metrics::kRender, Metrics::kUpload};
    metrics_.EngineTime(kKinds[call], ms);
  };
  co.begin_work = [this](const std::string& scene) -> std::shared_ptr<void> { return metrics_.BeginWork(scene); };
  co.state_dir = options_.state_dir;
  core_ = std::make_unique<core::SceneCore>(std::move(e).value(), std::move(co));
  spdlog::info("event=engine_ready engine=\"{}\"", engine_desc_);
  auto state = core_->LoadState();
  if (!state.ok()) return state.status().WithContext("--state-dir");
  for (const auto& f : state->removed) spdlog::info("event=state_removed file=\"{}\"", engine::WithoutControlBytes(f));
  for (const auto& f : state->skipped) spdlog::warn("event=state_skipped reason=\"{}\"", engine::WithoutControlBytes(f));
  if (!options_.state_dir.empty()) {
    for (const auto& v : core_->ListScenes()) {
      metrics_.OnSceneCreated(v.name);
      (void)core_->Watch(v.name, metrics_.steering_observer(), false);  // steering-quality series
    }
    spdlog::info("event=state_loaded dir=\"{}\" scenes={} timesteps={} skipped={} ms={:.0f}",
                 engine::WithoutControlBytes(options_.state_dir), state->scenes, state->timesteps,
                 state->skipped.size(), state->ms);
  }
  push_.core = core_.get();
  if (role_) role_->SetCore(core_.get());
  metrics_.SetGaugeSource([this] { return SampleGauges(); });
  ready_ = true;
  return Status::Ok();
}

void ServiceImpl::BeginDrain() {
  draining_ = true;
  if (role_) role_->Stop(engine::Unavailable("server is draining"));
  if (core_) core_->BeginDrain();
}

bool ServiceImpl::WaitInFlight(std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  while (in_flight_.load() > 0) {
    if (Clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return !core_ || core_->WaitIdle(std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()));
}

Status ServiceImpl::NotLeader() const { return NotLeaderStatus(*role_); }

Status ServiceImpl::Admit(grpc::CallbackServerContext* ctx, const Acl::Caller** caller, bool push) const {
  if (Status s = gate_.Check(ctx->client_metadata(), caller); !s.ok()) return s;
  if (!push && role_ && role_->rank() > 0) return NotLeader();
  if (!ready_) return engine::Unavailable("server is starting");
  if (draining_) return engine::Unavailable("server is draining");
  return Status::Ok();
}

Status ServiceImpl::AdmitScene(grpc::CallbackServerContext* ctx, const std::string& scene, const char* field,
                               AclAction action, std::string* client) const {
  const Acl::Caller* caller = nullptr;
  VOPT_RETURN_IF_ERROR(Admit(ctx, &caller));
  VOPT_RETURN_IF_ERROR(wire::CheckSceneName(scene, field));
  VOPT_RETURN_IF_ERROR(Permit(caller, scene, action));
  if (client != nullptr) *client = ClientOf(*ctx, caller);
  return Status::Ok();
}

void ServiceImpl::Finished(const char* what, const Status& s, Clock::time_point t0, LatencyRecorder* lat) {
  const double ms = MsSince(t0);
  if (s.ok()) {
    lat->Add(ms);
  } else {
    spdlog::info("event=query_failed rpc={} code={} ms={:.2f} message=\"{}\"", what, engine::StatusCodeName(s.code()),
                 ms, engine::WithoutControlBytes(s.message()));
  }
}

// ------------------------------------------------------------ scenes

grpc::ServerUnaryReactor* ServiceImpl::CreateScene(grpc::CallbackServerContext* ctx,
                                                   const pb::CreateSceneRequest* req, pb::Scene* resp) {
  if (Status s = AdmitScene(ctx, req->name(), "name", kAclPush); !s.ok()) return FinishNow(ctx, s);
  auto settings = wire::FromProto(req->config(), "config", core_->DefaultSearch(), core_->DefaultAutoBudgetMs());
  if (!settings.ok()) return FinishNow(ctx, settings.status());
  auto view = core_->CreateScene(req->name(), std::move(settings).value());
  if (!view.ok()) return FinishNow(ctx, view.status());
  metrics_.OnSceneCreated(req->name());
  (void)core_->Watch(req->name(), metrics_.steering_observer(), false);  // steering-quality series
  ToProto(*view, engine_desc_, resp);
  spdlog::info("event=scene_created scene={}", req->name());
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::GetScene(grpc::CallbackServerContext* ctx, const pb::GetSceneRequest* req,
                                                pb::Scene* resp) {
  if (Status s = AdmitScene(ctx, req->name(), "name", kAclQuery); !s.ok()) return FinishNow(ctx, s);
  auto view = core_->GetScene(req->name());
  if (!view.ok()) return FinishNow(ctx, view.status());
  ToProto(*view, engine_desc_, resp);
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::ListScenes(grpc::CallbackServerContext* ctx, const pb::ListScenesRequest*,
                                                  pb::ListScenesResponse* resp) {
  const Acl::Caller* caller = nullptr;
  if (Status s = Admit(ctx, &caller); !s.ok()) return FinishNow(ctx, s);
  for (const auto& v : core_->ListScenes()) {
    if (!caller || caller->May(v.name, kAclQuery)) ToProto(v, engine_desc_, resp->add_scenes());  // only the ones it may query
  }
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::UpdateScene(grpc::CallbackServerContext* ctx,
                                                   const pb::UpdateSceneRequest* req, pb::Scene* resp) {
  if (Status s = AdmitScene(ctx, req->name(), "name", kAclPush); !s.ok()) return FinishNow(ctx, s);
  auto before = core_->GetScene(req->name());
  if (!before.ok()) return FinishNow(ctx, before.status());
  auto settings = wire::FromProto(req->config(), "config", core_->DefaultSearch(), core_->DefaultAutoBudgetMs());
  if (!settings.ok()) return FinishNow(ctx, settings.status());
  const bool nan_changed = before->settings.view.metric.nan_policy != settings->view.metric.nan_policy;
  auto view = core_->UpdateScene(req->name(), std::move(settings).value());
  if (!view.ok()) return FinishNow(ctx, view.status());
  spdlog::info("event=scene_updated scene={}{}", req->name(),
               nan_changed ? " note=\"nan policy applies from the next push\"" : "");
  ToProto(*view, engine_desc_, resp);
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerReadReactor<pb::PushTimestepRequest>* ServiceImpl::PushTimestep(grpc::CallbackServerContext* ctx,
                                                                            pb::PushTimestepResponse* resp) {
  const Acl::Caller* caller = nullptr;
  if (Status s = Admit(ctx, &caller, /*push=*/true); !s.ok()) {
    return new RejectedRead<pb::PushTimestepRequest>(ToGrpcStatus(s));
  }
  return StartPush(push_, ctx, resp, caller);
}

grpc::ServerUnaryReactor* ServiceImpl::GetUploadOffset(grpc::CallbackServerContext* ctx,
                                                       const pb::GetUploadOffsetRequest* req,
                                                       pb::GetUploadOffsetResponse* resp) {
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclPush); !s.ok()) return FinishNow(ctx, s);
  if (Status s = wire::CheckSceneName(req->upload_id(), "upload_id"); !s.ok()) return FinishNow(ctx, s);
  const auto held = push_.held.OffsetOf(req->scene(), req->upload_id(), HeldUploads::kCloseWait);
  resp->set_offset(held.received);
  resp->set_total_bytes(held.total);
  return FinishNow(ctx, Status::Ok());
}

grpc::ServerUnaryReactor* ServiceImpl::DeleteScene(grpc::CallbackServerContext* ctx,
                                                   const pb::DeleteSceneRequest* req, pb::DeleteSceneResponse*) {
  if (Status s = AdmitScene(ctx, req->name(), "name", kAclDelete); !s.ok()) return FinishNow(ctx, s);
  if (Status s = core_->DeleteScene(req->name()); !s.ok()) return FinishNow(ctx, s);
  metrics_.OnSceneDeleted(req->name());
  spdlog::info("event=scene_deleted scene={}", req->name());
  return FinishNow(ctx, Status::Ok());
}

// ------------------------------------------------------------ queries

grpc::ServerUnaryReactor* ServiceImpl::EvaluateView(grpc::CallbackServerContext* ctx,
                                                    const pb::EvaluateViewRequest* req,
                                                    pb::EvaluateViewResponse* resp) {
  std::string client;
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery, &client); !s.ok()) return FinishNow(ctx, s);
  if (req->poses_size() < 1 || req->poses_size() > engine::kMaxEvaluatePoses) {
    return FinishNow(ctx, engine::InvalidArgument("poses has " + std::to_string(req->poses_size()) +
                                                  " entries: expected 1 to " + std::to_string(engine::kMaxEvaluatePoses)));
  }
  std::vector<engine::Pose> poses;
  for (int i = 0; i < req->poses_size(); ++i) {
    if (Status s = wire::CheckPose(req->poses(i), "poses[" + std::to_string(i) + "]"); !s.ok()) return FinishNow(ctx, s);
    poses.push_back(wire::FromProto(req->poses(i)));
  }
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  ++in_flight_;
  core_->Evaluate(req->scene(), std::move(poses), ControlOf(ctx, client), [=, this](StatusOr<core::EvaluateReply> r) {
    Finished("EvaluateView", r.status(), t0, &stats_.evaluate);
    if (r.ok()) {
      for (const auto& v : r->views) wire::ToProto(v, resp->add_views());
      resp->set_engine_ms(r->engine_ms);
      resp->set_step(r->step);
      resp->set_engine(engine_desc_);
      resp->set_server_ms(MsSince(t0));
    }
    reactor->Finish(ToGrpcStatus(r.status()));
    --in_flight_;
  });
  return reactor;
}

grpc::ServerUnaryReactor* ServiceImpl::BestView(grpc::CallbackServerContext* ctx, const pb::BestViewRequest* req,
                                                pb::BestViewResponse* resp) {
  std::string client;
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery, &client); !s.ok()) return FinishNow(ctx, s);
  auto query = QueryOf(*req);
  if (!query.ok()) return FinishNow(ctx, query.status());
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  const bool omit = req->omit_views();
  ++in_flight_;
  core_->BestView(req->scene(), std::move(query).value(), ControlOf(ctx, client),
                  [=, this](StatusOr<core::BestViewReply> r) {
                    Finished("BestView", r.status(), t0, &stats_.best);
                    if (r.ok()) {
                      ToProto(*r, omit, resp);
                      resp->set_engine(engine_desc_);
                      resp->set_server_ms(MsSince(t0));
                    }
                    reactor->Finish(ToGrpcStatus(r.status()));
                    --in_flight_;
                  });
  return reactor;
}

grpc::ServerWriteReactor<pb::BestViewEvent>* ServiceImpl::BestViewStream(grpc::CallbackServerContext* ctx,
                                                                         const pb::BestViewRequest* req) {
  auto reject = [](const Status& s) { return new RejectedWrite<pb::BestViewEvent>(ToGrpcStatus(s)); };
  std::string client;
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery, &client); !s.ok()) return reject(s);
  auto query = QueryOf(*req);
  if (!query.ok()) return reject(query.status());
  auto stream = WriteStream<pb::BestViewEvent>::Create(16);
  query->progress = [stream](const core::BestViewProgress& p) {
    pb::BestViewEvent e;
    auto* g = e.mutable_progress();
    g->set_evaluations(p.evaluations);
    g->set_max_evals(p.max_evals);
    g->set_scan_views(p.scan_views);
    if (p.have_best) {
      wire::ToProto(p.best_pose, g->mutable_best_pose());
      g->set_best_mi_bits(p.best_bits);
    }
    stream->Send(std::move(e), /*replace_last=*/true);
  };
  const auto t0 = Clock::now();
  const bool omit = req->omit_views();
  ++in_flight_;
  core_->BestView(req->scene(), std::move(query).value(), ControlOf(ctx, stream, client),
                  [=, this](StatusOr<core::BestViewReply> r) {
                    Finished("BestViewStream", r.status(), t0, &stats_.best);
                    if (r.ok()) {
                      pb::BestViewEvent e;
                      ToProto(*r, omit, e.mutable_result());
                      e.mutable_result()->set_engine(engine_desc_);
                      e.mutable_result()->set_server_ms(MsSince(t0));
                      stream->Send(std::move(e));
                    }
                    stream->Close(ToGrpcStatus(r.status()));
                    --in_flight_;
                  });
  return stream.get();
}

grpc::ServerUnaryReactor* ServiceImpl::MapViews(grpc::CallbackServerContext* ctx, const pb::MapViewsRequest* req,
                                                pb::MapViewsResponse* resp) {
  std::string client;
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery, &client); !s.ok()) return FinishNow(ctx, s);
  auto poses = PosesOf(*req, resp);
  if (!poses.ok()) return FinishNow(ctx, poses.status());
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  ++in_flight_;
  core_->Map(req->scene(), std::move(poses).value(), nullptr, ControlOf(ctx, client), [=, this](StatusOr<core::MapReply> r) {
    Finished("MapViews", r.status(), t0, &stats_.map);
    if (r.ok()) {
      FillMap(*r, engine_desc_, resp);
      resp->set_server_ms(MsSince(t0));
    }
    reactor->Finish(ToGrpcStatus(r.status()));
    --in_flight_;
  });
  return reactor;
}

grpc::ServerWriteReactor<pb::MapViewsEvent>* ServiceImpl::MapViewsStream(grpc::CallbackServerContext* ctx,
                                                                         const pb::MapViewsRequest* req) {
  auto reject = [](const Status& s) { return new RejectedWrite<pb::MapViewsEvent>(ToGrpcStatus(s)); };
  std::string client;
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery, &client); !s.ok()) return reject(s);
  auto head = std::make_shared<pb::MapViewsResponse>();  // set name and label
  auto poses = PosesOf(*req, head.get());
  if (!poses.ok()) return reject(poses.status());
  auto stream = WriteStream<pb::MapViewsEvent>::Create(16);
  auto progress = [stream](size_t done, size_t total) {
    pb::MapViewsEvent p;
    p.mutable_progress()->set_done(static_cast<int64_t>(done));
    p.mutable_progress()->set_total(static_cast<int64_t>(total));
    stream->Send(std::move(p), true);
  };
  const auto t0 = Clock::now();
  ++in_flight_;
  core_->Map(req->scene(), std::move(poses).value(), progress, ControlOf(ctx, stream, client),
             [=, this](StatusOr<core::MapReply> r) {
               Finished("MapViewsStream", r.status(), t0, &stats_.map);
               if (r.ok()) {
                 pb::MapViewsEvent e;
                 auto* resp = e.mutable_result();
                 *resp = *head;
                 FillMap(*r, engine_desc_, resp);
                 resp->set_server_ms(MsSince(t0));
                 stream->Send(std::move(e));
               }
               stream->Close(ToGrpcStatus(r.status()));
               --in_flight_;
             });
  return stream.get();
}

grpc::ServerUnaryReactor* ServiceImpl::RenderView(grpc::CallbackServerContext* ctx, const pb::RenderViewRequest* req,
                                                  pb::RenderViewResponse* resp) {
  std::string client;
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery, &client); !s.ok()) return FinishNow(ctx, s);
  if (Status s = wire::CheckPose(req->pose(), "pose"); !s.ok()) return FinishNow(ctx, s);
  const int most = engine::kMaxImageSide;
  if (req->width() < 0 || req->width() > most || req->height() < 0 || req->height() > most) {
    return FinishNow(ctx, engine::InvalidArgument("width x height " + std::to_string(req->width()) + "x" +
                                                  std::to_string(req->height()) + " invalid: each in [1, " +
                                                  std::to_string(most) + "] (0: the scene's)"));
  }
  core::RenderQuery q;
  q.pose = wire::FromProto(req->pose());
  q.use_best = req->use_best_pose();
  q.transparent = req->transparent();
  q.width = req->width();
  q.height = req->height();
  auto* reactor = ctx->DefaultReactor();
  const auto t0 = Clock::now();
  ++in_flight_;
  core_->Render(req->scene(), q, ControlOf(ctx, client), [=, this](StatusOr<core::RenderReply> r) {
    Status s = r.status();
    if (r.ok()) {
      auto png = engine::EncodePng(r->image);
      if (png.ok()) {
        resp->set_png(png->data(), png->size());
        resp->set_width(r->image.width);
        resp->set_height(r->image.height);
        resp->set_engine_ms(r->engine_ms);
        wire::ToProto(r->pose, resp->mutable_pose());
        wire::ToProto(r->camera, resp->mutable_camera());
        resp->set_step(r->step);
      } else {
        s = png.status();
      }
    }
    Finished("RenderView", s, t0, &stats_.render);
    reactor->Finish(ToGrpcStatus(s));
    --in_flight_;
  });
  return reactor;
}

grpc::ServerWriteReactor<pb::SteeringPose>* ServiceImpl::WatchBestView(grpc::CallbackServerContext* ctx,
                                                                       const pb::WatchBestViewRequest* req) {
  auto reject = [](const Status& s) { return new RejectedWrite<pb::SteeringPose>(ToGrpcStatus(s)); };
  if (Status s = AdmitScene(ctx, req->scene(), "scene", kAclQuery); !s.ok()) return reject(s);
  if (Status s = core::ValidateWatchRate(req->rate_hz(), "rate_hz"); !s.ok()) return reject(s);
  auto stream = WriteStream<pb::SteeringPose>::Create(64);
  std::shared_ptr<core::SteeringSink> sink = std::make_shared<WatchSink>(stream, &metrics_);
  if (req->rate_hz() > 0) sink = std::make_shared<core::PacedSink>(std::move(sink), req->rate_hz());
  if (Status s = core_->Watch(req->scene(), std::move(sink), req->send_latest()); !s.ok()) {
    stream->Close(ToGrpcStatus(s));
    return stream.get();
  }
  spdlog::info("event=watch_started scene={}", req->scene());
  return stream.get();
}

grpc::ServerUnaryReactor* ServiceImpl::GetStats(grpc::CallbackServerContext* ctx, const pb::GetStatsRequest*,
                                                pb::Stats* resp) {
  if (Status s = Admit(ctx); !s.ok()) return FinishNow(ctx, s);
  const core::SceneCore::Counters c = core_->counters();
  resp->set_engine(engine_desc_);
  resp->set_pushes(push_.counters.pushes);
  resp->set_pushes_failed(push_.counters.failed);
  resp->set_push_bytes(push_.counters.bytes);
  resp->set_queries(c.queries);
  resp->set_queries_failed(c.queries_failed);
  resp->set_queries_rejected(c.queries_rejected);
  resp->set_evaluations(c.evaluations);
  push_.counters.latency.Fill(resp->mutable_push_latency());
  stats_.evaluate.Fill(resp->mutable_evaluate_latency());
  stats_.best.Fill(resp->mutable_best_view_latency());
  stats_.map.Fill(resp->mutable_map_latency());
  stats_.render.Fill(resp->mutable_render_latency());
  const engine::MemoryInfo mem = core_->Memory();
  resp->set_device_total_bytes(mem.total_bytes);
  resp->set_device_free_bytes(mem.free_bytes);
  resp->set_resident_bytes(std::max<uint64_t>(mem.resident_bytes, c.resident_bytes));
  resp->set_spare_bytes(c.spare_bytes);
  resp->set_staging_bytes(push_.staging.bytes.load());
  resp->set_pushes_in_progress(push_.staging.pushes.load());
  resp->set_scenes(c.scenes);
  resp->set_watchers(c.watchers);
  resp->set_queue_depth(c.queued);
  resp->set_uptime_s(std::chrono::duration<double>(Clock::now() - started_).count());
  return FinishNow(ctx, Status::Ok());
}

// Read at each /metrics scrape (on the exposer's thread), as GetStats reads them.
Metrics::Gauges ServiceImpl::SampleGauges() const {
  Metrics::Gauges g;
  if (!core_) return g;
  const engine::MemoryInfo mem = core_->Memory();
  const core::SceneCore::Counters c = core_->counters();
  g.device_total_bytes = mem.total_bytes;
  g.device_free_bytes = mem.free_bytes;
  g.scenes = c.scenes;
  g.resident_bytes = std::max<uint64_t>(mem.resident_bytes, c.resident_bytes);
  g.staging_bytes = push_.staging.bytes.load();
  g.executor_depth = c.queued;
  g.watchers = c.watchers;
  return g;
}

}  // namespace vopt::server
