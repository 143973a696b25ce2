#include "remote_backend.h"

#include <chrono>
#include <cstdio>

namespace vopt::cli {
namespace {

void Fill(const client::CallInfo& info, CallMeta* meta) {
  meta->engine = info.engine;
  meta->elapsed_ms = info.elapsed_ms;
  meta->engine_ms = info.engine_ms;
  meta->step = info.step;
}

std::string Seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", s);
  return b;
}

}  // namespace

engine::EngineKind ServerEngineKind(const client::ServerStats& stats) {
  return stats.engine.rfind("cuda", 0) == 0 ? engine::EngineKind::kCuda : engine::EngineKind::kCpu;
}

StatusOr<std::unique_ptr<client::Client>> ConnectRemote(const RemoteFlags& flags) {
  client::ClientOptions o;
  VOPT_ASSIGN_OR_RETURN(o.address, flags.Address());
  o.token_file = flags.token_file;
  o.tls_root_cert_file = flags.tls_ca;
  o.tls_cert_file = flags.tls_cert;
  o.tls_key_file = flags.tls_key;
  if (!(flags.timeout > 0) || flags.timeout > 1e6) {
    return engine::InvalidArgument("option --timeout value " + Seconds(flags.timeout) +
                                   " invalid: must be in (0, 1e6] seconds");
  }
  o.deadline = std::chrono::milliseconds(static_cast<int64_t>(flags.timeout * 1000));
  o.push_deadline = o.deadline;
  auto c = client::Client::Connect(o);
  if (!c.ok()) return ExplainRemote(c.status(), o.address, flags.timeout);
  return c;
}

Status ExplainRemote(const Status& s, const std::string& address, double timeout_s) {
  using engine::StatusCode;
  const std::string where = "vopt-server at " + address;
  switch (s.code()) {
    case StatusCode::kUnavailable:
      // A server that answered (starting, draining) or ended the call
      // (shutting down): its own words, not a hint about reaching it.
      if (s.message().find(client::kServerEndedTheCall) != std::string::npos ||
          s.message().find("server is draining") != std::string::npos ||
          s.message().find("server is starting") != std::string::npos) {
        return s.WithContext(where);
      }
      return Status(s.code(), "cannot reach " + where +
                                  ": check that it is running and listening there (--server ADDR or $VOPT_SERVER; "
                                  "unix:PATH for a socket) and that TLS matches (--tls-ca; --tls-cert/--tls-key when it asks a client certificate)");
    case StatusCode::kUnauthenticated:
      return Status(s.code(), where + " refused the call: check the token (--token-file FILE or $VOPT_TOKEN)");
    case StatusCode::kDeadlineExceeded:
      return Status(s.code(), "no answer from " + where + " within " + Seconds(timeout_s) +
                                  " s: raise --timeout or check the server's load");
    default:
      return s.WithContext(where);
  }
}

RemoteBackend::RemoteBackend(std::unique_ptr<client::Client> client, std::string scene, double timeout_s)
    : client_(std::move(client)), scene_(std::move(scene)), timeout_s_(timeout_s) {}

Status RemoteBackend::Explain(const Status& s) const { return ExplainRemote(s, client_->address(), timeout_s_); }

StatusOr<engine::EngineKind> RemoteBackend::engine_kind() {
  auto stats = client_->GetStats();
  if (!stats.ok()) return Explain(stats.status());
  return ServerEngineKind(*stats);
}

StatusOr<SceneFacts> RemoteBackend::Facts() {
  auto info = client_->GetScene(scene_);
  if (!info.ok()) return Explain(info.status());
  SceneFacts f;
  f.name = "scene " + scene_;
  if (info->has_timestep) f.step = info->current.step;
  f.width = info->settings.camera.width;
  f.height = info->settings.camera.height;
  f.estimator = engine::EffectiveEstimator(info->settings.metric);
  f.binning = info->settings.metric.binning;
  f.sample_offset = info->settings.metric.sample_offset;
  const engine::MetricOptions& m = info->settings.metric;
  f.count = m.count;
  f.ert = m.ert;
  f.fixed_range = m.fixed_range;
  if (info->has_timestep) f.data_range = std::make_pair(info->current.value_min, info->current.value_max);
  f.value_range = m.fixed_range ? std::make_optional(std::make_pair(m.range_lo, m.range_hi)) : f.data_range;
  if (info->has_timestep) {
    const client::TimestepInfo& t = info->current;
    f.dims = std::array<int, 3>{t.dims.nx, t.dims.ny, t.dims.nz};
    f.spacing = {t.spacing.sx, t.spacing.sy, t.spacing.sz};
  }
  f.tf = info->settings.tf;
  f.metric = info->settings.optimiser.metric.value_or(engine::ViewMetric::kDataColourMi);
  return f;
}

StatusOr<std::vector<engine::ViewResult>> RemoteBackend::Evaluate(std::span<const engine::Pose> poses,
                                                                  CallMeta* meta) {
  client::CallInfo info;
  auto r = client_->EvaluateViews(scene_, std::vector<engine::Pose>(poses.begin(), poses.end()), &info);
  if (!r.ok()) return Explain(r.status());
  Fill(info, meta);
  return r;
}

StatusOr<BestReply> RemoteBackend::BestView(const BestQuery& query) {
  client::BestViewRequest req;
  req.options = query.overrides;
  req.seeds = query.seeds;
  req.warm_start = query.warm_start;
  if (query.reference) {
    const engine::ReferenceOptions d;
    if (query.reference->refine_starts != d.refine_starts) {
      return engine::InvalidArgument("option --reference-starts applies to local mode only: the server refines " +
                                     std::to_string(d.refine_starts) + " starts");
    }
    req.reference = true;
    req.reference_views = query.reference->scan_views;
    req.setting_width = query.reference->setting_width;
    req.setting_height = query.reference->setting_height;
    req.setting_step_factor = query.reference->setting_step_factor;
  }
  if (query.progress) {
    req.progress = [&](int done, int total, engine::Pose, double) {
      query.progress(static_cast<size_t>(done), static_cast<size_t>(total));
    };
  }
  auto b = client_->BestView(scene_, req);
  if (!b.ok()) return Explain(b.status());
  BestReply reply;
  reply.search.pose = b->pose;
  reply.search.best = b->best;
  reply.search.evaluations = b->evaluations;
  reply.search.scan_evaluations = b->scan_evaluations;
  reply.search.batches = b->launches;
  reply.search.starts = b->starts;
  reply.search.converged = b->converged;
  reply.search.noise_bits = b->noise_bits;
  reply.search.margin_bits = b->margin_bits;
  reply.search.budget_limited = b->budget_limited;
  reply.search.views = b->views;
  reply.search.top_views = b->top_views;
  reply.warm_started = b->warm_started;
  reply.move = b->move;
  reply.effective = b->effective_options;
  Fill(b->info, &reply.meta);
  auto report = [&](const client::RegretInfo& r) {
    RegretReport g;
    g.regret.bits = r.bits;
    g.regret.fraction = r.fraction;
    g.regret.angle_deg = r.angle_deg;
    g.reference_pose = r.reference_pose;
    g.reference_bits = r.reference_mi_bits;
    g.min_bits = r.min_bits;
    g.max_bits = r.max_bits;
    g.evaluations = r.reference_evaluations;
    g.scan_views = query.reference->scan_views;
    g.returned_bits = r.returned_mi_bits;
    return g;
  };
  if (b->regret) reply.regret = report(*b->regret);
  if (b->setting_error) reply.setting = report(*b->setting_error);
  return reply;
}

StatusOr<MapReply> RemoteBackend::Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) {
  client::ViewSet vs;
  if (set.name == "fibonacci") {
    vs.kind = client::ViewSet::kFibonacci;
    vs.n = set.n;
  } else {
    vs.n_theta = set.n_theta;
    vs.n_phi = set.n_phi;
  }
  std::function<void(int64_t, int64_t)> p;
  if (progress) p = [&](int64_t d, int64_t t) { progress(static_cast<size_t>(d), static_cast<size_t>(t)); };
  auto m = client_->MapViews(scene_, vs, p);
  if (!m.ok()) return Explain(m.status());
  if (m->views.empty()) return engine::Internal("the server's map of scene " + scene_ + " has no views");
  MapReply reply;
  reply.set_name = m->set_name;
  reply.label = m->label;
  reply.map.views = std::move(m->views);
  reply.map.ranking = engine::RankViews(reply.map.views);
  Fill(m->info, &reply.meta);
  return reply;
}

StatusOr<std::vector<uint8_t>> RemoteBackend::RenderPng(engine::Pose* pose, int width, int height, bool use_best,
                                                        bool transparent, CallMeta* meta) {
  auto img = client_->RenderView(scene_, *pose, width, height, use_best, transparent);
  if (!img.ok()) return Explain(img.status());
  *pose = img->pose;
  Fill(img->info, meta);
  meta->camera = img->camera;
  return std::move(img->png);
}

}  // namespace vopt::cli
