// The scene core: scenes, their timesteps and per-step results, the
// steering pose, the automatic search, and the queries (evaluate, best view,
// map, render), over one engine shared fairly by every scene. It knows no
// transport: the gRPC service and the CLI's local mode both run on it.
//
// Scheduling (docs/design.md "Scheduling"):
// - Each scene has its own queue and worker; explicit queries run in arrival
//   order, the automatic after-push search only when no explicit query of
//   the scene waits (an explicit query cancels a running automatic search at
//   its next batch; the search is then run again, from the start, after it).
// - The engine is taken one turn at a time (one engine call of at most
//   kCpuTurnViews / kCudaTurnViews views), in arrival order across scenes
//   (round-robin by turn); a landing push goes before any query. A long map
//   on one scene therefore delays another scene's push or query by at most
//   one turn.
// - Cancellation and deadlines take effect between turns, and within a
//   turn wherever the engine polls (the CPU engine between views and within
//   a render); cancellation granularity is one turn.
//
// Thread safety: every method may be called from any thread. Completion
// callbacks (`Done`) run on the scene's worker thread, or on the caller's
// thread for a request refused before it was queued; they must not block.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vopt/core/scene_settings.h"
#include "vopt/core/steering.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/queries.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::core {

template <class T>
using Done = std::function<void(engine::StatusOr<T>)>;

// Views of one engine turn (docs/design.md "Scheduling"): on the CPU a
// view takes milliseconds, so a turn is short; on CUDA a turn is one launch
// of a full batch, where batching pays (docs/benchmarks.md).
inline constexpr size_t kCpuTurnViews = 8;
inline constexpr size_t kCudaTurnViews = 64;
// The views of one turn: `turn_views` when positive, else the engine's
// default above.
inline size_t TurnViewsFor(int turn_views, engine::EngineKind kind) {
  if (turn_views > 0) return static_cast<size_t>(turn_views);
  return kind == engine::EngineKind::kCuda ? kCudaTurnViews : kCpuTurnViews;
}

struct CoreOptions {
  int max_scenes = engine::kDefaultMaxScenes;
  // Explicit queries waiting or running, all scenes together; beyond it
  // RESOURCE_EXHAUSTED, except for a client with none waiting or running
  // (QueryControl::client): one client's queue never refuses another's
  // first query.
  int max_queued_queries = 16;
  // One client's explicit queries waiting or running; beyond it
  // RESOURCE_EXHAUSTED. 0: no cap of its own (max_queued_queries).
  int max_client_queries = 0;
  size_t view_cache_entries = engine::kViewCacheEntries;  // per scene; 0: no cache
  int turn_views = 0;  // views per engine turn; 0: kCpuTurnViews or kCudaTurnViews by engine
  // Every scene's resident timesteps together (engine bytes); a push that
  // would pass it is refused RESOURCE_EXHAUSTED and changes nothing. 0: no limit.
  uint64_t max_resident_bytes = 0;
  // Non-empty: durable scenes (docs/service.md "Durable state"). Each
  // scene's settings and current timestep are kept in this directory, each
  // written to a temporary file, fsynced, renamed and the directory fsynced
  // before CreateScene/UpdateScene return or Land's `done` reports success;
  // DeleteScene removes them. SceneCore::LoadState() must run first.
  std::string state_dir;
  // Called after every engine call with its kind and time (for metrics).
  enum Call { kEvaluate, kBestView, kMap, kRender, kUpload };
  std::function<void(Call, double ms, size_t views)> on_engine_call;
  // Called when an automatic search of `scene` is queued; the token it
  // returns is held until the search ends (for per-scene work gauges).
  std::function<std::shared_ptr<void>(const std::string& scene)> begin_work;
};

// What the caller can stop: polled between batches.
struct QueryControl {
  std::function<bool()> cancelled;  // may be empty
  std::chrono::system_clock::time_point deadline = std::chrono::system_clock::time_point::max();
  // Who the query is counted against (CoreOptions::max_client_queries): the
  // server's name of the caller; every query without one is one client.
  std::string client;
};

// A timestep as pushed: what the transport knows besides the values.
struct TimestepMeta {
  int64_t step = 0;
  engine::DataType dtype = engine::DataType::kF32;
  uint64_t bytes = 0;                   // raw bytes received
  std::optional<uint32_t> crc32c;       // of the raw bytes (pushes carry it)
  // Set: a step lower than the scene's current one lands (and replaces it);
  // unset, such a landing is refused (CheckStepOrder). Not kept.
  bool replace = false;
};

// Steps never go backwards per scene (docs/service.md "Step order"): OK
// when the scene has no timestep (latest null), `step` >= *latest, or
// `replace`; else FAILED_PRECONDITION naming the scene and both steps.
// Negative steps are allowed and ordered as integers.
engine::Status CheckStepOrder(const std::string& scene, const int64_t* latest, int64_t step, bool replace);

struct TimestepInfo {
  TimestepMeta meta;
  int nx = 0, ny = 0, nz = 0;
  double sx = 1, sy = 1, sz = 1;
  std::array<double, 3> origin{};
  double value_min = 0, value_max = 0;
  uint64_t nan_nodes = 0;
  uint64_t device_bytes = 0;
  int64_t received_unix_ms = 0;
};

// A step's steering answer, as the history keeps it and watchers get it.
struct StepResult {
  int64_t step = 0;
  engine::Pose pose;
  double mi_bits = 0;
  int evaluations = 0;
  bool converged = false;
  double elapsed_ms = 0;
  int64_t unix_ms = 0;
  engine::CameraTerms camera;
  SteeringMove move;
  std::vector<engine::CameraTerms> path_cameras;  // of move.path
  // How sure the global search's answer is (engine::BestViewResult's, as
  // `converged`; docs/spec.md §6): 0 and unset for a pose kept without a
  // search (unchanged data); an identical push keeps the previous step's.
  double noise_bits = 0;
  std::optional<double> margin_bits;
  // The latency budget ran out: the best view so far (SteeringAnswer's).
  bool budget_limited = false;
  // A display track's pose between two published ones (PacedSink): the
  // pose and camera are interpolated, the rest is the published pose's.
  bool interpolated = false;
};

struct SceneView {
  std::string name;
  int64_t created_unix_ms = 0;
  SceneSettings settings;
  bool has_timestep = false;
  TimestepInfo current;
  std::vector<StepResult> history;  // oldest first
  int watchers = 0;
};

struct LandReply {
  TimestepInfo info;
  bool identical = false;  // same data and config as the current timestep: kept, no upload
  double land_ms = 0;      // waiting for the engine, upload and swap
};

struct EvaluateReply {
  std::vector<engine::ViewResult> views;  // with camera terms
  int64_t step = 0;
  double engine_ms = 0;
  int cached = 0;  // views answered from the scene's cache
};

struct BestViewProgress {
  int evaluations = 0;
  int max_evals = 0;
  int scan_views = 0;
  bool have_best = false;
  engine::Pose best_pose;
  double best_bits = 0;
};

struct BestViewQuery {
  engine::OptimiserOverrides overrides;  // over the scene's options
  std::vector<engine::Pose> seeds;
  bool warm_start = true;  // steer from the scene's last pose (else the global best)
  std::optional<engine::ReferenceOptions> reference;
  std::function<void(const BestViewProgress&)> progress;  // on the worker
};

struct BestViewReply {
  engine::BestViewAnswer answer;        // the global search (+ reference)
  engine::ViewResult best;              // the answer's view, with camera terms
  engine::Pose pose;
  engine::OptimiserOptions effective;   // seeds cleared
  bool warm_started = false;
  SteeringMove move;
  std::vector<engine::CameraTerms> path_cameras;
  int evaluations = 0;                  // the local refinement's included
  bool budget_limited = false;          // pose_budget_ms ran out (SteeringAnswer's)
  int64_t step = 0;
  double engine_ms = 0;
};

struct MapReply {
  engine::MapAnswer map;  // views with camera terms
  int64_t step = 0;
  double engine_ms = 0;
};

struct RenderQuery {
  engine::Pose pose;
  bool use_best = false;  // the scene's latest steering pose instead
  int width = 0, height = 0;  // 0: the scene's
  bool transparent = false;   // alpha from the opacity (docs/spec.md §3)
};

struct RenderReply {
  engine::Image image;
  engine::Pose pose;  // canonical
  engine::CameraTerms camera;
  int64_t step = 0;
  double engine_ms = 0;
};

// Where a scene's steering poses go (WatchBestView). Called on the scene's
// worker; must not block.
class SteeringSink {
 public:
  virtual ~SteeringSink() = default;
  virtual void OnPose(const std::string& scene, const StepResult& result) = 0;
  // The scene went (OK) or the core is draining (UNAVAILABLE).
  virtual void OnEnd(const engine::Status& status) = 0;
  // A closed sink is dropped at the next pose.
  virtual bool closed() const = 0;
  // False for an observer (the server's metrics): it gets every pose the
  // watchers get and the poses explicit BestView queries record, but it is
  // no watcher: SceneView::watchers and Counters::watchers do not count it,
  // and a kWhenWatched scene does not search for it.
  virtual bool watcher() const { return true; }
};

class SceneCore {
 public:
  SceneCore(std::unique_ptr<engine::Engine> engine, CoreOptions options);
  ~SceneCore();  // Stop()
  SceneCore(const SceneCore&) = delete;
  SceneCore& operator=(const SceneCore&) = delete;

  std::string engine_description() const;
  engine::EngineKind engine_kind() const;
  engine::MemoryInfo Memory() const;
  // engine::DefaultSearch of this core's engine: the base of every scene's
  // search options that the caller does not set.
  engine::OptimiserOptions DefaultSearch() const;
  // engine::DefaultAutoBudgetMs of this core's engine: a scene's
  // auto_budget_ms where its creator sets none on the wire.
  double DefaultAutoBudgetMs() const;

  // With CoreOptions::state_dir: opens (creates) the directory and loads
  // every scene kept there with its timestep, each file's CRC-32C and
  // contents verified first. A damaged or partial file is skipped (its scene
  // or timestep is not served) and named in the report; leftover temporary
  // files (a write the crash interrupted, never acknowledged) and timesteps
  // of no scene (an interrupted delete) are removed. Precondition: called
  // once, before any other method (until then, with state_dir, CreateScene
  // and Land are FAILED_PRECONDITION). Errors: INVALID_ARGUMENT when the
  // directory cannot be created, listed or written. Without state_dir: an
  // empty report.
  struct StateReport {
    int scenes = 0, timesteps = 0;        // loaded
    std::vector<std::string> skipped;     // "FILE: why", each not served
    std::vector<std::string> removed;     // leftover temporaries and orphans
    double ms = 0;
  };
  engine::StatusOr<StateReport> LoadState();

  // Scenes. Errors: INVALID_ARGUMENT (settings: ValidateSceneSettings,
  // naming "config.<field>" and the value), ALREADY_EXISTS, NOT_FOUND,
  // RESOURCE_EXHAUSTED (max_scenes), and with state_dir INVALID_ARGUMENT
  // for a name that is not [A-Za-z0-9._-]{1,128} and INTERNAL or
  // RESOURCE_EXHAUSTED (disk full) when the settings cannot be written. A
  // refused create or update changes nothing (no scene, or the scene's
  // settings as they were).
  engine::StatusOr<SceneView> CreateScene(const std::string& name, SceneSettings settings);
  engine::StatusOr<SceneView> GetScene(const std::string& name) const;
  std::vector<SceneView> ListScenes() const;
  engine::StatusOr<SceneView> UpdateScene(const std::string& name, SceneSettings settings);
  // Queued work ends NOT_FOUND; watchers get OnEnd(OK). The timestep's
  // memory goes back to the system (malloc_trim) once no query holds it.
  engine::Status DeleteScene(const std::string& name);

  // Makes `volume` the scene's current timestep: uploads it (before any
  // query's next batch) and swaps it in; queries running on the old one
  // finish on it. With state_dir the timestep is on disk (fsynced, renamed)
  // before it is swapped in and `done` reports success; a write that fails
  // fails the landing and leaves the scene's timestep as it was. Then, if the scene searches on its own, queues the
  // automatic search.
  void Land(const std::string& name, engine::Volume volume, TimestepMeta meta, Done<LandReply> done);
  // Lands a timestep that is made resident elsewhere and never lies whole
  // in this process (the MPI service's bricks, docs/service.md "MPI
  // service"): `geometry` gives its dims, spacing and origin (its data stays
  // empty) and `upload` makes it resident, called in the landing's engine
  // turn in place of the engine's upload with the scene's NaN policy. The
  // rest is Land's: the resident limit, the swap, counters, the automatic
  // search and the watchers; never `identical`, and min_change does not
  // apply (the values are not here to compare: every landing searches when
  // the scene searches on its own). FAILED_PRECONDITION with state_dir.
  using ResidentUpload =
      std::function<engine::StatusOr<std::shared_ptr<const engine::ResidentVolume>>(engine::NanPolicy)>;
  void LandResident(const std::string& name, engine::Volume geometry, ResidentUpload upload, TimestepMeta meta,
                    Done<LandReply> done);
  // A float buffer the scene's last landing left over (empty if none).
  std::vector<float> TakeSpare(const std::string& name);
  void GiveSpare(const std::string& name, std::vector<float> spare);

  void Evaluate(const std::string& name, std::vector<engine::Pose> poses, QueryControl control,
                Done<EvaluateReply> done);
  void BestView(const std::string& name, BestViewQuery query, QueryControl control, Done<BestViewReply> done);
  void Map(const std::string& name, std::vector<engine::Pose> poses, std::function<void(size_t, size_t)> progress,
           QueryControl control, Done<MapReply> done);
  void Render(const std::string& name, RenderQuery query, QueryControl control, Done<RenderReply> done);

  // Adds a sink; with send_latest the latest step result (if any) first.
  engine::Status Watch(const std::string& name, std::shared_ptr<SteeringSink> sink, bool send_latest);

  // Refuses new work (UNAVAILABLE), cancels automatic searches, ends the
  // watchers (UNAVAILABLE). Queued explicit queries still run.
  void BeginDrain();
  // Blocks until every queue is empty (false on timeout).
  bool WaitIdle(std::chrono::milliseconds timeout);
  // BeginDrain(), runs what is queued, joins the workers; later work is
  // refused UNAVAILABLE. Idempotent.
  void Stop();

  // For stats.
  struct Counters {
    uint64_t queries = 0, queries_failed = 0, queries_rejected = 0, evaluations = 0, cached_views = 0;
    uint64_t auto_searches = 0, skipped_searches = 0;
    int scenes = 0, watchers = 0, queued = 0;
    uint64_t resident_bytes = 0, spare_bytes = 0;
  };
  Counters counters() const;

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Blocking forms for single-threaded callers (the CLI's local mode, tests).
engine::StatusOr<LandReply> LandNow(SceneCore& core, const std::string& name, engine::Volume volume,
                                    TimestepMeta meta);
engine::StatusOr<EvaluateReply> EvaluateNow(SceneCore& core, const std::string& name,
                                            std::vector<engine::Pose> poses, QueryControl control = {});
engine::StatusOr<BestViewReply> BestViewNow(SceneCore& core, const std::string& name, BestViewQuery query,
                                            QueryControl control = {});
engine::StatusOr<MapReply> MapNow(SceneCore& core, const std::string& name, std::vector<engine::Pose> poses,
                                  std::function<void(size_t, size_t)> progress = nullptr,
                                  QueryControl control = {});
engine::StatusOr<RenderReply> RenderNow(SceneCore& core, const std::string& name, RenderQuery query,
                                        QueryControl control = {});

}  // namespace vopt::core
