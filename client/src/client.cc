#include "vopt/client/client.h"
#include "detail/client_impl.h"
#include "vopt/engine/number_text.h"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <cstring>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "grpc/health/v1/health.grpc.pb.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"
#include "vopt/wire/convert.h"
#include "vopt/engine/crc32c.h"

namespace vopt::client {

namespace {

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  *out = s.str();
  return true;
}

wire::SceneSettings ToWire(const SceneSettings& s) {
  wire::SceneSettings w;
  w.tf_spec = s.tf;
  w.view.camera = s.camera;
  w.view.metric = s.metric;
  w.optimiser = engine::ApplyOverrides(engine::OptimiserOptions{}, s.optimiser);  // replaced by ConfigOf's
  w.history_size = s.history_size;
  w.auto_search = s.auto_search;
  w.steering = s.steering;
  return w;
}

// The wire form of s, its search and automatic budget holding only what s
// sets (the server fills the rest from its engine's defaults).
pb::SceneConfig ConfigOf(const SceneSettings& s) {
  pb::SceneConfig c = wire::ToProto(ToWire(s));
  *c.mutable_optimiser() = wire::ToProto(s.optimiser);
  if (s.auto_budget_ms) {
    c.mutable_auto_budget_ms()->set_value(*s.auto_budget_ms);
  } else {
    c.clear_auto_budget_ms();
  }
  return c;
}

SceneSettings FromWire(const pb::SceneConfig& c) {
  SceneSettings s;
  auto w = wire::FromProto(c, "config");
  if (!w.ok()) return s;  // the server sends the resolved, valid form
  s.tf = w->tf_spec;
  s.camera = w->view.camera;
  s.metric = w->view.metric;
  s.optimiser = engine::OverridesOf(w->optimiser);
  s.history_size = w->history_size;
  s.auto_search = w->auto_search;
  s.auto_budget_ms = w->auto_budget_ms;
  s.steering = w->steering;
  return s;
}

}  // namespace

TimestepInfo FromProto(const pb::TimestepInfo& t) {
  TimestepInfo r;
  r.step = t.step();
  r.dims = {t.nx(), t.ny(), t.nz()};
  r.spacing = {t.sx(), t.sy(), t.sz()};
  r.origin = {t.origin().x(), t.origin().y(), t.origin().z()};
  auto dt = wire::FromProto(t.dtype(), "dtype");
  if (dt.ok()) r.dtype = *dt;
  r.bytes = t.bytes();
  r.value_min = t.value_min();
  r.value_max = t.value_max();
  r.nan_nodes = t.nan_nodes();
  r.device_bytes = t.device_bytes();
  r.received_unix_ms = t.received_unix_ms();
  return r;
}

namespace {

using ::vopt::client::FromProto;  // the TimestepInfo one (shared with push.cc), beside the overloads here

// pb::StepResult and pb::SteeringPose carry the same step fields.
template <class Proto>
void CopyStepFields(const Proto& p, StepResult* r) {
  r->step = p.step();
  r->pose = wire::FromProto(p.pose());
  r->mi_bits = p.mi_bits();
  r->evaluations = p.evaluations();
  r->converged = p.converged();
  r->elapsed_ms = p.elapsed_ms();
  r->unix_ms = p.unix_ms();
  if (p.has_camera()) r->camera = wire::FromProto(p.camera());
  if (p.has_move()) r->move = wire::FromProto(p.move(), &r->path_cameras);
  r->noise_bits = p.noise_bits();
  if (p.has_margin_bits()) r->margin_bits = p.margin_bits().value();
  r->budget_limited = p.budget_limited();
}

SceneInfo FromProto(const pb::Scene& s) {
  SceneInfo r;
  r.name = s.name();
  r.settings = FromWire(s.config());
  r.has_timestep = s.has_timestep();
  if (s.has_timestep()) r.current = FromProto(s.current());
  for (const auto& h : s.history()) {
    StepResult x;
    CopyStepFields(h, &x);
    r.history.push_back(x);
  }
  r.engine = s.engine();
  return r;
}

SteeringPose FromProto(const pb::SteeringPose& p) {
  SteeringPose r;
  r.scene = p.scene();
  CopyStepFields(p, &r);
  r.interpolated = p.interpolated();
  return r;
}

BestViewResult FromProto(const pb::BestViewResponse& r) {
  BestViewResult b;
  b.pose = wire::FromProto(r.pose());
  b.best = wire::FromProto(r.best());
  b.evaluations = r.evaluations();
  b.scan_evaluations = r.scan_evaluations();
  b.launches = r.launches();
  b.starts = r.starts();
  if (auto e = wire::MergeOptimiser(engine::OptimiserOptions{}, r.effective_options(), "effective_options"); e.ok()) {
    b.effective_options = *e;
  }
  b.converged = r.converged();
  b.noise_bits = r.noise_bits();
  if (r.has_margin_bits()) b.margin_bits = r.margin_bits().value();
  b.budget_limited = r.budget_limited();
  b.warm_started = r.warm_started();
  for (const auto& v : r.views()) b.views.push_back(wire::FromProto(v));
  for (const auto& v : r.top_views()) b.top_views.push_back(wire::FromProto(v));
  auto regret = [](const pb::Regret& g) {
    return RegretInfo{g.regret_bits(), g.regret_fraction(), g.angle_deg(),      wire::FromProto(g.reference_pose()),
                      g.reference_mi_bits(), g.min_bits(), g.max_bits(), g.reference_evaluations(),
                      g.returned_mi_bits()};
  };
  if (r.has_regret()) b.regret = regret(r.regret());
  if (r.has_setting_error()) b.setting_error = regret(r.setting_error());
  if (r.has_move()) b.move = wire::FromProto(r.move(), &b.path_cameras);
  b.total_evaluations = r.total_evaluations();
  b.info.step = r.step();
  b.info.engine = r.engine();
  b.info.engine_ms = r.engine_ms();
  b.info.server_ms = r.server_ms();
  return b;
}

}  // namespace


Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::~Client() = default;

const std::string& Client::address() const { return impl_->address; }

StatusOr<std::unique_ptr<Client>> Client::Connect(const ClientOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->address = options.address;
  if (impl->address.empty()) {
    const char* env = std::getenv("VOPT_SERVER");
    impl->address = env != nullptr && *env != '\0' ? env : "127.0.0.1:50051";
  }
  impl->token = options.token;
  if (impl->token.empty() && !options.token_file.empty()) {
    if (!ReadFile(options.token_file, &impl->token)) {
      return engine::InvalidArgument("cannot read token file " + options.token_file);
    }
  }
  if (impl->token.empty()) {
    const char* env = std::getenv("VOPT_TOKEN");
    if (env != nullptr) impl->token = env;
  }
  while (!impl->token.empty() && std::isspace(static_cast<unsigned char>(impl->token.back()))) impl->token.pop_back();
  if (options.chunk_bytes == 0 || options.chunk_bytes > wire::kMaxChunkBytes) {
    return engine::InvalidArgument("chunk_bytes " + std::to_string(options.chunk_bytes) +
                                   " invalid: must be in [1, 4 MiB]");
  }
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (!options.tls_root_cert_file.empty()) {
    grpc::SslCredentialsOptions ssl;
    if (!ReadFile(options.tls_root_cert_file, &ssl.pem_root_certs)) {
      return engine::InvalidArgument("cannot read TLS root certificate " + options.tls_root_cert_file);
    }
    if (options.tls_cert_file.empty() != options.tls_key_file.empty()) {
      return engine::InvalidArgument("a client certificate needs both its certificate and its key (--tls-cert and --tls-key)");
    }
    if (!options.tls_cert_file.empty()) {
      if (!ReadFile(options.tls_cert_file, &ssl.pem_cert_chain)) {
        return engine::InvalidArgument("cannot read TLS client certificate " + options.tls_cert_file);
      }
      if (!ReadFile(options.tls_key_file, &ssl.pem_private_key)) {
        return engine::InvalidArgument("cannot read TLS client key " + options.tls_key_file);
      }
    }
    creds = grpc::SslCredentials(ssl);
  } else if (!options.tls_cert_file.empty() || !options.tls_key_file.empty()) {
    return engine::InvalidArgument("a client certificate (--tls-cert/--tls-key) needs TLS: give the server's root certificate too (--tls-ca)");
  } else {
    creds = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);  // maps and PNGs may exceed 4 MiB
  args.SetMaxSendMessageSize(-1);
  impl->channel = grpc::CreateCustomChannel(impl->address, creds, args);
  impl->stub = pb::ViewOptimiser::NewStub(impl->channel);
  impl->health = grpc::health::v1::Health::NewStub(impl->channel);
  return std::unique_ptr<Client>(new Client(std::move(impl)));
}

StatusOr<SceneInfo> Client::CreateScene(const std::string& name, const SceneSettings& settings) {
  pb::CreateSceneRequest req;
  req.set_name(name);
  *req.mutable_config() = ConfigOf(settings);
  pb::Scene resp;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::CreateScene, req, &resp, "CreateScene " + name));
  return FromProto(resp);
}

StatusOr<SceneInfo> Client::GetScene(const std::string& name) {
  pb::GetSceneRequest req;
  req.set_name(name);
  pb::Scene resp;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::GetScene, req, &resp, "GetScene " + name));
  return FromProto(resp);
}

StatusOr<std::vector<SceneInfo>> Client::ListScenes() {
  pb::ListScenesRequest req;
  pb::ListScenesResponse resp;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::ListScenes, req, &resp, "ListScenes"));
  std::vector<SceneInfo> out;
  for (const auto& s : resp.scenes()) out.push_back(FromProto(s));
  return out;
}

StatusOr<SceneInfo> Client::UpdateScene(const std::string& name, const SceneSettings& settings) {
  pb::UpdateSceneRequest req;
  req.set_name(name);
  *req.mutable_config() = ConfigOf(settings);
  pb::Scene resp;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::UpdateScene, req, &resp, "UpdateScene " + name));
  return FromProto(resp);
}

Status Client::DeleteScene(const std::string& name) {
  pb::DeleteSceneRequest req;
  req.set_name(name);
  pb::DeleteSceneResponse resp;
  return impl_->Call(&pb::ViewOptimiser::Stub::DeleteScene, req, &resp, "DeleteScene " + name);
}

StatusOr<std::vector<engine::ViewResult>> Client::EvaluateViews(const std::string& scene,
                                                                const std::vector<engine::Pose>& poses,
                                                                CallInfo* info) {
  const auto t0 = Clock::now();
  pb::EvaluateViewRequest req;
  req.set_scene(scene);
  for (const auto& p : poses) wire::ToProto(p, req.add_poses());
  pb::EvaluateViewResponse resp;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::EvaluateView, req, &resp, "EvaluateView " + scene));
  std::vector<engine::ViewResult> out;
  for (const auto& v : resp.views()) out.push_back(wire::FromProto(v));
  if (info) {
    info->step = resp.step();
    info->engine = resp.engine();
    info->engine_ms = resp.engine_ms();
    info->server_ms = resp.server_ms();
    info->elapsed_ms = MsSince(t0);
  }
  return out;
}

StatusOr<engine::ViewResult> Client::EvaluateView(const std::string& scene, engine::Pose pose, CallInfo* info) {
  VOPT_ASSIGN_OR_RETURN(auto v, EvaluateViews(scene, {pose}, info));
  if (v.size() != 1) return engine::Internal("EvaluateView: server returned " + std::to_string(v.size()) + " views");
  return v[0];
}

StatusOr<BestViewResult> Client::BestView(const std::string& scene, const BestViewRequest& request) {
  const auto t0 = Clock::now();
  pb::BestViewRequest req;
  req.set_scene(scene);
  // Only the fields the caller set go on the wire: the server keeps the
  // scene's value of every other one.
  if (!request.options.empty()) *req.mutable_optimiser() = wire::ToProto(request.options);
  for (const auto& p : request.seeds) wire::ToProto(p, req.add_seeds());
  req.set_no_warm_start(!request.warm_start);
  req.set_omit_views(!request.include_views);
  req.set_reference(request.reference);
  req.set_reference_views(request.reference_views);
  req.set_setting_width(request.setting_width);
  req.set_setting_height(request.setting_height);
  req.set_setting_step_factor(request.setting_step_factor);
  grpc::ClientContext ctx;
  impl_->Prepare(&ctx, impl_->options.deadline);
  BestViewResult out;
  if (!request.progress) {
    pb::BestViewResponse resp;
    VOPT_RETURN_IF_ERROR(FromGrpc(impl_->stub->BestView(&ctx, req, &resp), "BestView " + scene, ctx));
    out = FromProto(resp);
  } else {
    auto reader = impl_->stub->BestViewStream(&ctx, req);
    pb::BestViewEvent e;
    bool have = false;
    while (reader->Read(&e)) {
      if (e.has_progress()) {
        const auto& p = e.progress();
        request.progress(p.evaluations(), p.scan_views() + p.max_evals(), wire::FromProto(p.best_pose()),
                         p.best_mi_bits());
      } else if (e.has_result()) {
        out = FromProto(e.result());
        have = true;
      }
    }
    VOPT_RETURN_IF_ERROR(FromGrpc(reader->Finish(), "BestView " + scene, ctx));
    if (!have) return engine::Internal("BestView " + scene + ": stream ended without a result");
  }
  out.info.elapsed_ms = MsSince(t0);
  return out;
}

StatusOr<MapResult> Client::MapViews(const std::string& scene, const ViewSet& set,
                                     const std::function<void(int64_t, int64_t)>& progress) {
  const auto t0 = Clock::now();
  pb::MapViewsRequest req;
  req.set_scene(scene);
  if (set.kind == ViewSet::kFibonacci) {
    req.set_fibonacci(set.n);
  } else {
    req.mutable_grid()->set_n_theta(set.n_theta);
    req.mutable_grid()->set_n_phi(set.n_phi);
  }
  grpc::ClientContext ctx;
  impl_->Prepare(&ctx, impl_->options.deadline);
  pb::MapViewsResponse resp;
  if (!progress) {
    VOPT_RETURN_IF_ERROR(FromGrpc(impl_->stub->MapViews(&ctx, req, &resp), "MapViews " + scene, ctx));
  } else {
    auto reader = impl_->stub->MapViewsStream(&ctx, req);
    pb::MapViewsEvent e;
    bool have = false;
    while (reader->Read(&e)) {
      if (e.has_progress()) {
        progress(e.progress().done(), e.progress().total());
      } else if (e.has_result()) {
        resp = std::move(*e.mutable_result());
        have = true;
      }
    }
    VOPT_RETURN_IF_ERROR(FromGrpc(reader->Finish(), "MapViews " + scene, ctx));
    if (!have) return engine::Internal("MapViews " + scene + ": stream ended without a result");
  }
  MapResult out;
  out.set_name = resp.set_name();
  out.label = resp.label();
  for (const auto& v : resp.views()) out.views.push_back(wire::FromProto(v));
  out.best_index = resp.best_index();
  out.worst_index = resp.worst_index();
  out.info.step = resp.step();
  out.info.engine = resp.engine();
  out.info.engine_ms = resp.engine_ms();
  out.info.server_ms = resp.server_ms();
  out.info.elapsed_ms = MsSince(t0);
  return out;
}

StatusOr<RenderResult> Client::RenderView(const std::string& scene, engine::Pose pose, int width, int height,
                                          bool use_best_pose, bool transparent) {
  const auto t0 = Clock::now();
  pb::RenderViewRequest req;
  req.set_transparent(transparent);
  req.set_scene(scene);
  wire::ToProto(pose, req.mutable_pose());
  req.set_width(width);
  req.set_height(height);
  req.set_use_best_pose(use_best_pose);
  pb::RenderViewResponse resp;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::RenderView, req, &resp, "RenderView " + scene));
  RenderResult r;
  r.png.assign(resp.png().begin(), resp.png().end());
  r.width = resp.width();
  r.height = resp.height();
  r.pose = wire::FromProto(resp.pose());
  if (resp.has_camera()) r.camera = wire::FromProto(resp.camera());
  r.info.step = resp.step();
  r.info.engine_ms = resp.engine_ms();
  r.info.elapsed_ms = MsSince(t0);
  return r;
}

StatusOr<ServerStats> Client::GetStats() {
  pb::GetStatsRequest req;
  pb::Stats s;
  VOPT_RETURN_IF_ERROR(impl_->Call(&pb::ViewOptimiser::Stub::GetStats, req, &s, "GetStats"));
  ServerStats r;
  r.engine = s.engine();
  r.pushes = s.pushes();
  r.pushes_failed = s.pushes_failed();
  r.push_bytes = s.push_bytes();
  r.queries = s.queries();
  r.queries_failed = s.queries_failed();
  r.queries_rejected = s.queries_rejected();
  r.evaluations = s.evaluations();
  r.resident_bytes = s.resident_bytes();
  r.staging_bytes = s.staging_bytes();
  r.device_total_bytes = s.device_total_bytes();
  r.device_free_bytes = s.device_free_bytes();
  r.scenes = s.scenes();
  r.queue_depth = s.queue_depth();
  r.pushes_in_progress = s.pushes_in_progress();
  r.watchers = s.watchers();
  r.uptime_s = s.uptime_s();
  r.evaluate_p50_ms = s.evaluate_latency().p50_ms();
  r.best_view_p50_ms = s.best_view_latency().p50_ms();
  r.push_p50_ms = s.push_latency().p50_ms();
  return r;
}

Status Client::CheckHealth(const std::string& service) {
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  grpc::ClientContext ctx;
  impl_->Prepare(&ctx, std::chrono::milliseconds(5000));
  VOPT_RETURN_IF_ERROR(FromGrpc(impl_->health->Check(&ctx, req, &resp), "health check", ctx));
  if (resp.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return engine::Unavailable("health check: " +
                               grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status()));
  }
  return Status::Ok();
}

// ------------------------------------------------------------ watch

struct Watch::State {
  std::mutex mu;
  grpc::ClientContext* ctx = nullptr;
  bool stop = false;
  Status final;
};

Status Client::WatchBestView(const std::string& scene, const std::function<bool(const SteeringPose&)>& on_pose,
                             bool send_latest, double rate_hz) {
  pb::WatchBestViewRequest req;
  req.set_scene(scene);
  req.set_send_latest(send_latest);
  req.set_rate_hz(rate_hz);
  grpc::ClientContext ctx;
  impl_->Prepare(&ctx, std::chrono::milliseconds(0));  // no deadline: a watch lasts
  auto reader = impl_->stub->WatchBestView(&ctx, req);
  pb::SteeringPose p;
  bool cancelled = false;
  while (reader->Read(&p)) {
    if (!on_pose(FromProto(p))) {
      cancelled = true;
      ctx.TryCancel();
      break;
    }
  }
  Status s = FromGrpc(reader->Finish(), "WatchBestView " + scene, ctx);
  if (cancelled) return Status::Ok();
  return s;
}

std::unique_ptr<Watch> Client::StartWatch(const std::string& scene, std::function<void(const SteeringPose&)> on_pose,
                                          bool send_latest, double rate_hz) {
  std::unique_ptr<Watch> w(new Watch());
  w->state_ = std::make_shared<Watch::State>();
  auto state = w->state_;
  Impl* impl = impl_.get();
  w->thread_ = std::thread([impl, state, scene, on_pose = std::move(on_pose), send_latest, rate_hz] {
    pb::WatchBestViewRequest req;
    req.set_scene(scene);
    req.set_send_latest(send_latest);
    req.set_rate_hz(rate_hz);
    grpc::ClientContext ctx;
    impl->Prepare(&ctx, std::chrono::milliseconds(0));
    {
      std::lock_guard<std::mutex> lock(state->mu);
      if (state->stop) return;
      state->ctx = &ctx;
    }
    auto reader = impl->stub->WatchBestView(&ctx, req);
    pb::SteeringPose p;
    while (reader->Read(&p)) on_pose(FromProto(p));
    grpc::Status s = reader->Finish();
    std::lock_guard<std::mutex> lock(state->mu);
    state->ctx = nullptr;
    state->final = state->stop ? Status::Ok() : FromGrpc(s, "WatchBestView " + scene, ctx);
  });
  return w;
}

void Watch::Stop() {
  if (!state_) return;
  {
    std::lock_guard<std::mutex> lock(state_->mu);
    state_->stop = true;
    if (state_->ctx) state_->ctx->TryCancel();
  }
  if (thread_.joinable()) thread_.join();
}

Status Watch::Join() {
  if (thread_.joinable()) thread_.join();
  return state_ ? state_->final : Status::Ok();
}

Watch::~Watch() { Stop(); }

}  // namespace vopt::client
