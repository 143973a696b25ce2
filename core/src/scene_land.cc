// Landing a timestep, and what follows it: the automatic search (or the
// reason it is skipped), and the record of each step's steering pose.
#include <cmath>
#include <cstdio>
#include <limits>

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
  engine::NanPolicy nan;
  SteeringOptions steering;
  std::optional<StepResult> kept;  // an identical push's result
  bool identical = false;
  {
    std::lock_guard<std::mutex> lock(s->mu);
    if (s->deleted) return done(engine::NotFound("scene '" + s->name + "' was deleted during the push"));
    nan = s->settings.view.metric.nan_policy;
    steering = s->settings.steering;
    // Same bytes, geometry and config as the current timestep, whose
    // steering pose is known: keep it, without an upload or a search.
    identical = upload == nullptr && s->volume && SameData(s->info, meta, volume) && s->last_pose &&
                s->last_pose_generation == s->generation && s->last_pose_config == s->config_version &&
                !s->history.empty();
  }
  const int64_t received_unix_ms = UnixMs();
  // Durable: on disk (not yet visible) before anything changes; visible
  // (renamed) before the scene's timestep does.
  if (Status st = StageTimestep(*s, meta, received_unix_ms, volume); !st.ok()) return done(st);
  if (identical) {
    if (Status st = CommitTimestep(*s); !st.ok()) return done(st);
    std::lock_guard<std::mutex> lock(s->mu);
    // Landings are one at a time (the lander): the current timestep is still the identical one.
    if (!s->deleted && !s->history.empty()) {
      const int64_t previous = s->info.meta.step;
      s->info.meta.step = meta.step;
      s->info.received_unix_ms = received_unix_ms;
      StepResult r = s->history.back();
      r.step = meta.step;
      r.evaluations = 0;
      r.elapsed_ms = 0;
      r.unix_ms = s->info.received_unix_ms;
      r.move = SteeringMove{};
      r.move.warm = true;
      r.move.previous = r.pose;
      r.move.searched = false;
      r.move.reason = "identical to step " + std::to_string(previous) + " (CRC-32C, dims and config): pose kept";
      r.path_cameras.clear();
      kept = r;
    }
  }
  if (identical && !kept) return done(engine::NotFound("scene '" + s->name + "' was deleted during the push"));
  if (kept) {
    ++counters.skipped_searches;
    Snap snap;
    {
      std::lock_guard<std::mutex> lock(s->mu);
      snap.step = s->info.meta.step;
      snap.generation = s->generation;
    }
    Record(*s, snap, *kept, /*steer=*/false, /*notify=*/true);
    LandReply reply;
    {
      std::lock_guard<std::mutex> lock(s->mu);
      reply.info = s->info;
    }
    reply.identical = true;
    reply.land_ms = MsSince(t0);
    return done(std::move(reply));
  }

  // The min_change trigger's histograms, over the previous timestep's range
  // (to compare) and over this one's (for the next).
  detail::ValueHistogram own;
  double change = 1.0;
  if (steering.min_change > 0 && upload == nullptr) {
    const auto [lo, hi] = FiniteRange(volume);
    own = detail::HistogramOf(volume, lo, hi);
    std::lock_guard<std::mutex> lock(s->mu);
    if (!s->histogram.p.empty()) {
      change = detail::TotalVariation(s->histogram, detail::HistogramOf(volume, s->histogram.lo, s->histogram.hi));
    }
  }

  if (options.max_resident_bytes > 0) {
    // The other scenes' timesteps, and this one's in place of the scene's current.
    uint64_t others = 0;
    {
      std::lock_guard<std::mutex> lock(mu);
      for (const auto& [n, x] : scenes) {
        if (x == s) continue;
        std::lock_guard<std::mutex> l2(x->mu);
        if (x->volume) others += x->volume->device_bytes;
      }
    }
    const uint64_t needed = static_cast<uint64_t>(volume.voxel_count()) * sizeof(float);
    if (others + needed > options.max_resident_bytes) {
      DropTimestep(*s);
      return done(engine::ResourceExhausted(
          "step " + std::to_string(meta.step) + " of scene '" + s->name + "' refused: its " + std::to_string(needed) +
          " bytes with the other scenes' " + std::to_string(others) + " would pass --max-resident-bytes " +
          std::to_string(options.max_resident_bytes) + " (the scene keeps its current timestep)"));
    }
  }

  TimestepInfo info;
  info.meta = meta;
  info.nx = volume.nx;
  info.ny = volume.ny;
  info.nz = volume.nz;
  info.sx = volume.sx;
  info.sy = volume.sy;
  info.sz = volume.sz;
  info.origin = {volume.ox, volume.oy, volume.oz};
  StatusOr<std::shared_ptr<const engine::ResidentVolume>> resident = engine::Internal("not uploaded");
  {
    auto turn = turns.Take(/*priority=*/true);
    const auto u0 = Clock::now();
    // The CPU engine takes the buffer as its resident copy; the CUDA engine
    // copies it to the device and leaves it for the next push's spare.
    resident = upload ? (*upload)(nan) : engine->UploadOwned(std::move(volume), nan);
    if (options.on_engine_call) options.on_engine_call(CoreOptions::kUpload, MsSince(u0), 0);
  }
  if (!resident.ok()) {
    DropTimestep(*s);
    return done(resident.status().WithContext("step " + std::to_string(meta.step)));
  }
  if (!volume.data.empty()) {  // an engine that copied (CUDA) left it: the next push's buffer
    std::lock_guard<std::mutex> lock(s->mu);
    if (!s->deleted && s->spare.empty()) s->spare = std::move(volume.data);
  }
  const auto& r = **resident;
  info.value_min = r.value_min;
  info.value_max = r.value_max;
  info.nan_nodes = r.nan_nodes;
  info.device_bytes = r.device_bytes;
  info.received_unix_ms = received_unix_ms;
  // The commit point: from here a restart serves this timestep.
  if (Status st = CommitTimestep(*s); !st.ok()) return done(st);

  uint64_t generation = 0;
  bool search = false, keep = false;
  std::string keep_reason;
  std::shared_ptr<const engine::ResidentVolume> old;  // released outside the lock
  {
    std::lock_guard<std::mutex> lock(s->mu);
    if (s->deleted) return done(engine::NotFound("scene '" + s->name + "' was deleted during the push"));
    old = std::move(s->volume);
    s->volume = std::move(resident).value();  // the atomic swap
    s->info = info;
    generation = ++s->generation;
    if (steering.min_change > 0) s->histogram = own;
    const core::AutoSearch a = s->settings.auto_search;
    search = a == core::AutoSearch::kAlways || (a == core::AutoSearch::kWhenWatched && LiveWatchers(*s) > 0);
    if (search && s->last_pose && change < steering.min_change) {
      char b[160];
      std::snprintf(b, sizeof b, "unchanged: value histograms %.4f apart (total variation) < min_change %.4f: pose kept",
                    change, steering.min_change);
      keep_reason = b;
      keep = true;
      search = false;
    }
  }
  // The replaced timestep's storage, if no query still holds it, becomes the
  // next push's staging buffer (no page faults on a steady stream).
  std::vector<float> reclaimed;
  {
    auto turn = turns.Take(true);
    reclaimed = engine->ReclaimStorage(std::move(old));
  }
  if (!reclaimed.empty()) {
    std::lock_guard<std::mutex> lock(s->mu);
    if (!s->deleted && s->spare.empty()) s->spare = std::move(reclaimed);
  }
  if (search) {
    std::shared_ptr<void> work = options.begin_work ? options.begin_work(s->name) : nullptr;
    s->strand.Post([this, s, generation, work] { AutoSearch(s, generation); }, /*background=*/true);
  }
  if (keep) {
    ++counters.skipped_searches;
    s->strand.Post([this, s, generation, keep_reason] { KeepPose(s, generation, keep_reason); }, true);
  }
  LandReply reply;
  reply.info = info;
  reply.land_ms = MsSince(t0);
  done(std::move(reply));
}

void SceneCore::Impl::AutoSearch(const std::shared_ptr<Scene>& s, uint64_t generation) {
  auto snap = Take(*s);
  if (!snap.ok() || snap->generation != generation) return;  // a newer step has its own search
  const auto t0 = Clock::now();
  ++counters.auto_searches;
  engine::EvalControl control;
  // Stops for a newer timestep, a deletion, a drain, or an explicit query
  // of this scene waiting (which runs first; the search then starts over).
  control.cancelled = [this, s, generation] {
    std::lock_guard<std::mutex> lock(s->mu);
    return s->deleted || draining.load() || s->generation != generation || s->strand.waiting() > 0;
  };
  double engine_ms = 0;
  int cached = 0;
  auto evaluate = Evaluator(*s, *snap, snap->settings.view, control, CoreOptions::kBestView, &engine_ms, &cached);
  const engine::CameraOptions& cam = snap->settings.view.camera;
  const engine::OptimiserOptions opt = engine::ForImage(snap->settings.optimiser, cam.width, cam.height);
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
    if (steer && s.generation == snap.generation) {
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
    }
  }
  for (auto& w : sinks) w->OnPose(s.name, r);
}

}  // namespace vopt::core
