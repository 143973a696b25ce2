// The scene core's state: scenes, their strands, the engine's turns.
#pragma once

#include <atomic>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "detail/engine_turns.h"
#include "detail/state_dir.h"
#include "detail/strand.h"
#include "detail/value_histogram.h"
#include "detail/view_cache.h"
#include "vopt/core/scene_core.h"

namespace vopt::core {

struct Scene {
  Scene(std::string n, size_t cache_entries) : name(std::move(n)), cache(cache_entries) {}
  const std::string name;
  int64_t created_unix_ms = 0;

  std::mutex update_mu;   // UpdateScene's, whole: its file and its settings in one order
  mutable std::mutex mu;  // guards everything down to `spare`
  SceneSettings settings;
  uint64_t config_version = 0;   // bumped by UpdateScene
  std::shared_ptr<const engine::ResidentVolume> volume;
  TimestepInfo info;
  uint64_t generation = 0;       // timesteps landed
  std::deque<StepResult> history;
  std::optional<engine::Pose> last_pose;  // the steering pose
  uint64_t last_pose_generation = 0;      // the timestep it was found on
  uint64_t last_pose_config = ~0ull;      // and under which config
  uint64_t published_generation = 0;      // the newest timestep whose pose its watchers were sent
  detail::ValueHistogram histogram;       // the current timestep's (min_change only)
  std::vector<std::shared_ptr<SteeringSink>> watchers;
  bool deleted = false;
  std::vector<float> spare;

  // The scene's worker, and what only it touches.
  detail::Strand strand;
  detail::ViewCache cache;
};

// What a query works on: taken under the scene's lock, used without it.
struct Snap {
  std::shared_ptr<const engine::ResidentVolume> volume;
  SceneSettings settings;
  uint64_t config_version = 0;
  uint64_t generation = 0;
  int64_t step = 0;
  std::array<double, 3> origin{};
  std::optional<engine::Pose> last_pose;
  // Whose engine turns the work on it takes (EngineTurns' rotation): an
  // explicit query's client, or the scene's automatic search (SearchTurnKey).
  std::string turn_key;
};

// The turn key of a scene's automatic search: no client's name starts so.
inline std::string SearchTurnKey(const std::string& scene) { return std::string("\x01search ") + scene; }

class SceneCore::Impl {
 public:
  Impl(std::unique_ptr<engine::Engine> e, CoreOptions o) : engine(std::move(e)), options(std::move(o)) {}

  engine::StatusOr<std::shared_ptr<Scene>> Find(const std::string& name) const;
  static engine::StatusOr<Snap> Take(const Scene& s);
  static SceneView ViewOf(const Scene& s);  // s.mu held
  engine::CameraTerms CameraOf(const Snap& snap, const engine::CameraOptions& cam, engine::Pose p) const;

  // A batch evaluator over the scene's cache and the engine's turns, for
  // the scene's worker, under `view` (the scene's, or a scan's at its own
  // image size). *engine_ms accumulates engine time. The cache is keyed by
  // image size only: a `view` that differs from the scene's in anything else
  // (the setting reference's ray step) passes use_cache = false.
  engine::BatchEvaluator Evaluator(Scene& s, const Snap& snap, const engine::ViewConfig& view,
                                   const engine::EvalControl& control, CoreOptions::Call kind, double* engine_ms,
                                   int* cached, bool use_cache = true);
  // The scan's evaluator when the options scan at another image size (else null).
  engine::BatchEvaluator ScanEvaluator(Scene& s, const Snap& snap, const engine::OptimiserOptions& opt,
                                       const engine::EvalControl& control, double* engine_ms, int* cached);

  // Queues an explicit query on the scene's strand.
  template <class R>
  void Submit(const std::string& name, const char* what, QueryControl control, Done<R> done,
              std::function<engine::StatusOr<R>(Scene&, const Snap&, const engine::EvalControl&)> work);

  // upload: null for a volume uploaded here (Land), else LandResident's.
  void DoLand(const std::shared_ptr<Scene>& s, engine::Volume volume, TimestepMeta meta, const Done<LandReply>& done,
              const SceneCore::ResidentUpload* upload = nullptr);
  // The automatic search of timestep `generation`, on the scene's strand.
  void AutoSearch(const std::shared_ptr<Scene>& s, uint64_t generation);
  // Queues AutoSearch on the scene's strand, as background work.
  void PostSearch(const std::shared_ptr<Scene>& s, uint64_t generation);
  // The steering pose kept without a search (min_change): measured at the new timestep.
  void KeepPose(const std::shared_ptr<Scene>& s, uint64_t generation, std::string reason);
  // Adds r to the history; when `steer` the scene's steering pose becomes
  // r.pose (if the timestep is still current); notify: to the watchers.
  void Record(Scene& s, const Snap& snap, StepResult r, bool steer, bool notify);
  // r to the scene's observers only (SteeringSink::watcher() false): the
  // poses that Record keeps from the watchers (explicit BestView's).
  void NotifyObservers(Scene& s, const StepResult& r);
  // s.mu held; drops closed sinks; the watchers left (observers not counted).
  int LiveWatchers(Scene& s);
  size_t TurnViews() const;

  // Durable state (scene_state.cc); each is OK at once without state_dir.
  bool durable() const { return !options.state_dir.empty(); }
  // FAILED_PRECONDITION before LoadState, INVALID_ARGUMENT for a name that
  // cannot be a file name.
  engine::Status CheckDurable(const std::string& name) const;
  // Writes the scene's settings file; `fresh`: a new scene, whose stale
  // timestep file (if any) goes. Caller holds mu (the scene map's lock).
  engine::Status KeepScene(const std::string& name, int64_t created_unix_ms, const SceneSettings& settings,
                           bool fresh);
  // UpdateScene's: the new settings kept, unless the scene was deleted.
  engine::Status KeepSettings(Scene& s, const SceneSettings& settings);
  // The timestep written (not yet visible) to its temporary file ...
  engine::Status StageTimestep(const Scene& s, const TimestepMeta& meta, int64_t received_unix_ms,
                               const engine::Volume& v) const;
  // ... then made the scene's (NOT_FOUND, and dropped, if it was deleted
  // meanwhile), or dropped.
  engine::Status CommitTimestep(Scene& s);
  void DropTimestep(const Scene& s) const;
  // The scene's files removed (DeleteScene, after s.deleted was set).
  engine::Status ForgetScene(const std::string& name);

  const std::unique_ptr<engine::Engine> engine;
  const CoreOptions options;
  detail::EngineTurns turns;
  detail::Strand lander;  // landings, in arrival order

  mutable std::mutex mu;  // guards scenes and retired
  std::map<std::string, std::shared_ptr<Scene>> scenes;
  std::vector<std::shared_ptr<Scene>> retired;  // deleted, strands still to join

  std::optional<detail::StateDir> store;  // with state_dir, from LoadState

  // Admission of an explicit query (docs/design.md "Scheduling"): counted
  // against its client and the total, or RESOURCE_EXHAUSTED naming the
  // limit (--max-client-queries: the client's own; --max-concurrent-queries:
  // the total, which never refuses a client with nothing waiting or running).
  engine::Status AdmitQuery(const std::string& client, const char* what);
  void ReleaseQuery(const std::string& client);

  std::atomic<bool> draining{false};
  std::atomic<int> queued{0};  // explicit queries admitted, waiting or running
  std::mutex admit_mu;         // guards client_queries, and queued's changes
  std::map<std::string, int> client_queries;  // the clients with queries admitted
  struct {
    std::atomic<uint64_t> queries{0}, queries_failed{0}, queries_rejected{0}, evaluations{0}, cached_views{0};
    std::atomic<uint64_t> auto_searches{0}, skipped_searches{0};
  } counters;
};

// CANCELLED becomes DEADLINE_EXCEEDED when the deadline was the reason.
engine::Status Explain(const QueryControl& control, engine::Status s);
engine::EvalControl ToEvalControl(const QueryControl& control);
int64_t UnixMs();
void ReleaseFreedMemory();  // malloc_trim where glibc has it
double MsSince(std::chrono::steady_clock::time_point t0);

template <class R>
void SceneCore::Impl::Submit(const std::string& name, const char* what, QueryControl control, Done<R> done,
                             std::function<engine::StatusOr<R>(Scene&, const Snap&, const engine::EvalControl&)> work) {
  ++counters.queries;
  auto found = Find(name);
  if (!found.ok()) {
    ++counters.queries_failed;
    return done(found.status());
  }
  std::shared_ptr<Scene> s = std::move(found).value();
  if (draining) return done(engine::Unavailable("server is draining"));
  if (auto snap = Take(*s); !snap.ok()) {
    ++counters.queries_failed;
    return done(snap.status());
  }
  if (engine::Status admitted = AdmitQuery(control.client, what); !admitted.ok()) {
    ++counters.queries_rejected;
    return done(std::move(admitted));
  }
  auto task = [this, s, what, control, done, work = std::move(work)] {
    auto run = [&]() -> engine::StatusOr<R> {
      if (control.cancelled && control.cancelled()) {
        return engine::Cancelled(std::string(what) + " cancelled while queued");
      }
      if (std::chrono::system_clock::now() > control.deadline) {
        return engine::DeadlineExceeded(std::string(what) + ": deadline exceeded while queued");
      }
      VOPT_ASSIGN_OR_RETURN(Snap snap, Take(*s));
      snap.turn_key = control.client;
      engine::StatusOr<R> r = work(*s, snap, ToEvalControl(control));
      if (!r.ok()) return Explain(control, r.status());
      return r;
    };
    engine::StatusOr<R> r = run();  // its snapshot of the timestep is gone
    bool deleted;
    {
      std::lock_guard<std::mutex> lock(s->mu);
      deleted = s->deleted;
    }
    if (deleted) ReleaseFreedMemory();  // perhaps the last holder of the scene's timestep
    if (!r.ok()) ++counters.queries_failed;
    ReleaseQuery(control.client);
    done(std::move(r));
  };
  if (!s->strand.Post(std::move(task))) {
    ReleaseQuery(control.client);
    done(engine::Unavailable("server is stopping"));
  }
}

}  // namespace vopt::core
