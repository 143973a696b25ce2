// The C++ client of vopt-server. Hides the proto, the chunking and the
// checksum of pushes, and sets a deadline on every call. Types are the
// engine's plain structs (vopt/engine/types.h), so results read the same as
// in local mode.
//
//   auto c = vopt::client::Client::Connect({});        // $VOPT_SERVER
//   c->CreateScene("run1", settings);
//   c->PushTimestep("run1", step, data, DataType::kF32, {nx, ny, nz});
//   auto best = c->BestView("run1");
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "vopt/engine/io.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"
#include "vopt/model/scene_settings.h"

namespace vopt::client {

using engine::Status;
using engine::StatusOr;

// In the message of an UNAVAILABLE that was a CANCELLED the caller did not
// cause: the server ended the call (shutting down, or a stalled push
// stream dropped); docs/service.md "Status codes".
inline constexpr const char* kServerEndedTheCall = "the server ended the call";

struct ClientOptions {
  // "HOST:PORT" or "unix:PATH"; empty: $VOPT_SERVER, else 127.0.0.1:50051.
  std::string address;
  // Bearer token; empty: the contents of token_file, else $VOPT_TOKEN.
  std::string token;
  std::string token_file;
  // TLS: the server's root certificate (PEM file); empty: plaintext.
  std::string tls_root_cert_file;
  // Mutual TLS (a server started with --tls-client-ca): this client's
  // certificate chain and private key (PEM files), both or neither; need
  // tls_root_cert_file.
  std::string tls_cert_file, tls_key_file;
  // Deadline of every call but pushes and watches.
  std::chrono::milliseconds deadline{60000};
  // Deadline of one push (the whole stream).
  std::chrono::milliseconds push_deadline{600000};
  size_t chunk_bytes = engine::kMaxChunkBytes;  // at most that
  // A push whose stream breaks (UNAVAILABLE: the connection went) asks the
  // server how much of it arrived (GetUploadOffset) and continues from there,
  // up to this many times; 0: a broken push fails at once. Each push carries
  // a fresh random upload_id. Each attempt has its own push_deadline; the
  // question waits up to 5 s for the connection to come back.
  int push_resumes = 3;
};

// A scene's configuration; defaults are docs/spec.md's.
struct SceneSettings {
  engine::TransferFunctionSpec tf = engine::DefaultTransferFunctionSpec();
  engine::CameraOptions camera;
  engine::MetricOptions metric;
  // The search: each field set replaces the server engine's default search
  // (engine::DefaultSearch: the CPU and CUDA engines' differ); unset fields
  // keep it. A SceneInfo from the server has every field set.
  engine::OptimiserOverrides optimiser;
  int history_size = engine::kDefaultHistorySize;
  // When the server searches after a push and streams the pose to watchers.
  model::AutoSearch auto_search = model::AutoSearch::kWhenWatched;
  // The automatic search's latency budget when the search sets no
  // pose_budget_ms (0: none; unset: the server engine's,
  // engine::DefaultAutoBudgetMs). A SceneInfo from the server has it set.
  std::optional<double> auto_budget_ms;
  model::SteeringOptions steering{.max_turn_deg = model::kDefaultMaxTurnDeg};  // how the steering pose follows the data
};

struct Dims {
  int nx = 0, ny = 0, nz = 0;
};
struct Spacing {
  double sx = 1, sy = 1, sz = 1;
};
// World position of node (0,0,0); must be finite.
struct Origin {
  double ox = 0, oy = 0, oz = 0;
};
// Where a brick lies: the offset of its node (0,0,0) in the global grid,
// and the global grid's dims (Client::PushBrick).
struct BrickPlacement {
  int x0 = 0, y0 = 0, z0 = 0;
  Dims global;
};

struct TimestepInfo {
  int64_t step = 0;
  Dims dims;
  Spacing spacing;
  Origin origin;
  engine::DataType dtype = engine::DataType::kF32;
  uint64_t bytes = 0;
  double value_min = 0, value_max = 0;
  uint64_t nan_nodes = 0;
  uint64_t device_bytes = 0;
  int64_t received_unix_ms = 0;
};

struct StepResult {
  int64_t step = 0;
  engine::Pose pose;
  double mi_bits = 0;
  int evaluations = 0;
  bool converged = false;
  double elapsed_ms = 0;
  int64_t unix_ms = 0;
  // The pose's camera terms (docs/spec.md §2, world coordinates); unset
  // only from a server that does not send them.
  std::optional<engine::CameraTerms> camera;
  // How the steering pose moved from the previous step's (unset from a
  // server that does not send it).
  std::optional<model::SteeringMove> move;
  std::vector<engine::CameraTerms> path_cameras;  // of move->path
  // How sure the answer is (docs/spec.md §6; the search's, as converged):
  // 0 and unset from a server that does not send them, and for a pose kept
  // without a search.
  double noise_bits = 0;
  std::optional<double> margin_bits;
  // The latency budget ran out (pose_budget_ms, or the automatic search's
  // auto_budget_ms): the best view so far.
  bool budget_limited = false;
};

struct SceneInfo {
  std::string name;
  SceneSettings settings;
  bool has_timestep = false;
  TimestepInfo current;
  std::vector<StepResult> history;  // oldest first
  std::string engine;
};

// How a push lands (PushTimestep).
struct PushOptions {
  // Steps never go backwards per scene: a step lower than the scene's
  // latest is refused FAILED_PRECONDITION naming both, unless replace (the
  // push then replaces the scene's timestep, e.g. a rerun from an earlier
  // step). The same step again is accepted either way.
  bool replace = false;
};

struct PushResult {
  TimestepInfo timestep;
  double server_ms = 0;  // header to swap, on the server
  double receive_ms = 0; // header to last chunk checked, on the server
  double land_ms = 0;    // engine upload and swap, on the server
  // The same data and config as the scene's current timestep: kept, with
  // its results, without an upload or a search.
  bool identical = false;
  double elapsed_ms = 0; // the whole call, here
  int resumes = 0;              // broken streams continued (ClientOptions::push_resumes)
  uint64_t resumed_offset = 0;  // where the last stream began (0: from the start)
};

// How much of a broken resumable push the server holds.
struct UploadOffset {
  uint64_t offset = 0;       // bytes, checked in order; 0: nothing held
  uint64_t total_bytes = 0;  // of the push held (0: nothing held)
};

struct CallInfo {
  int64_t step = 0;
  std::string engine;
  double engine_ms = 0;
  double server_ms = 0;
  double elapsed_ms = 0;
};

struct BestViewRequest {
  // Each field set replaces that field of the scene's optimiser options for
  // this query only; every unset field keeps the scene's (none set: the
  // scene's options exactly). BestViewResult::effective_options says what ran.
  engine::OptimiserOverrides options;
  std::vector<engine::Pose> seeds;
  bool warm_start = true;
  bool include_views = true;
  // Called as the search progresses (evaluations so far, the most it can
  // make = the scan's views + max_evals, best pose and MI so far).
  std::function<void(int, int, engine::Pose, double)> progress;
  // Also run a dense reference scan server-side and report the regret.
  bool reference = false;
  int reference_views = 0;  // 0: the server's default (2000)
  // With reference: the setting error under the scene's configuration at
  // this image size and ray step (both sides 0: off; step 0: 0.25).
  int setting_width = 0, setting_height = 0;
  double setting_step_factor = 0;
};

// The regret of a best-view answer against the server's reference scan.
struct RegretInfo {
  double bits = 0.0;        // reference best minus returned (signed)
  double fraction = 0.0;    // of the sphere's MI range
  double angle_deg = 0.0;
  engine::Pose reference_pose;
  double reference_mi_bits = 0.0, min_bits = 0.0, max_bits = 0.0;
  int reference_evaluations = 0;
  double returned_mi_bits = 0.0;  // the returned pose under the reference's configuration
};

struct BestViewResult {
  engine::Pose pose;
  engine::ViewResult best;
  int evaluations = 0;       // all, the scan's included
  int scan_evaluations = 0;  // the coarse scan's (never limited by max_evals)
  int launches = 0;          // engine calls (batches of views), the scan's included
  int starts = 0;
  // The options the server ran: the scene's with the request's set fields
  // (seeds empty; the request's seeds and the warm start are not in it).
  engine::OptimiserOptions effective_options;
  bool converged = false, warm_started = false;
  std::vector<engine::ViewResult> views;
  // The search's best distinct views (effective_options.top and
  // min_separation_deg), best first, with camera terms; empty from a
  // server that sends none.
  std::vector<engine::ViewResult> top_views;
  std::optional<RegretInfo> regret;  // when the request asked for reference
  std::optional<RegretInfo> setting_error;  // when it asked for a setting error
  // With warm start, pose is the steering pose and this says how it moved
  // from the scene's previous one (move->warm false: the global best).
  std::optional<model::SteeringMove> move;
  std::vector<engine::CameraTerms> path_cameras;
  int total_evaluations = 0;  // the steering's local refinement included
  // How sure the search's answer is (docs/spec.md §6 "How sure an answer
  // is"): the largest MI change under four 0.1-degree moves of it, and its
  // lead over the best view evaluated a basin separation away (unset: none
  // was, or a server that does not send it).
  double noise_bits = 0;
  std::optional<double> margin_bits;
  bool budget_limited = false;  // pose_budget_ms ran out: the best view so far
  CallInfo info;
};

struct ViewSet {
  enum Kind { kGrid, kFibonacci } kind = kGrid;
  int n_theta = 36, n_phi = 36;  // grid
  int n = 0;                     // fibonacci
};

struct MapResult {
  std::string set_name, label;
  std::vector<engine::ViewResult> views;
  int best_index = -1, worst_index = -1;
  CallInfo info;
};

struct RenderResult {
  std::vector<uint8_t> png;
  int width = 0, height = 0;
  engine::Pose pose;
  std::optional<engine::CameraTerms> camera;  // of pose, as for StepResult
  CallInfo info;
};

// A step's best-view result as WatchBestView streams it, with its scene.
struct SteeringPose : StepResult {
  std::string scene;
  // With a watch rate: a display track's pose between two published ones
  // (pose and camera interpolated; the rest the published pose's).
  bool interpolated = false;
};

struct ServerStats {
  std::string engine;
  uint64_t pushes = 0, pushes_failed = 0, push_bytes = 0;
  uint64_t queries = 0, queries_failed = 0, queries_rejected = 0, evaluations = 0;
  uint64_t resident_bytes = 0, staging_bytes = 0, device_total_bytes = 0, device_free_bytes = 0;
  int scenes = 0, queue_depth = 0, pushes_in_progress = 0, watchers = 0;
  double uptime_s = 0;
  double evaluate_p50_ms = 0, best_view_p50_ms = 0, push_p50_ms = 0;
};

class Watch;

class Client {
 public:
  static StatusOr<std::unique_ptr<Client>> Connect(const ClientOptions& options = {});
  ~Client();

  const std::string& address() const;

  StatusOr<SceneInfo> CreateScene(const std::string& name, const SceneSettings& settings = {});
  StatusOr<SceneInfo> GetScene(const std::string& name);
  StatusOr<std::vector<SceneInfo>> ListScenes();
  StatusOr<SceneInfo> UpdateScene(const std::string& name, const SceneSettings& settings);
  Status DeleteScene(const std::string& name);

  // Pushes nx*ny*nz elements of dtype (little-endian, x fastest) from data,
  // node (0,0,0) at origin in world coordinates (camera terms are reported
  // there). progress(bytes sent, total) after each chunk. Bad input (a
  // negative dim, a size over 64 bits, null `data`, a spacing not finite or
  // negative, an origin not finite) is INVALID_ARGUMENT naming it, before
  // anything is sent.
  StatusOr<PushResult> PushTimestep(const std::string& scene, int64_t step, const void* data,
                                    engine::DataType dtype, Dims dims, Spacing spacing, Origin origin,
                                    const std::function<void(uint64_t, uint64_t)>& progress = nullptr);
  // A push that breaks is resumed (ClientOptions::push_resumes); another
  // error ends it, as does a resume the server refuses (its bytes expired:
  // then the push starts over once, from offset 0, within the same budget).
  // The same with PushOptions (replace: a step lower than the scene's latest).
  StatusOr<PushResult> PushTimestep(const std::string& scene, int64_t step, const void* data,
                                    engine::DataType dtype, Dims dims, Spacing spacing, Origin origin,
                                    const PushOptions& options,
                                    const std::function<void(uint64_t, uint64_t)>& progress = nullptr);
  // The same at origin (0, 0, 0).
  StatusOr<PushResult> PushTimestep(const std::string& scene, int64_t step, const void* data,
                                    engine::DataType dtype, Dims dims, Spacing spacing = {},
                                    const std::function<void(uint64_t, uint64_t)>& progress = nullptr) {
    return PushTimestep(scene, step, data, dtype, dims, spacing, Origin{}, progress);
  }

  // One brick of a timestep, to the rank of an MPI service (`vopt-server
  // --mpi`, docs/service.md "MPI service") that holds it: dims are the
  // brick's (each >= 1), spacing and origin the global grid's. Returns once
  // every rank holds its brick of the step and the step landed (timestep:
  // the global grid), or when the brick is refused (INVALID_ARGUMENT naming
  // the rank, the box and the grid; ABORTED when a newer step landed first;
  // ALREADY_EXISTS for a second brick of the step on that rank). Resumes as
  // PushTimestep does.
  StatusOr<PushResult> PushBrick(const std::string& scene, int64_t step, const void* data, engine::DataType dtype,
                                 Dims dims, BrickPlacement placement, Spacing spacing = {}, Origin origin = {},
                                 const std::function<void(uint64_t, uint64_t)>& progress = nullptr);

  // The bytes of upload `upload_id` (a broken push to `scene`) the server
  // holds; waits (up to 5 s, or the call deadline) for a connection.
  StatusOr<UploadOffset> GetUploadOffset(const std::string& scene, const std::string& upload_id);

  StatusOr<std::vector<engine::ViewResult>> EvaluateViews(const std::string& scene,
                                                          const std::vector<engine::Pose>& poses,
                                                          CallInfo* info = nullptr);
  StatusOr<engine::ViewResult> EvaluateView(const std::string& scene, engine::Pose pose,
                                            CallInfo* info = nullptr);
  StatusOr<BestViewResult> BestView(const std::string& scene, const BestViewRequest& request = {});
  StatusOr<MapResult> MapViews(const std::string& scene, const ViewSet& set,
                               const std::function<void(int64_t, int64_t)>& progress = nullptr);
  // transparent: alpha from the accumulated opacity, straight colour
  // (docs/spec.md §3), instead of opaque over black.
  StatusOr<RenderResult> RenderView(const std::string& scene, engine::Pose pose, int width = 0,
                                    int height = 0, bool use_best_pose = false, bool transparent = false);
  StatusOr<ServerStats> GetStats();
  // grpc.health.v1: OK when the server reports SERVING.
  Status CheckHealth(const std::string& service = "");

  // Blocks, calling on_pose for every steering pose, until on_pose returns
  // false, the stream ends, or Cancel() on the returned handle's twin.
  // rate_hz > 0: a display track at that many poses a second
  // (WatchBestViewRequest.rate_hz; docs/service.md "Steering").
  Status WatchBestView(const std::string& scene, const std::function<bool(const SteeringPose&)>& on_pose,
                       bool send_latest = false, double rate_hz = 0);
  // The same on a thread of its own; stop it with Watch::Stop().
  std::unique_ptr<Watch> StartWatch(const std::string& scene, std::function<void(const SteeringPose&)> on_pose,
                                    bool send_latest = false, double rate_hz = 0);

  struct Impl;

 private:
  explicit Client(std::unique_ptr<Impl> impl);
  StatusOr<PushResult> Push(const std::string& scene, int64_t step, const void* data, engine::DataType dtype,
                            Dims dims, Spacing spacing, Origin origin, const BrickPlacement* brick,
                            const PushOptions& options, const std::function<void(uint64_t, uint64_t)>& progress);
  std::unique_ptr<Impl> impl_;
  friend class Watch;
};

class Watch {
 public:
  ~Watch();  // stops
  void Stop();
  // The stream's final status once it ended (OK after Stop()).
  Status Join();

 private:
  friend class Client;
  Watch() = default;
  struct State;
  std::shared_ptr<State> state_;
  std::thread thread_;
};

// Pushes timesteps from a bounded queue on a thread of its own, so the
// simulation never waits for the network (unless it asks to: kBlock).
class AsyncPusher {
 public:
  enum class Policy {
    kBlock,       // Push() waits for room in the queue
    kDropOldest,  // Push() drops the oldest queued timestep
  };
  struct Result {
    int64_t step = 0;
    Status status;
    PushResult push;  // when status is OK
  };
  struct Counters {
    uint64_t queued = 0, pushed = 0, dropped = 0, failed = 0;
  };

  // client must outlive the pusher.
  AsyncPusher(Client* client, std::string scene, size_t capacity = 2, Policy policy = Policy::kDropOldest,
              std::function<void(const Result&)> on_done = nullptr);
  ~AsyncPusher();  // Flush(), then stop

  // Checks the input as PushTimestep does (INVALID_ARGUMENT naming the dims,
  // a null `data`, or the spacing or origin field; nothing is queued then),
  // copies the data, queues it and returns.
  Status Push(int64_t step, const void* data, engine::DataType dtype, Dims dims, Spacing spacing = {},
              Origin origin = {});
  // Waits until every queued timestep was sent (or failed).
  void Flush();
  Counters counters() const;
  // The last failure (OK when none).
  Status last_error() const;

 private:
  struct Item {
    int64_t step;
    std::vector<uint8_t> bytes;
    engine::DataType dtype;
    Dims dims;
    Spacing spacing;
    Origin origin;
  };
  void Loop();

  Client* client_;
  const std::string scene_;
  const size_t capacity_;
  const Policy policy_;
  std::function<void(const Result&)> on_done_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  bool busy_ = false, stop_ = false;
  Counters counters_;
  Status last_error_;
  std::thread thread_;
};

}  // namespace vopt::client
