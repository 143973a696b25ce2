#include "vopt/core/scene_core.h"

#include <algorithm>
#include <future>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <thread>

#include "detail/scene_core_impl.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/presets.h"

namespace vopt::core {

using engine::Status;
using engine::StatusOr;
using Clock = std::chrono::steady_clock;

// ------------------------------------------------------------ helpers

int64_t UnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

engine::EvalControl ToEvalControl(const QueryControl& control) {
  engine::EvalControl c;
  c.cancelled = [control] {
    return (control.cancelled && control.cancelled()) || std::chrono::system_clock::now() > control.deadline;
  };
  return c;
}

Status Explain(const QueryControl& control, Status s) {
  if (s.code() == engine::StatusCode::kCancelled && std::chrono::system_clock::now() > control.deadline) {
    return engine::DeadlineExceeded("deadline exceeded: " + s.message());
  }
  return s;
}

Status CheckStepOrder(const std::string& scene, const int64_t* latest, int64_t step, bool replace) {
  if (latest == nullptr || step >= *latest || replace) return Status::Ok();
  return engine::FailedPrecondition("step " + std::to_string(step) + " of scene '" + scene +
                                    "' refused: lower than its latest step " + std::to_string(*latest) +
                                    " (steps never go backwards; push with replace to replace it, e.g. a rerun)");
}

StatusOr<std::shared_ptr<Scene>> SceneCore::Impl::Find(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mu);
  auto it = scenes.find(name);
  if (it == scenes.end()) return engine::NotFound("scene '" + name + "' not found");
  return it->second;
}

Status SceneCore::Impl::AdmitQuery(const std::string& client, const char* what) {
  std::lock_guard<std::mutex> lock(admit_mu);
  auto it = client_queries.find(client);
  const int mine = it == client_queries.end() ? 0 : it->second;
  const std::string who = client.empty() ? "the client" : "client " + engine::Printable(client);
  if (options.max_client_queries > 0 && mine >= options.max_client_queries) {
    return engine::ResourceExhausted(std::string(what) + " refused: " + who + " already has " + std::to_string(mine) +
                                     " queries waiting or running (--max-client-queries " +
                                     std::to_string(options.max_client_queries) + ")");
  }
  // The total refuses only a client that already has a query in: another
  // client's first query always gets in (at most one per client past it).
  if (mine > 0 && queued.load() >= options.max_queued_queries) {
    return engine::ResourceExhausted(std::string(what) + " refused: " + std::to_string(queued.load()) +
                                     " queries already waiting or running (--max-concurrent-queries " +
                                     std::to_string(options.max_queued_queries) + "), " + std::to_string(mine) +
                                     " of them from " + who);
  }
  ++queued;
  ++client_queries[client];
  return Status::Ok();
}

void SceneCore::Impl::ReleaseQuery(const std::string& client) {
  std::lock_guard<std::mutex> lock(admit_mu);
  --queued;
  auto it = client_queries.find(client);
  if (it != client_queries.end() && --it->second <= 0) client_queries.erase(it);
}

StatusOr<Snap> SceneCore::Impl::Take(const Scene& s) {
  std::lock_guard<std::mutex> lock(s.mu);
  if (s.deleted) return engine::NotFound("scene '" + s.name + "' was deleted");
  if (!s.volume) return engine::FailedPrecondition("scene '" + s.name + "' has no timestep yet: push one first");
  Snap snap;
  snap.volume = s.volume;
  snap.settings = s.settings;
  // The scene's metric is its search's (docs/spec.md §5 "Other metrics"):
  // every evaluation of the snapshot measures it, unless a query says another.
  snap.settings.view = engine::WithMetric(snap.settings.view, snap.settings.optimiser);
  snap.config_version = s.config_version;
  snap.generation = s.generation;
  snap.step = s.info.meta.step;
  snap.origin = s.info.origin;
  snap.last_pose = s.last_pose;
  return snap;
}

SceneView SceneCore::Impl::ViewOf(const Scene& s) {
  SceneView v;
  v.name = s.name;
  v.created_unix_ms = s.created_unix_ms;
  v.settings = s.settings;
  v.has_timestep = s.volume != nullptr;
  v.current = s.info;
  v.history.assign(s.history.begin(), s.history.end());
  for (const auto& w : s.watchers) v.watchers += w->watcher() && !w->closed() ? 1 : 0;
  return v;
}

engine::CameraTerms SceneCore::Impl::CameraOf(const Snap& snap, const engine::CameraOptions& cam,
                                              engine::Pose p) const {
  return engine::ComputeCameraTerms(cam, *snap.volume, snap.origin, p);
}

void ReleaseFreedMemory() {
#if defined(__GLIBC__)
  malloc_trim(0);  // freed timesteps (kept in the heap by the server's mallopt) back to the system
#endif
}

int SceneCore::Impl::LiveWatchers(Scene& s) {
  auto& w = s.watchers;
  w.erase(std::remove_if(w.begin(), w.end(), [](const auto& x) { return x->closed(); }), w.end());
  return static_cast<int>(std::count_if(w.begin(), w.end(), [](const auto& x) { return x->watcher(); }));
}

void SceneCore::Impl::NotifyObservers(Scene& s, const StepResult& r) {
  std::vector<std::shared_ptr<SteeringSink>> observers;
  {
    std::lock_guard<std::mutex> lock(s.mu);
    if (s.deleted) return;
    for (const auto& w : s.watchers) {
      if (!w->watcher() && !w->closed()) observers.push_back(w);
    }
  }
  for (auto& o : observers) o->OnPose(s.name, r);
}

// ------------------------------------------------------------ lifecycle

SceneCore::SceneCore(std::unique_ptr<engine::Engine> engine, CoreOptions options)
    : impl_(std::make_unique<Impl>(std::move(engine), std::move(options))) {}

SceneCore::~SceneCore() { Stop(); }

void SceneCore::Stop() {
  BeginDrain();
  impl_->lander.Stop();
  std::vector<std::shared_ptr<Scene>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    for (auto& [k, s] : impl_->scenes) all.push_back(s);
    for (auto& s : impl_->retired) all.push_back(s);
  }
  for (auto& s : all) s->strand.Stop();
}

std::string SceneCore::engine_description() const { return impl_->engine->description(); }

engine::EngineKind SceneCore::engine_kind() const { return impl_->engine->kind(); }

engine::OptimiserOptions SceneCore::DefaultSearch() const { return engine::DefaultSearch(impl_->engine->kind()); }
double SceneCore::DefaultAutoBudgetMs() const { return engine::DefaultAutoBudgetMs(impl_->engine->kind()); }
engine::MemoryInfo SceneCore::Memory() const { return impl_->engine->Memory(); }

void SceneCore::BeginDrain() {
  impl_->draining = true;
  std::vector<std::shared_ptr<Scene>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    for (auto& [k, s] : impl_->scenes) all.push_back(s);
  }
  for (auto& s : all) {
    std::vector<std::shared_ptr<SteeringSink>> w;
    {
      std::lock_guard<std::mutex> lock(s->mu);
      w.swap(s->watchers);
    }
    for (auto& sink : w) sink->OnEnd(engine::Unavailable("server is draining"));
  }
}

bool SceneCore::WaitIdle(std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  for (;;) {
    bool idle = impl_->lander.idle() && impl_->queued.load() == 0;
    if (idle) {
      std::lock_guard<std::mutex> lock(impl_->mu);
      for (auto& [k, s] : impl_->scenes) idle = idle && s->strand.idle();
    }
    if (idle) return true;
    if (Clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

// ------------------------------------------------------------ scenes

StatusOr<SceneView> SceneCore::CreateScene(const std::string& name, SceneSettings settings) {
  VOPT_RETURN_IF_ERROR(ValidateSceneSettings(settings));
  VOPT_RETURN_IF_ERROR(impl_->CheckDurable(name));
  auto s = std::make_shared<Scene>(name, impl_->options.view_cache_entries);
  s->created_unix_ms = UnixMs();
  s->settings = std::move(settings);
  std::vector<std::shared_ptr<Scene>> finished;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    if (impl_->scenes.count(name)) {
      return Status(engine::StatusCode::kAlreadyExists, "scene '" + name + "' already exists");
    }
    if (static_cast<int>(impl_->scenes.size()) >= impl_->options.max_scenes) {
      return engine::ResourceExhausted("scene '" + name + "' refused: the server already holds " +
                                       std::to_string(impl_->scenes.size()) + " scenes (--max-scenes " +
                                       std::to_string(impl_->options.max_scenes) + ")");
    }
    // Kept before it exists: a crash after this serves it at the next start.
    VOPT_RETURN_IF_ERROR(impl_->KeepScene(name, s->created_unix_ms, s->settings, /*fresh=*/true));
    impl_->scenes[name] = s;
    auto& r = impl_->retired;
    auto idle_end = std::partition(r.begin(), r.end(), [](const auto& x) { return !x->strand.idle(); });
    finished.assign(idle_end, r.end());
    r.erase(idle_end, r.end());
  }
  for (auto& f : finished) f->strand.Stop();  // idle: joins at once
  std::lock_guard<std::mutex> lock(s->mu);
  return Impl::ViewOf(*s);
}

StatusOr<SceneView> SceneCore::GetScene(const std::string& name) const {
  VOPT_ASSIGN_OR_RETURN(auto s, impl_->Find(name));
  std::lock_guard<std::mutex> lock(s->mu);
  return Impl::ViewOf(*s);
}

std::vector<SceneView> SceneCore::ListScenes() const {
  std::vector<std::shared_ptr<Scene>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    for (auto& [k, s] : impl_->scenes) all.push_back(s);
  }
  std::vector<SceneView> out;
  for (auto& s : all) {
    std::lock_guard<std::mutex> lock(s->mu);
    out.push_back(Impl::ViewOf(*s));
  }
  return out;
}

StatusOr<SceneView> SceneCore::UpdateScene(const std::string& name, SceneSettings settings) {
  VOPT_ASSIGN_OR_RETURN(auto s, impl_->Find(name));
  VOPT_RETURN_IF_ERROR(ValidateSceneSettings(settings));
  std::lock_guard<std::mutex> update(s->update_mu);
  VOPT_RETURN_IF_ERROR(impl_->KeepSettings(*s, settings));
  std::lock_guard<std::mutex> lock(s->mu);
  s->settings = std::move(settings);
  ++s->config_version;
  while (static_cast<int>(s->history.size()) > s->settings.history_size) s->history.pop_front();
  return Impl::ViewOf(*s);
}

Status SceneCore::DeleteScene(const std::string& name) {
  std::shared_ptr<Scene> s;
  Status deleted_with_error = Status::Ok();
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    auto it = impl_->scenes.find(name);
    if (it == impl_->scenes.end()) return engine::NotFound("scene '" + name + "' not found");
    s = it->second;
    impl_->scenes.erase(it);
    impl_->retired.push_back(s);
    {
      std::lock_guard<std::mutex> l2(s->mu);
      s->deleted = true;  // before the files go: a landing in flight commits nothing after this
    }
    // Under the map's lock: a CreateScene of the same name comes after.
    // A failure is reported (the scene is gone from memory either way).
    deleted_with_error = impl_->ForgetScene(name).WithContext("scene '" + name + "' deleted, but its files stay");
  }
  std::vector<std::shared_ptr<SteeringSink>> w;
  {
    std::lock_guard<std::mutex> lock(s->mu);
    s->volume.reset();  // freed once the queries holding it finish
    s->spare = std::vector<float>();
    w.swap(s->watchers);
  }
  for (auto& sink : w) sink->OnEnd(Status::Ok());
  ReleaseFreedMemory();
  return deleted_with_error;
}

std::vector<float> SceneCore::TakeSpare(const std::string& name) {
  auto s = impl_->Find(name);
  if (!s.ok()) return {};
  std::lock_guard<std::mutex> lock((*s)->mu);
  return std::move((*s)->spare);
}

void SceneCore::GiveSpare(const std::string& name, std::vector<float> spare) {
  auto s = impl_->Find(name);
  if (!s.ok()) return;
  std::lock_guard<std::mutex> lock((*s)->mu);
  if (!(*s)->deleted && (*s)->spare.empty()) (*s)->spare = std::move(spare);
}

Status SceneCore::Watch(const std::string& name, std::shared_ptr<SteeringSink> sink, bool send_latest) {
  if (impl_->draining) return engine::Unavailable("server is draining");
  VOPT_ASSIGN_OR_RETURN(auto s, impl_->Find(name));
  std::optional<StepResult> latest;
  uint64_t search = 0;  // the timestep this watcher's arrival searches, if any
  {
    std::lock_guard<std::mutex> lock(s->mu);
    if (s->deleted) return engine::NotFound("scene '" + name + "' was deleted");
    if (send_latest && !s->history.empty()) latest = s->history.back();
    // The first watcher of a scene searched only while watched, whose
    // current timestep landed unwatched and has no steering pose yet (an
    // explicit BestView's counts), starts that timestep's search.
    const bool first = sink->watcher() && impl_->LiveWatchers(*s) == 0;
    const bool posed = s->published_generation >= s->generation ||
                       (s->last_pose && s->last_pose_generation == s->generation &&
                        s->last_pose_config == s->config_version);
    if (first && s->volume && s->settings.auto_search == core::AutoSearch::kWhenWatched && !posed) {
      search = s->generation;
    }
    s->watchers.push_back(sink);
  }
  if (latest) sink->OnPose(name, *latest);
  if (search) impl_->PostSearch(s, search);
  return Status::Ok();
}

SceneCore::Counters SceneCore::counters() const {
  Counters c;
  const auto& k = impl_->counters;
  c.queries = k.queries;
  c.queries_failed = k.queries_failed;
  c.queries_rejected = k.queries_rejected;
  c.evaluations = k.evaluations;
  c.cached_views = k.cached_views;
  c.auto_searches = k.auto_searches;
  c.skipped_searches = k.skipped_searches;
  c.queued = impl_->queued;
  std::lock_guard<std::mutex> lock(impl_->mu);
  c.scenes = static_cast<int>(impl_->scenes.size());
  for (auto& [n, s] : impl_->scenes) {
    std::lock_guard<std::mutex> l2(s->mu);
    if (s->volume) c.resident_bytes += s->volume->device_bytes;
    c.spare_bytes += s->spare.size() * sizeof(float);
    for (auto& w : s->watchers) c.watchers += w->watcher() && !w->closed() ? 1 : 0;
  }
  return c;
}

// ------------------------------------------------------------ blocking forms

namespace {
template <class R, class F>
StatusOr<R> Wait(F&& start) {
  std::promise<StatusOr<R>> p;
  auto f = p.get_future();
  start([&p](StatusOr<R> r) { p.set_value(std::move(r)); });
  return f.get();
}
}  // namespace

StatusOr<LandReply> LandNow(SceneCore& core, const std::string& name, engine::Volume volume, TimestepMeta meta) {
  return Wait<LandReply>([&](Done<LandReply> d) { core.Land(name, std::move(volume), meta, std::move(d)); });
}
StatusOr<EvaluateReply> EvaluateNow(SceneCore& core, const std::string& name, std::vector<engine::Pose> poses,
                                    QueryControl control) {
  return Wait<EvaluateReply>([&](Done<EvaluateReply> d) { core.Evaluate(name, std::move(poses), control, std::move(d)); });
}
StatusOr<BestViewReply> BestViewNow(SceneCore& core, const std::string& name, BestViewQuery query,
                                    QueryControl control) {
  return Wait<BestViewReply>([&](Done<BestViewReply> d) { core.BestView(name, std::move(query), control, std::move(d)); });
}
StatusOr<MapReply> MapNow(SceneCore& core, const std::string& name, std::vector<engine::Pose> poses,
                          std::function<void(size_t, size_t)> progress, QueryControl control) {
  return Wait<MapReply>(
      [&](Done<MapReply> d) { core.Map(name, std::move(poses), std::move(progress), control, std::move(d)); });
}
StatusOr<RenderReply> RenderNow(SceneCore& core, const std::string& name, RenderQuery query, QueryControl control) {
  return Wait<RenderReply>([&](Done<RenderReply> d) { core.Render(name, query, control, std::move(d)); });
}

}  // namespace vopt::core
