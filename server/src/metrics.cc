#include "metrics.h"

#include <google/protobuf/descriptor.h>
#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <set>

#include "vopt/core/scene_core.h"
#include "vopt/v1/view_optimiser.pb.h"

namespace vopt::server {

namespace {

const char* CodeName(int code) {
  static const char* const kNames[] = {"OK",
                                       "CANCELLED",
                                       "UNKNOWN",
                                       "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED",
                                       "NOT_FOUND",
                                       "ALREADY_EXISTS",
                                       "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION",
                                       "ABORTED",
                                       "OUT_OF_RANGE",
                                       "UNIMPLEMENTED",
                                       "INTERNAL",
                                       "UNAVAILABLE",
                                       "DATA_LOSS",
                                       "UNAUTHENTICATED"};
  return code >= 0 && code <= 16 ? kNames[code] : "UNKNOWN";
}

constexpr const char* kVoptService = "vopt.v1.ViewOptimiser";

// The label of a method: "BestView" for vopt.v1.ViewOptimiser's, "service/
// method" for health and reflection; anything else (a method the server does
// not have) is "other", so that a caller cannot mint label values.
class RpcNames {
 public:
  RpcNames() {
    const auto* d = google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(kVoptService);
    for (int i = 0; d != nullptr && i < d->method_count(); ++i) {
      labels_["/" + d->full_name() + "/" + d->method(i)->name()] = d->method(i)->name();
      vopt_.push_back(d->method(i)->name());
    }
    for (const char* m : {"grpc.health.v1.Health/Check", "grpc.health.v1.Health/Watch",
                          "grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                          "grpc.reflection.v1.ServerReflection/ServerReflectionInfo"}) {
      labels_[std::string("/") + m] = m;
    }
  }
  const std::string& Label(const char* method) const {
    static const std::string kOther = "other";
    auto it = method ? labels_.find(method) : labels_.end();
    return it == labels_.end() ? kOther : it->second;
  }
  const std::vector<std::string>& vopt_methods() const { return vopt_; }

 private:
  std::unordered_map<std::string, std::string> labels_;
  std::vector<std::string> vopt_;
};

const RpcNames& Names() {
  static const RpcNames names;
  return names;
}

// 0.5 ms ... 60 s.
const prometheus::Histogram::BucketBoundaries& DurationBuckets() {
  static const prometheus::Histogram::BucketBoundaries b = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
                                                           0.25,   0.5,   1,      2.5,   5,    10,   30,    60};
  return b;
}

// 10 MB/s ... 10 GB/s.
const prometheus::Histogram::BucketBoundaries& ThroughputBuckets() {
  static const prometheus::Histogram::BucketBoundaries b = {1e7, 2.5e7, 5e7, 1e8, 2.5e8, 5e8, 7.5e8, 1e9,
                                                           1.5e9, 2e9, 3e9, 5e9, 1e10};
  return b;
}

constexpr double kNoValue = std::numeric_limits<double>::quiet_NaN();

}  // namespace

// The scene core's observer: every steering pose of every scene, never a
// watcher (it makes no kWhenWatched scene search).
class SteeringObserver final : public core::SteeringSink {
 public:
  explicit SteeringObserver(Metrics* m) : m_(m) {}
  void OnPose(const std::string& scene, const core::StepResult& r) override { m_->OnSteeringPose(scene, r); }
  void OnEnd(const engine::Status&) override {}
  bool closed() const override { return false; }
  bool watcher() const override { return false; }

 private:
  Metrics* m_;
};

// What the exposer scrapes: the registry, after the scrape-time gauges are
// refreshed.
class Metrics::Collector final : public prometheus::Collectable {
 public:
  explicit Collector(Metrics* m) : m_(m) {}
  std::vector<prometheus::MetricFamily> Collect() const override {
    m_->Refresh();
    return m_->registry_->Collect();
  }

 private:
  Metrics* m_;
};

Metrics::Metrics() : registry_(std::make_shared<prometheus::Registry>()) {
  auto& r = *registry_;
  requests_ = &prometheus::BuildCounter()
                   .Name("vopt_rpc_requests_total")
                   .Help("RPCs finished, by method (rpc) and gRPC status code (code)")
                   .Register(r);
  duration_ = &prometheus::BuildHistogram()
                   .Name("vopt_rpc_duration_seconds")
                   .Help("RPC time from arrival to status sent (a push: its whole upload; a stream: until it ends)")
                   .Register(r);
  push_bytes_ = &prometheus::BuildCounter()
                     .Name("vopt_push_bytes_total")
                     .Help("bytes of pushed timesteps that landed (raw, as sent)")
                     .Register(r)
                     .Add({});
  push_throughput_ = &prometheus::BuildHistogram()
                          .Name("vopt_push_throughput_bytes_per_second")
                          .Help("one observation per landed push: its bytes over its time from header to landed")
                          .Register(r)
                          .Add({}, ThroughputBuckets());
  queue_depth_ = &prometheus::BuildGauge()
                      .Name("vopt_queue_depth")
                      .Help("work queued or running for the scene: pushes from header to landed, queries from "
                            "arrival to answer, automatic best-view searches")
                      .Register(r);
  landed_ = &prometheus::BuildCounter()
                 .Name("vopt_timesteps_landed_total")
                 .Help("timesteps pushed and swapped in, by scene")
                 .Register(r);
  auto& engine = prometheus::BuildCounter()
                     .Name("vopt_engine_seconds_total")
                     .Help("time inside the engine, by kind of call")
                     .Register(r);
  const char* kinds[kEngineCalls] = {"evaluate", "best_view", "map", "render", "upload"};
  for (int i = 0; i < kEngineCalls; ++i) engine_seconds_[i] = &engine.Add({{"kind", kinds[i]}});
  auto gauge = [&](const char* name, const char* help) {
    return &prometheus::BuildGauge().Name(name).Help(help).Register(r).Add({});
  };
  resident_ = gauge("vopt_resident_bytes",
                    "bytes of the scenes' current timesteps held by the engine (GPU memory on the CUDA engine)");
  device_total_ = gauge("vopt_device_total_bytes", "GPU memory of the device (0 on the CPU engine)");
  device_free_ = gauge("vopt_device_free_bytes", "free GPU memory of the device (0 on the CPU engine)");
  staging_ = gauge("vopt_staging_bytes", "bytes held by pushes in progress");
  scenes_ = gauge("vopt_scenes", "scenes held");
  executor_depth_ = gauge("vopt_executor_queue_depth",
                          "tasks waiting or running on the executor (one queue for every scene)");
  watchers_ = gauge("vopt_watchers", "open WatchBestView streams, every scene together");
  // Steering quality, per scene.
  auto counter = [&](const char* name, const char* help) {
    return &prometheus::BuildCounter().Name(name).Help(help).Register(r);
  };
  auto gauges = [&](const char* name, const char* help) {
    return &prometheus::BuildGauge().Name(name).Help(help).Register(r);
  };
  steering_poses_ = counter("vopt_steering_poses_total",
                            "steering poses recorded: automatic searches, poses kept without a search, explicit "
                            "BestView answers");
  published_ = counter("vopt_steering_poses_published_total",
                       "steering poses queued to the scene's watchers (WatchBestView), once per watcher");
  moved_total_ = counter("vopt_steering_moved_degrees_total", "great-circle degrees the steering pose moved, summed");
  switches_ = counter("vopt_steering_basin_switches_total", "steering poses that left the previous pose's basin");
  skipped_ = counter("vopt_steering_skipped_searches_total",
                     "steering poses kept without a search, by reason: identical (the same data pushed again) or "
                     "min_change (value histograms closer than min_change)");
  steering_mi_ = gauges("vopt_steering_mi_bits", "MI of the latest steering pose (NaN before the first)");
  moved_ = gauges("vopt_steering_moved_degrees", "how far the latest steering pose moved from the previous one");
  noise_ = gauges("vopt_steering_noise_bits",
                  "the latest search's noise_bits: MI change under 0.1 degree moves (NaN before the first search)");
  margin_ = gauges("vopt_steering_margin_bits",
                   "the latest search's margin_bits: the answer's lead over the best view a basin away (NaN when "
                   "it evaluated none there, or before the first search)");
  range_ = gauges("vopt_steering_range_bits",
                  "max - min MI over the views the latest search saw (0: a flat landscape; NaN before the first)");
  observer_ = std::make_shared<SteeringObserver>(this);
  // Every vopt RPC's OK series and histogram exist from the start, so that
  // rate() sees the first call.
  for (const auto& m : Names().vopt_methods()) OnRpcDone(m, 0, -1);
  collector_ = std::make_shared<Collector>(this);
}

Metrics::~Metrics() { exposer_.reset(); }

engine::Status Metrics::Listen(const std::string& address) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(address, /*num_threads=*/2);
  } catch (const std::exception& e) {
    return engine::Unavailable("cannot serve metrics on '" + address +
                               "' (--metrics-listen): address in use or invalid (" + e.what() + ")");
  }
  const auto ports = exposer_->GetListeningPorts();
  port_ = ports.empty() ? 0 : ports.front();
  exposer_->RegisterCollectable(collector_);
  return engine::Status::Ok();
}

void Metrics::SetGaugeSource(std::function<Gauges()> source) {
  std::lock_guard<std::mutex> lock(source_mu_);
  source_ = std::move(source);
}

void Metrics::Refresh() {
  Gauges g;
  {
    std::lock_guard<std::mutex> lock(source_mu_);
    if (!source_) return;
    g = source_();
  }
  resident_->Set(static_cast<double>(g.resident_bytes));
  device_total_->Set(static_cast<double>(g.device_total_bytes));
  device_free_->Set(static_cast<double>(g.device_free_bytes));
  staging_->Set(static_cast<double>(g.staging_bytes));
  scenes_->Set(static_cast<double>(g.scenes));
  executor_depth_->Set(static_cast<double>(g.executor_depth));
  watchers_->Set(static_cast<double>(g.watchers));
}

void Metrics::OnRpcDone(const std::string& rpc, int grpc_code, double seconds) {
  prometheus::Counter* c;
  prometheus::Histogram* h;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto& cp = requests_by_rpc_code_[{rpc, grpc_code}];
    if (cp == nullptr) cp = &requests_->Add({{"rpc", rpc}, {"code", CodeName(grpc_code)}});
    c = cp;
    auto& hp = duration_by_rpc_[rpc];
    if (hp == nullptr) hp = &duration_->Add({{"rpc", rpc}}, DurationBuckets());
    h = hp;
  }
  if (seconds < 0) return;  // creating the series only
  c->Increment();
  h->Observe(seconds);
}

void Metrics::OnTimestepLanded(const std::string& scene, uint64_t bytes, double ms, double land_ms) {
  push_bytes_->Increment(static_cast<double>(bytes));
  push_throughput_->Observe(static_cast<double>(bytes) / std::max(ms, 1e-3) * 1e3);
  EngineTime(kUpload, land_ms);
  std::lock_guard<std::mutex> lock(mu_);
  auto it = scene_series_.find(scene);
  if (it != scene_series_.end()) it->second.landed->Increment();
}

double Metrics::EngineTime(EngineCall kind, double ms) {
  if (kind >= 0 && kind < kEngineCalls && ms > 0) engine_seconds_[kind]->Increment(ms / 1e3);
  return ms;
}

void Metrics::OnSceneCreated(const std::string& scene) {
  std::lock_guard<std::mutex> lock(mu_);
  if (scene_series_.count(scene)) return;
  SceneSeries s;
  s.landed = &landed_->Add({{"scene", scene}});
  s.depth = &queue_depth_->Add({{"scene", scene}});
  s.poses = &steering_poses_->Add({{"scene", scene}});
  s.published = &published_->Add({{"scene", scene}});
  s.moved_total = &moved_total_->Add({{"scene", scene}});
  s.switches = &switches_->Add({{"scene", scene}});
  s.skipped_identical = &skipped_->Add({{"scene", scene}, {"reason", "identical"}});
  s.skipped_min_change = &skipped_->Add({{"scene", scene}, {"reason", "min_change"}});
  s.mi = &steering_mi_->Add({{"scene", scene}});
  s.moved = &moved_->Add({{"scene", scene}});
  s.noise = &noise_->Add({{"scene", scene}});
  s.margin = &margin_->Add({{"scene", scene}});
  s.range = &range_->Add({{"scene", scene}});
  for (prometheus::Gauge* g : {s.mi, s.moved, s.noise, s.margin, s.range}) g->Set(kNoValue);
  s.epoch = next_epoch_++;
  scene_series_[scene] = s;
}

void Metrics::OnSceneDeleted(const std::string& scene) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = scene_series_.find(scene);
  if (it == scene_series_.end()) return;
  const SceneSeries& s = it->second;
  landed_->Remove(s.landed);
  queue_depth_->Remove(s.depth);
  steering_poses_->Remove(s.poses);
  published_->Remove(s.published);
  moved_total_->Remove(s.moved_total);
  switches_->Remove(s.switches);
  skipped_->Remove(s.skipped_identical);
  skipped_->Remove(s.skipped_min_change);
  steering_mi_->Remove(s.mi);
  moved_->Remove(s.moved);
  noise_->Remove(s.noise);
  margin_->Remove(s.margin);
  range_->Remove(s.range);
  scene_series_.erase(it);
}

void Metrics::OnSteeringPose(const std::string& scene, const core::StepResult& r) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = scene_series_.find(scene);
  if (it == scene_series_.end()) return;
  const SceneSeries& s = it->second;
  s.poses->Increment();
  s.mi->Set(r.mi_bits);
  s.moved->Set(r.move.moved_deg);
  if (r.move.moved_deg > 0) s.moved_total->Increment(r.move.moved_deg);
  if (r.move.switched_basin) s.switches->Increment();
  if (!r.move.searched) {
    // The core's two reasons for keeping a pose (core/src/scene_land.cc):
    // "identical to step N ..." and "unchanged: ... < min_change ...".
    (r.move.reason.rfind("identical", 0) == 0 ? s.skipped_identical : s.skipped_min_change)->Increment();
    return;  // no search: its noise, margin and range stay the last search's
  }
  s.noise->Set(r.noise_bits);
  s.margin->Set(r.margin_bits ? *r.margin_bits : kNoValue);
  // A first pose (no previous one) carries no range: the global search's
  // views are not in the step result.
  s.range->Set(r.move.warm ? r.move.range_bits : kNoValue);
}

void Metrics::OnPosePublished(const std::string& scene) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = scene_series_.find(scene);
  if (it != scene_series_.end()) it->second.published->Increment();
}

std::shared_ptr<Metrics::WorkToken> Metrics::BeginWork(const std::string& scene) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = scene_series_.find(scene);
  if (it == scene_series_.end()) return nullptr;
  it->second.depth->Increment();
  return std::make_shared<WorkToken>(this, scene, it->second.epoch);
}

void Metrics::EndWork(const std::string& scene, uint64_t epoch) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = scene_series_.find(scene);
  // A scene deleted (and perhaps created again) since: its series are gone.
  if (it == scene_series_.end() || it->second.epoch != epoch) return;
  it->second.depth->Decrement();
}

// ------------------------------------------------------------ interceptor

namespace {

using grpc::experimental::InterceptionHookPoints;

// The scene a request works on, for the calls that queue engine work.
const std::string* SceneOf(const std::string& rpc, void* message) {
  if (message == nullptr) return nullptr;
  namespace pb = ::vopt::v1;
  if (rpc == "PushTimestep") {
    auto* m = static_cast<pb::PushTimestepRequest*>(message);
    return m->has_header() ? &m->header().scene() : nullptr;
  }
  if (rpc == "EvaluateView") return &static_cast<pb::EvaluateViewRequest*>(message)->scene();
  if (rpc == "BestView" || rpc == "BestViewStream") return &static_cast<pb::BestViewRequest*>(message)->scene();
  if (rpc == "MapViews" || rpc == "MapViewsStream") return &static_cast<pb::MapViewsRequest*>(message)->scene();
  if (rpc == "RenderView") return &static_cast<pb::RenderViewRequest*>(message)->scene();
  return nullptr;
}

class RpcInterceptor final : public grpc::experimental::Interceptor {
 public:
  RpcInterceptor(Metrics* m, const std::string& rpc)
      : m_(m), rpc_(rpc), t0_(std::chrono::steady_clock::now()) {}
  ~RpcInterceptor() override {
    if (!done_) Done(static_cast<int>(grpc::StatusCode::CANCELLED));  // ended without a status
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) && !first_seen_) {
      first_seen_ = true;
      if (const std::string* scene = SceneOf(rpc_, methods->GetRecvMessage())) work_ = m_->BeginWork(*scene);
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS) && !done_) {
      Done(static_cast<int>(methods->GetSendStatus().error_code()));
    }
    methods->Proceed();
  }

 private:
  void Done(int code) {
    done_ = true;
    work_.reset();
    m_->OnRpcDone(rpc_, code, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count());
  }

  Metrics* m_;
  const std::string& rpc_;  // Names()'s, lives forever
  std::chrono::steady_clock::time_point t0_;
  std::shared_ptr<Metrics::WorkToken> work_;
  bool first_seen_ = false, done_ = false;
};

class RpcInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcInterceptorFactory(Metrics* m) : m_(m) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    return new RpcInterceptor(m_, Names().Label(info->method()));
  }

 private:
  Metrics* m_;
};

}  // namespace

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> Metrics::InterceptorFactory() {
  return std::make_unique<RpcInterceptorFactory>(this);
}

}  // namespace vopt::server
