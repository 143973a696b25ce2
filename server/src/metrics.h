// Prometheus metrics of vopt-server (docs/service.md "Metrics"): one
// prometheus-cpp Registry, and an Exposer serving it as /metrics once
// Listen() is called (--metrics-listen). Without it the server installs no
// interceptor (RPC series stay at 0), the service's hooks still count
// (cheaply) and nothing listens.
//
// Threads: the service's handlers, the executor thread and gRPC's
// interceptor all call the On* methods; prometheus-cpp's counters, gauges,
// histograms and families are thread-safe, and the per-scene series sit in a
// map under mu_. Scrape-time gauges (resident and device bytes, scenes,
// executor depth) are read from the service's GaugeSource on the exposer's
// HTTP thread at each scrape, outside mu_.
#pragma once

#include <grpcpp/support/server_interceptor.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "vopt/engine/status.h"

namespace prometheus {
class Counter;
class Exposer;
class Gauge;
class Histogram;
class Registry;
template <typename T>
class Family;
}  // namespace prometheus

namespace vopt::core {
class SteeringSink;
struct StepResult;
}  // namespace vopt::core

namespace vopt::server {

class Metrics {
 public:
  Metrics();
  ~Metrics();  // stops the exposer first
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  // Serves /metrics on "HOST:PORT" (port 0 picks one; "PORT" alone: every
  // interface). UNAVAILABLE naming the address when it cannot bind.
  engine::Status Listen(const std::string& address);
  int port() const { return port_; }  // 0 until Listen

  // Values read at each scrape.
  struct Gauges {
    uint64_t resident_bytes = 0;      // the scenes' timesteps in the engine (device memory on CUDA)
    uint64_t device_total_bytes = 0;  // Engine::Memory(); 0 on the CPU engine
    uint64_t device_free_bytes = 0;
    uint64_t staging_bytes = 0;       // pushes in progress
    int64_t scenes = 0;
    int64_t executor_depth = 0;       // tasks waiting or running on the one executor
    int64_t watchers = 0;             // open WatchBestView streams, every scene together
  };
  void SetGaugeSource(std::function<Gauges()> source);

  // An RPC finished (the interceptor calls it for every call).
  void OnRpcDone(const std::string& rpc, int grpc_code, double seconds);
  // A push landed: `bytes` received, `ms` from header to landed, `land_ms`
  // inside the engine (upload and swap). Per-scene series only for a scene
  // that exists.
  void OnTimestepLanded(const std::string& scene, uint64_t bytes, double ms, double land_ms);
  enum EngineCall { kEvaluate, kBestView, kMap, kRender, kUpload, kEngineCalls };
  // Adds `ms` to vopt_engine_seconds_total{kind}; returns ms (so a hook can
  // wrap the expression that measured it).
  double EngineTime(EngineCall kind, double ms);
  // A scene's labelled series exist from creation to deletion.
  void OnSceneCreated(const std::string& scene);
  void OnSceneDeleted(const std::string& scene);

  // Steering quality (vopt_steering_*{scene}): every steering pose a scene
  // records, whether an automatic search found it, it was kept without a
  // search (an identical push, min_change) or an explicit BestView found
  // it. Only for a scene that exists.
  void OnSteeringPose(const std::string& scene, const core::StepResult& r);
  // A pose queued to one watcher of the scene (WatchBestView): counted once
  // per watcher.
  void OnPosePublished(const std::string& scene);
  // The scene core's observer (SteeringSink::watcher() false) feeding
  // OnSteeringPose; one for every scene, added with SceneCore::Watch.
  std::shared_ptr<core::SteeringSink> steering_observer() const { return observer_; }

  // Work queued or running for a scene (vopt_queue_depth{scene}): counted
  // while the token lives. Null (nothing counted) for an unknown scene.
  class WorkToken;
  std::shared_ptr<WorkToken> BeginWork(const std::string& scene);

  // Counts every RPC by method and status code, times it, and holds a
  // WorkToken for the calls that queue work on a scene.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> InterceptorFactory();

 private:
  class Collector;
  struct SceneSeries {
    prometheus::Counter* landed = nullptr;
    prometheus::Gauge* depth = nullptr;
    // Steering quality.
    prometheus::Counter *poses = nullptr, *published = nullptr, *moved_total = nullptr, *switches = nullptr;
    prometheus::Counter *skipped_identical = nullptr, *skipped_min_change = nullptr;
    prometheus::Gauge *mi = nullptr, *moved = nullptr, *noise = nullptr, *margin = nullptr, *range = nullptr;
    uint64_t epoch = 0;
  };
  void EndWork(const std::string& scene, uint64_t epoch);
  void Refresh();  // scrape time

  std::shared_ptr<prometheus::Registry> registry_;
  std::shared_ptr<Collector> collector_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;

  prometheus::Family<prometheus::Counter>* requests_;
  prometheus::Family<prometheus::Histogram>* duration_;
  prometheus::Counter* push_bytes_;
  prometheus::Histogram* push_throughput_;
  prometheus::Family<prometheus::Gauge>* queue_depth_;
  prometheus::Family<prometheus::Counter>* landed_;
  prometheus::Counter* engine_seconds_[kEngineCalls];
  prometheus::Gauge *resident_, *device_total_, *device_free_, *staging_, *scenes_, *executor_depth_, *watchers_;
  prometheus::Family<prometheus::Counter> *steering_poses_, *published_, *moved_total_, *switches_, *skipped_;
  prometheus::Family<prometheus::Gauge> *steering_mi_, *moved_, *noise_, *margin_, *range_;
  std::shared_ptr<core::SteeringSink> observer_;

  std::mutex mu_;  // guards the three maps
  std::map<std::string, SceneSeries> scene_series_;
  uint64_t next_epoch_ = 1;
  std::map<std::pair<std::string, int>, prometheus::Counter*> requests_by_rpc_code_;
  std::unordered_map<std::string, prometheus::Histogram*> duration_by_rpc_;

  std::mutex source_mu_;  // guards source_ (held while it runs; never with mu_)
  std::function<Gauges()> source_;
};

class Metrics::WorkToken {
 public:
  WorkToken(Metrics* m, std::string scene, uint64_t epoch) : m_(m), scene_(std::move(scene)), epoch_(epoch) {}
  ~WorkToken() { m_->EndWork(scene_, epoch_); }

 private:
  Metrics* m_;
  std::string scene_;
  uint64_t epoch_;
};

}  // namespace vopt::server
