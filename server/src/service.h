// The ViewOptimiser service (callback API). Handlers only translate: check
// the caller and the wire form, convert, submit to the executor that owns the
// engine, convert back.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "executor.h"
#include "metrics.h"
#include "streams.h"
#include "volume_store.h"
#include "vopt/engine/engine.h"
#include "vopt/server/server.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"
#include "vopt/wire/convert.h"

namespace vopt::server {

namespace pb = ::vopt::v1;

// Latency samples of one kind of call (a window of the latest 4096).
class LatencyRecorder {
 public:
  void Add(double ms);
  void Fill(pb::LatencyStats* out) const;

 private:
  mutable std::mutex mu_;
  uint64_t count_ = 0;
  double sum_ = 0, max_ = 0;
  std::vector<double> window_;
  size_t next_ = 0;
};

struct SceneState {
  std::string name;
  int64_t created_unix_ms = 0;
  std::mutex mu;  // guards everything below
  wire::SceneSettings settings;
  std::shared_ptr<const engine::ResidentVolume> volume;
  pb::TimestepInfo info;
  uint64_t generation = 0;  // pushes landed
  std::deque<pb::StepResult> history;
  std::optional<engine::Pose> last_best;
  std::vector<std::shared_ptr<WriteStream<pb::SteeringPose>>> watchers;
  bool deleted = false;
  // The float buffer of the last landed push, kept for the next one of the
  // same size (the engine holds its own copy).
  std::vector<float> spare;
};

// What a query works on: taken under the scene's lock, then used without it.
struct Snapshot {
  std::shared_ptr<SceneState> scene;
  std::shared_ptr<const engine::ResidentVolume> volume;
  wire::SceneSettings settings;
  int64_t step = 0;
  std::array<double, 3> origin{};  // the timestep's, from its push header
  uint64_t generation = 0;
  std::optional<engine::Pose> last_best;
};

class ServiceImpl final : public pb::ViewOptimiser::CallbackService {
 public:
  explicit ServiceImpl(const ServerOptions& options);
  ~ServiceImpl() override;

  // Creates the engine; until then calls get UNAVAILABLE.
  engine::Status Init();
  std::string engine_description() const { return engine_desc_; }
  // Refuse new calls, close watchers, wait for in-flight work.
  void BeginDrain();
  bool WaitInFlight(std::chrono::milliseconds timeout);
  void StopExecutor() { executor_.Stop(); }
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
  friend class PushReactor;

  // Auth, readiness and drain: the status every call checks first.
  engine::Status Admit(grpc::CallbackServerContext* ctx) const;
  engine::StatusOr<std::shared_ptr<SceneState>> FindScene(const std::string& name,
                                                          const std::string& field) const;
  engine::StatusOr<Snapshot> Take(const std::shared_ptr<SceneState>& scene) const;
  void FillScene(SceneState& s, pb::Scene* out) const;  // s.mu held

  // Runs work on the executor (bounded queue), then finishes the call.
  using Work = std::function<engine::Status(const engine::EvalControl&)>;
  void Submit(grpc::CallbackServerContext* ctx, grpc::ServerUnaryReactor* reactor, LatencyRecorder* lat,
              const char* what, Work work);
  // The same for a streaming call; the result is sent by work itself.
  template <class T>
  void SubmitStream(grpc::CallbackServerContext* ctx, std::shared_ptr<WriteStream<T>> stream,
                    LatencyRecorder* lat, const char* what, Work work);

 public:
  // The searches, on the executor thread.
  struct BestViewOut {
    engine::BestViewResult result;
    engine::OptimiserOptions effective;  // the scene's with the request's fields; seeds cleared
    double engine_ms = 0;
    bool warm_started = false;
    bool has_regret = false;  // the request asked for a reference scan
    pb::Regret regret;
  };

 private:
  engine::StatusOr<BestViewOut> RunBestView(const Snapshot& snap, const pb::BestViewRequest& req,
                                            const engine::EvalControl& control,
                                            const std::function<void(const pb::BestViewProgress&)>& progress);
  void RecordBest(const Snapshot& snap, const BestViewOut& out, double elapsed_ms, bool notify);
  engine::Status RunMap(const Snapshot& snap, const pb::MapViewsRequest& req,
                        const engine::EvalControl& control, pb::MapViewsResponse* resp,
                        const std::function<void(int64_t, int64_t)>& progress);
  void AutoBestView(std::shared_ptr<SceneState> scene, uint64_t generation);

  // PushReactor's end: convert, upload, swap (on the executor).
  engine::Status LandTimestep(const std::shared_ptr<SceneState>& scene, engine::Volume* volume,
                              const pb::TimestepHeader& header, pb::PushTimestepResponse* resp);

  const ServerOptions options_;
  std::unique_ptr<engine::Engine> engine_;
  std::string engine_desc_;
  Executor executor_;
  StagingLimits staging_limits_;
  StagingAccount staging_;
  std::atomic<bool> ready_{false}, draining_{false};
  std::atomic<int> in_flight_{0};
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();

  mutable std::mutex scenes_mu_;
  std::map<std::string, std::shared_ptr<SceneState>> scenes_;

  struct Counters {
    std::atomic<uint64_t> pushes{0}, pushes_failed{0}, push_bytes{0};
    std::atomic<uint64_t> queries{0}, queries_failed{0}, queries_rejected{0}, evaluations{0};
    LatencyRecorder push, evaluate, best, map, render;
  } stats_;

  // Last: the /metrics exposer stops before anything its scrapes read goes.
  Metrics::Gauges SampleGauges() const;
  Metrics metrics_;
};

}  // namespace vopt::server
