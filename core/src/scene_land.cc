// Landing a timestep, and what follows it: the automatic search (or the
// reason it is skipped), and the record of each step's steering pose.
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "detail/scene_core_impl.h"
#include "vopt/core/scene_core.h"

namespace vopt::core {

using engine::Status;
using engine::StatusOr;
using Clock = std::chrono::steady_clock;

namespace {

bool SameData(const TimestepInfo& a, const TimestepMeta& m, const engine::Volume& v) {
  return a.meta.crc32c && m.crc32c && *a.meta.crc32c == *m.crc32c && a.meta.dtype == m.dtype &&
         a.meta.bytes == m.bytes && a.nx == v.nx && a.ny == v.ny && a.nz == v.nz && a.sx == v.sx && a.sy == v.sy &&
         a.sz == v.sz && a.origin[0] == v.ox && a.origin[1] == v.oy && a.origin[2] == v.oz;
}

std::pair<double, double> FiniteRange(const engine::Volume& v) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (float x : v.data) {
    if (!std::isfinite(x)) continue;
    lo = std::min<double>(lo, x);
    hi = std::max<double>(hi, x);
  }
  return {lo, hi};
}

Status DeletedDuringPush(const Scene& s) {
  return engine::NotFound("scene '" + s.name + "' was deleted during the push");
}

// What a landing reads of the scene before it starts.
struct Landing {
  engine::NanPolicy nan;
  SteeringOptions steering;
  bool identical = false;  // same data and config as the current timestep: kept, no upload or search
};

StatusOr<Landing> BeginLanding(const Scene& s, const TimestepMeta& meta, const engine::Volume& volume,
                               const SceneCore::ResidentUpload* upload) {
  std::lock_guard<std::mutex> lock(s.mu);
  if (s.deleted) return DeletedDuringPush(s);
  VOPT_RETURN_IF_ERROR(CheckStepOrder(s.name, s.volume ? &s.info.meta.step : nullptr, meta.step, meta.replace));
  Landing l;
  l.nan = s.settings.view.metric.nan_policy;
  l.steering = s.settings.steering;
  // Same bytes, geometry and config as the current timestep, whose
  // steering pose is known: keep it, without an upload or a search.
  l.identical = upload == nullptr && s.volume && SameData(s.info, meta, volume) && s.last_pose &&
                s.last_pose_generation == s.generation && s.last_pose_config == s.config_version &&
                !s.history.empty();
  return l;
}

// An identical push: the current timestep takes the new step number and
// its result is recorded again for it (none if the scene was deleted).
std::optional<StepResult> KeepIdentical(Scene& s, const TimestepMeta& meta, int64_t received_unix_ms) {
  std::lock_guard<std::mutex> lock(s.mu);
  // Landings are one at a time (the lander): the current timestep is still the identical one.
  if (s.deleted || s.history.empty()) return std::nullopt;
  const int64_t previous = s.info.meta.step;
  s.info.meta.step = meta.step;
  s.info.received_unix_ms = received_unix_ms;
  StepResult r = s.history.back();
  r.step = meta.step;
  r.evaluations = 0;
  r.elapsed_ms = 0;
  r.unix_ms = s.info.received_unix_ms;
  r.move = SteeringMove{};
  r.move.warm = true;
  r.move.previous = r.pose;
  r.move.searched = false;
  r.move.reason = "identical to step " + std::to_string(previous) + " (CRC-32C, dims and config): pose kept";
  r.path_cameras.clear();
  return r;
}

StatusOr<LandReply> LandIdentical(SceneCore::Impl& impl, Scene& s, const TimestepMeta& meta,
                                  int64_t received_unix_ms, Clock::time_point t0) {
  VOPT_RETURN_IF_ERROR(impl.CommitTimestep(s));
  const std::optional<StepResult> kept = KeepIdentical(s, meta, received_unix_ms);
  if (!kept) return DeletedDuringPush(s);
  ++impl.counters.skipped_searches;
  Snap snap;
  {
    std::lock_guard<std::mutex> lock(s.mu);
    snap.step = s.info.meta.step;
    snap.generation = s.generation;
  }
  impl.Record(s, snap, *kept, /*steer=*/false, /*notify=*/true);
  LandReply reply;
  {
    std::lock_guard<std::mutex> lock(s.mu);
    reply.info = s.info;
  }
  reply.identical = true;
  reply.land_ms = MsSince(t0);
  return reply;
}

// The min_change trigger's histograms: *own over this timestep's range (for
// the next), and the change from the previous timestep, over its range (1
// without the trigger or a previous histogram).
double ChangeOf(const Scene& s, const SteeringOptions& steering, const SceneCore::ResidentUpload* upload,
                const engine::Volume& volume, detail::ValueHistogram* own) {
  double change = 1.0;
  if (steering.min_change > 0 && upload == nullptr) {
    const auto [lo, hi] = FiniteRange(volume);
    *own = detail::HistogramOf(volume, lo, hi);
    std::lock_guard<std::mutex> lock(s.mu);
    if (!s.histogram.p.empty()) {
      change = detail::TotalVariation(s.histogram, detail::HistogramOf(volume, s.histogram.lo, s.histogram.hi));
    }
  }
  return change;
}

// --max-resident-bytes: the other scenes' timesteps, and this one's in
// place of the scene's current. A refused step is dropped.
Status CheckResidentBudget(SceneCore::Impl& impl, const std::shared_ptr<Scene>& s, const TimestepMeta& meta,
                           const engine::Volume& volume) {
  if (impl.options.max_resident_bytes == 0) return Status::Ok();
  uint64_t others = 0;
  {
    std::lock_guard<std::mutex> lock(impl.mu);
    for (const auto& [n, x] : impl.scenes) {
      if (x == s) continue;
      std::lock_guard<std::mutex> l2(x->mu);
      if (x->volume) others += x->volume->device_bytes;
    }
  }
  const uint64_t needed = static_cast<uint64_t>(volume.voxel_count()) * sizeof(float);
  if (others + needed <= impl.options.max_resident_bytes) return Status::Ok();
  impl.DropTimestep(*s);
  return engine::ResourceExhausted(
      "step " + std::to_string(meta.step) + " of scene '" + s->name + "' refused: its " + std::to_string(needed) +
      " bytes with the other scenes' " + std::to_string(others) + " would pass --max-resident-bytes " +
      std::to_string(impl.options.max_resident_bytes) + " (the scene keeps its current timestep)");
}

// `buffer` becomes the next push's staging buffer, unless the scene has one.
void KeepSpare(Scene& s, std::vector<float>& buffer) {
  if (buffer.empty()) return;
  std::lock_guard<std::mutex> lock(s.mu);
  if (!s.deleted && s.spare.empty()) s.spare = std::move(buffer);
}

// The timestep made resident (an engine turn), or dropped when that fails.
StatusOr<std::shared_ptr<const engine::ResidentVolume>> UploadTimestep(SceneCore::Impl& impl, Scene& s,
                                                                      const TimestepMeta& meta,
                                                                      engine::Volume& volume, engine::NanPolicy nan,
                                                                      const SceneCore::ResidentUpload* upload) {
  StatusOr<std::shared_ptr<const engine::ResidentVolume>> resident = engine::Internal("not uploaded");
  {
    auto turn = impl.turns.Take(/*priority=*/true);
    const auto u0 = Clock::now();
    // The CPU engine takes the buffer as its resident copy; the CUDA engine
    // copies it to the device and leaves it for the next push's spare.
    resident = upload ? (*upload)(nan) : impl.engine->UploadOwned(std::move(volume), nan);
    if (impl.options.on_engine_call) impl.options.on_engine_call(CoreOptions::kUpload, MsSince(u0), 0);
  }
  if (!resident.ok()) {
    impl.DropTimestep(s);
    return resident.status().WithContext("step " + std::to_string(meta.step));
  }
  KeepSpare(s, volume.data);  // an engine that copied (CUDA) left it
  return resident;
}

TimestepInfo GeometryOf(const TimestepMeta& meta, const engine::Volume& volume) {
  TimestepInfo info;
  info.meta = meta;
  info.nx = volume.nx;
  info.ny = volume.ny;
  info.nz = volume.nz;
  info.sx = volume.sx;
  info.sy = volume.sy;
  info.sz = volume.sz;
  info.origin = {volume.ox, volume.oy, volume.oz};
  return info;
}

void AddResidentTerms(const engine::ResidentVolume& r, int64_t received_unix_ms, TimestepInfo* info) {
  info->value_min = r.value_min;
  info->value_max = r.value_max;
  info->nan_nodes = r.nan_nodes;
  info->device_bytes = r.device_bytes;
  info->received_unix_ms = received_unix_ms;
}

// What follows a swap: the automatic search, or the pose kept (min_change).
struct AfterSwap {
  uint64_t generation = 0;
  bool search = false, keep = false;
  std::string keep_reason;
  std::shared_ptr<const engine::ResidentVolume> old;  // the replaced timestep, released outside the lock
};

// The atomic swap: the new timestep (`resident`, moved from) becomes the scene's.
StatusOr<AfterSwap> Swap(SceneCore::Impl& impl, Scene& s, const TimestepInfo& info,
                         std::shared_ptr<const engine::ResidentVolume>& resident, const SteeringOptions& steering,
                         const detail::ValueHistogram& own, double change) {
  AfterSwap a;
  std::lock_guard<std::mutex> lock(s.mu);
  if (s.deleted) return DeletedDuringPush(s);
  a.old = std::move(s.volume);
  s.volume = std::move(resident);
  s.info = info;
  a.generation = ++s.generation;
  if (steering.min_change > 0) s.histogram = own;
  const core::AutoSearch mode = s.settings.auto_search;
  a.search = mode == core::AutoSearch::kAlways ||
             (mode == core::AutoSearch::kWhenWatched && impl.LiveWatchers(s) > 0);
  if (a.search && s.last_pose && change < steering.min_change) {
    char b[160];
    std::snprintf(b, sizeof b, "unchanged: value histograms %.4f apart (total variation) < min_change %.4f: pose kept",
                  change, steering.min_change);
    a.keep_reason = b;
    a.keep = true;
    a.search = false;
  }
  return a;
}

// The replaced timestep's storage, if no query still holds it, becomes the
// next push's staging buffer (no page faults on a steady stream).
void Reclaim(SceneCore::Impl& impl, Scene& s, std::shared_ptr<const engine::ResidentVolume> old) {
  std::vector<float> reclaimed;
  {
    auto turn = impl.turns.Take(true);
    reclaimed = impl.engine->ReclaimStorage(std::move(old));
  }
  KeepSpare(s, reclaimed);
}

// The swap's follow-up on the scene's strand.
void PostAfterSwap(SceneCore::Impl& impl, const std::shared_ptr<Scene>& s, const AfterSwap& a) {
  SceneCore::Impl* const core = &impl;
  const uint64_t generation = a.generation;
  if (a.search) impl.PostSearch(s, generation);
  if (a.keep) {
    ++impl.counters.skipped_searches;
    const std::string keep_reason = a.keep_reason;
    s->strand.Post([core, s, generation, keep_reason] { core->KeepPose(s, generation, keep_reason); }, true);
  }
}

}  // namespace

void SceneCore::Land(const std::string& name, engine::Volume volume, TimestepMeta meta, Done<LandReply> done) {
  if (impl_->draining) return done(engine::Unavailable("server is draining"));
  if (impl_->durable() && !impl_->store) return done(impl_->CheckDurable(name));
  auto s = impl_->Find(name);
  if (!s.ok()) return done(s.status());
  auto v = std::make_shared<engine::Volume>(std::move(volume));
  const bool queued = impl_->lander.Post([impl = impl_.get(), s = *s, v, meta, done] {
    impl->DoLand(s, std::move(*v), meta, done);
  });
  if (!queued) done(engine::Unavailable("server is stopping"));
}

void SceneCore::LandResident(const std::string& name, engine::Volume geometry, ResidentUpload upload,
                             TimestepMeta meta, Done<LandReply> done) {
  if (impl_->draining) return done(engine::Unavailable("server is draining"));
  if (impl_->durable()) {
    return done(engine::FailedPrecondition("a timestep made resident elsewhere cannot be kept in the state directory"));
  }
  auto s = impl_->Find(name);
  if (!s.ok()) return done(s.status());
  geometry.data.clear();
  auto v = std::make_shared<engine::Volume>(std::move(geometry));
  const bool queued = impl_->lander.Post([impl = impl_.get(), s = *s, v, upload = std::move(upload), meta, done] {
    impl->DoLand(s, std::move(*v), meta, done, &upload);
  });
  if (!queued) done(engine::Unavailable("server is stopping"));
}

void SceneCore::Impl::DoLand(const std::shared_ptr<Scene>& s, engine::Volume volume, TimestepMeta meta,
                             const Done<LandReply>& done, const SceneCore::ResidentUpload* upload) {
  const auto t0 = Clock::now();
  const StatusOr<Landing> landing = BeginLanding(*s, meta, volume, upload);
  if (!landing.ok()) return done(landing.status());
  const int64_t received_unix_ms = UnixMs();
  // Durable: on disk (not yet visible) before anything changes; visible
  // (renamed) before the scene's timestep does.
  if (Status st = StageTimestep(*s, meta, received_unix_ms, volume); !st.ok()) return done(st);
  if (landing->identical) return done(LandIdentical(*this, *s, meta, received_unix_ms, t0));

  detail::ValueHistogram own;
  const double change = ChangeOf(*s, landing->steering, upload, volume, &own);
  if (Status st = CheckResidentBudget(*this, s, meta, volume); !st.ok()) return done(st);
  TimestepInfo info = GeometryOf(meta, volume);
  auto resident = UploadTimestep(*this, *s, meta, volume, landing->nan, upload);
  if (!resident.ok()) return done(resident.status());
  AddResidentTerms(**resident, received_unix_ms, &info);
  // The commit point: from here a restart serves this timestep.
  if (Status st = CommitTimestep(*s); !st.ok()) return done(st);

  auto swapped = Swap(*this, *s, info, *resident, landing->steering, own, change);
  if (!swapped.ok()) return done(swapped.status());
  Reclaim(*this, *s, std::move(swapped->old));
  PostAfterSwap(*this, s, *swapped);
  LandReply reply;
  reply.info = info;
  reply.land_ms = MsSince(t0);
  done(std::move(reply));
}

void SceneCore::Impl::PostSearch(const std::shared_ptr<Scene>& s, uint64_t generation) {
  std::shared_ptr<void> work = options.begin_work ? options.begin_work(s->name) : nullptr;
  s->strand.Post([this, s, generation, work] { AutoSearch(s, generation); }, /*background=*/true);
}

void SceneCore::Impl::AutoSearch(const std::shared_ptr<Scene>& s, uint64_t generation) {
  {
    std::lock_guard<std::mutex> lock(s->mu);
    if (s->published_generation >= generation) return;  // searched already (a watcher's arrival queued it twice)
  }
  auto snap = Take(*s);
  if (!snap.ok() || snap->generation != generation) return;  // a newer step has its own search
  snap->turn_key = SearchTurnKey(s->name);
  const auto t0 = Clock::now();
  ++counters.auto_searches;
  engine::EvalControl control;
  // Runs to its end on this timestep whatever lands meanwhile (docs/design.md
  // "Scheduling": the next search starts on the latest timestep). Stops for
  // a deletion, a drain, an explicit query of this scene waiting (which runs
  // first; the search is then queued again), or a scene searched only while
  // watched losing its last watcher.
  control.cancelled = [this, s] {
    std::lock_guard<std::mutex> lock(s->mu);
    const bool unwatched = s->settings.auto_search == core::AutoSearch::kWhenWatched && LiveWatchers(*s) == 0;
    return s->deleted || draining.load() || s->strand.waiting() > 0 || unwatched;
  };
  double engine_ms = 0;
  int cached = 0;
  auto evaluate = Evaluator(*s, *snap, snap->settings.view, control, CoreOptions::kBestView, &engine_ms, &cached);
  const engine::CameraOptions& cam = snap->settings.view.camera;
  engine::OptimiserOptions opt = engine::ForImage(snap->settings.optimiser, cam.width, cam.height);
  // The scene's budget, else the automatic search's own (docs/design.md "Scheduling").
  if (opt.pose_budget_ms <= 0) opt.pose_budget_ms = snap->settings.auto_budget_ms;
  auto scan = ScanEvaluator(*s, *snap, opt, control, &engine_ms, &cached);
  auto answer = SteerBestView(evaluate, opt, snap->last_pose, /*steering_pose=*/true,
                              snap->settings.steering,
                              std::nullopt, scan);
  if (!answer.ok()) {
    const bool preempted = answer.status().code() == engine::StatusCode::kCancelled && s->strand.waiting() > 0 &&
                           !draining.load();
    if (preempted) s->strand.Post([this, s, generation] { AutoSearch(s, generation); }, /*background=*/true);
    return;
  }
  StepResult r;
  r.step = snap->step;
  r.pose = answer->pose;
  r.mi_bits = answer->chosen.mi.mi_bits;
  r.evaluations = answer->evaluations;
  r.converged = answer->global.search.converged;
  r.noise_bits = answer->global.search.noise_bits;
  r.margin_bits = answer->global.search.margin_bits;
  r.budget_limited = answer->budget_limited;
  r.elapsed_ms = MsSince(t0);
  r.unix_ms = UnixMs();
  r.camera = CameraOf(*snap, snap->settings.view.camera, r.pose);
  r.move = answer->move;
  for (const auto& p : r.move.path) r.path_cameras.push_back(CameraOf(*snap, snap->settings.view.camera, p));
  Record(*s, *snap, std::move(r), /*steer=*/true, /*notify=*/true);
}

void SceneCore::Impl::KeepPose(const std::shared_ptr<Scene>& s, uint64_t generation, std::string reason) {
  auto snap = Take(*s);
  if (!snap.ok() || snap->generation != generation || !snap->last_pose) return;
  snap->turn_key = SearchTurnKey(s->name);
  const auto t0 = Clock::now();
  engine::EvalControl control;
  control.cancelled = [this, s] { return draining.load(); };
  double engine_ms = 0;
  int cached = 0;
  auto evaluate = Evaluator(*s, *snap, snap->settings.view, control, CoreOptions::kBestView, &engine_ms, &cached);
  const engine::Pose pose = *snap->last_pose;
  auto views = evaluate(std::span<const engine::Pose>(&pose, 1));
  if (!views.ok() || views->empty()) return;
  StepResult r;
  r.step = snap->step;
  r.pose = (*views)[0].pose;
  r.mi_bits = (*views)[0].mi.mi_bits;
  r.evaluations = 1;
  r.converged = true;
  // No search, no noise probes: noise_bits 0, margin_bits unset (StepResult).
  r.elapsed_ms = MsSince(t0);
  r.unix_ms = UnixMs();
  r.camera = CameraOf(*snap, snap->settings.view.camera, r.pose);
  r.move.warm = true;
  r.move.previous = pose;
  r.move.searched = false;
  r.move.reason = std::move(reason);
  Record(*s, *snap, std::move(r), /*steer=*/true, /*notify=*/true);
}

void SceneCore::Impl::Record(Scene& s, const Snap& snap, StepResult r, bool steer, bool notify) {
  std::vector<std::shared_ptr<SteeringSink>> sinks;
  {
    std::lock_guard<std::mutex> lock(s.mu);
    if (s.deleted) return;
    // The newest pose so far (a search on an older timestep that ended
    // after a newer push is still the latest answer), under the config in use.
    if (steer && snap.generation >= s.last_pose_generation && snap.config_version == s.config_version) {
      s.last_pose = r.pose;
      s.last_pose_generation = snap.generation;
      s.last_pose_config = snap.config_version;
    }
    auto& h = s.history;
    auto it = std::find_if(h.begin(), h.end(), [&](const StepResult& x) { return x.step == r.step; });
    if (it != h.end()) {
      *it = r;
    } else {
      h.push_back(r);
      while (static_cast<int>(h.size()) > s.settings.history_size) h.pop_front();
    }
    if (notify) {
      LiveWatchers(s);
      sinks = s.watchers;
      s.published_generation = std::max(s.published_generation, snap.generation);
    }
  }
  for (auto& w : sinks) w->OnPose(s.name, r);
}

}  // namespace vopt::core
