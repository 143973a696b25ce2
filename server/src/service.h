// The ViewOptimiser service (callback API) over the scene core. Handlers
// only admit (auth, readiness, drain), check and convert the wire form,
// submit to the core, and convert its answer back; scenes, timesteps,
// steering and scheduling are the core's (vopt/core/scene_core.h).
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <vector>

#include "auth.h"
#include "held_uploads.h"
#include "idle_watch.h"
#include "latency_recorder.h"
#include "metrics.h"
#include "mpi_role.h"
#include "push_reactor.h"
#include "streams.h"
#include "vopt/core/scene_core.h"
#include "vopt/server/server.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"
#include "vopt/wire/convert.h"

namespace vopt::server {

namespace pb = ::vopt::v1;

class ServiceImpl final : public pb::ViewOptimiser::CallbackService {
 public:
  // role: a rank of an MPI service (null: a plain server).
  ServiceImpl(const ServerOptions& options, Gate gate, MpiRole* role = nullptr);
  ~ServiceImpl() override;

  // Creates the engine and the core; until then calls get UNAVAILABLE.
  engine::Status Init();
  std::string engine_description() const { return engine_desc_; }
  uint64_t max_resident_bytes() const { return max_resident_bytes_; }  // after Init
  // Refuse new calls, close watchers, wait for in-flight work.
  void BeginDrain();
  bool WaitInFlight(std::chrono::milliseconds timeout);
  void StopExecutor() {
    if (core_) core_->Stop();
  }
  Metrics& metrics() { return metrics_; }

  grpc::ServerUnaryReactor* CreateScene(grpc::CallbackServerContext*, const pb::CreateSceneRequest*,
                                        pb::Scene*) override;
  grpc::ServerUnaryReactor* GetScene(grpc::CallbackServerContext*, const pb::GetSceneRequest*,
                                     pb::Scene*) override;
  grpc::ServerUnaryReactor* ListScenes(grpc::CallbackServerContext*, const pb::ListScenesRequest*,
                                       pb::ListScenesResponse*) override;
  grpc::ServerUnaryReactor* UpdateScene(grpc::CallbackServerContext*, const pb::UpdateSceneRequest*,
                                        pb::Scene*) override;
  grpc::ServerUnaryReactor* DeleteScene(grpc::CallbackServerContext*, const pb::DeleteSceneRequest*,
                                        pb::DeleteSceneResponse*) override;
  grpc::ServerReadReactor<pb::PushTimestepRequest>* PushTimestep(
      grpc::CallbackServerContext*, pb::PushTimestepResponse*) override;
  grpc::ServerUnaryReactor* GetUploadOffset(grpc::CallbackServerContext*, const pb::GetUploadOffsetRequest*,
                                            pb::GetUploadOffsetResponse*) override;
  grpc::ServerUnaryReactor* EvaluateView(grpc::CallbackServerContext*, const pb::EvaluateViewRequest*,
                                         pb::EvaluateViewResponse*) override;
  grpc::ServerUnaryReactor* BestView(grpc::CallbackServerContext*, const pb::BestViewRequest*,
                                     pb::BestViewResponse*) override;
  grpc::ServerWriteReactor<pb::BestViewEvent>* BestViewStream(grpc::CallbackServerContext*,
                                                             const pb::BestViewRequest*) override;
  grpc::ServerUnaryReactor* MapViews(grpc::CallbackServerContext*, const pb::MapViewsRequest*,
                                     pb::MapViewsResponse*) override;
  grpc::ServerWriteReactor<pb::MapViewsEvent>* MapViewsStream(grpc::CallbackServerContext*,
                                                             const pb::MapViewsRequest*) override;
  grpc::ServerUnaryReactor* RenderView(grpc::CallbackServerContext*, const pb::RenderViewRequest*,
                                       pb::RenderViewResponse*) override;
  grpc::ServerWriteReactor<pb::SteeringPose>* WatchBestView(grpc::CallbackServerContext*,
                                                           const pb::WatchBestViewRequest*) override;
  grpc::ServerUnaryReactor* GetStats(grpc::CallbackServerContext*, const pb::GetStatsRequest*,
                                     pb::Stats*) override;

 private:
  // Auth, readiness and drain: the status every call checks first. With an
  // ACL, *caller (when given) is the caller's entry (else null: anything).
  // On ranks > 0 of an MPI service only pushes (of bricks) are admitted.
  engine::Status Admit(grpc::CallbackServerContext* ctx, const Acl::Caller** caller = nullptr,
                       bool push = false) const;
  // FAILED_PRECONDITION on ranks > 0 of an MPI service: what they refuse.
  engine::Status NotLeader() const;
  // Admit, the scene name checked (`field` names it), then the ACL: may the
  // caller do `action` to it. *client (when given): who the caller is
  // (ClientOf), for its share of the queries.
  engine::Status AdmitScene(grpc::CallbackServerContext* ctx, const std::string& scene, const char* field,
                            AclAction action, std::string* client = nullptr) const;
  // A finished query: counted, logged when it failed, timed.
  void Finished(const char* what, const engine::Status& s, std::chrono::steady_clock::time_point t0,
                LatencyRecorder* lat);

  const ServerOptions options_;
  const Gate gate_;
  MpiRole* const role_;  // null: not an MPI service
  std::string engine_desc_;
  uint64_t max_resident_bytes_ = 0;
  std::unique_ptr<core::SceneCore> core_;
  std::atomic<bool> ready_{false}, draining_{false};
  std::atomic<int> in_flight_{0};
  PushPath push_;  // what every PushTimestep reactor is handed
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();

  struct Counters {
    LatencyRecorder evaluate, best, map, render;  // the pushes': push_.counters
  } stats_;

  // Last: the /metrics exposer stops before anything its scrapes read goes.
  Metrics::Gauges SampleGauges() const;
  Metrics metrics_;
};

}  // namespace vopt::server
