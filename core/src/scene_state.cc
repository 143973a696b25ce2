// Durable scenes (CoreOptions::state_dir; docs/service.md "Durable state"):
// what is written when, and the load at start. The files themselves are
// detail/state_dir's, their payloads detail/state_codec's.
#include <algorithm>
#include <cstring>
#include <string_view>

#include "detail/scene_core_impl.h"
#include "detail/state_codec.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/number_text.h"

namespace vopt::core {

using engine::Status;
using engine::StatusOr;
using Clock = std::chrono::steady_clock;

namespace {

constexpr std::string_view kSceneMagic(detail::kSceneMagic, detail::kMagicBytes);
// The scene formats LoadState reads, version 1 first (index + 1: the version).
constexpr std::string_view kSceneMagics[] = {
    {detail::kSceneMagicV1, detail::kMagicBytes}, {detail::kSceneMagicV2, detail::kMagicBytes}, kSceneMagic};
constexpr std::string_view kTimestepMagic(detail::kTimestepMagic, detail::kMagicBytes);
// The timestep formats LoadState reads, version 1 first.
constexpr std::string_view kTimestepMagics[] = {{detail::kTimestepMagicV1, detail::kMagicBytes}, kTimestepMagic};

std::string SceneFile(const std::string& name) { return name + detail::kSceneSuffix; }
std::string TimestepFile(const std::string& name) { return name + detail::kTimestepSuffix; }

bool EndsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A name that is a safe file name as it is (the wire's scene names are).
bool FileSafe(const std::string& name) {
  if (name.empty() || name.size() > 128 || name == "." || name == "..") return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
           c == '-';
  });
}

std::span<const char> Bytes(const std::string& s) { return {s.data(), s.size()}; }

}  // namespace

Status SceneCore::Impl::CheckDurable(const std::string& name) const {
  if (!durable()) return Status::Ok();
  if (!store) return engine::FailedPrecondition("the scene core's state is not loaded yet (LoadState)");
  if (!FileSafe(name)) {
    return engine::InvalidArgument("scene name '" + engine::Printable(name) +
                                   "' invalid: a durable scene's name must be [A-Za-z0-9._-]{1,128}, not . or ..");
  }
  return Status::Ok();
}

Status SceneCore::Impl::KeepScene(const std::string& name, int64_t created_unix_ms, const SceneSettings& settings,
                                  bool fresh) {
  if (!durable()) return Status::Ok();
  const std::string payload = detail::EncodeScene({name, created_unix_ms, settings});
  const std::span<const char> parts[] = {Bytes(payload)};
  std::lock_guard<std::mutex> lock(store->mutex());
  if (fresh) {
    const std::string stale[] = {TimestepFile(name)};  // of a scene of this name that was skipped at load
    VOPT_RETURN_IF_ERROR(store->RemoveLocked(stale));
  }
  VOPT_RETURN_IF_ERROR(store->WriteTemp(SceneFile(name), kSceneMagic, parts));
  return store->CommitLocked(SceneFile(name));
}

Status SceneCore::Impl::KeepSettings(Scene& s, const SceneSettings& settings) {
  if (!durable()) return Status::Ok();
  const std::string payload = detail::EncodeScene({s.name, s.created_unix_ms, settings});
  const std::span<const char> parts[] = {Bytes(payload)};
  std::lock_guard<std::mutex> lock(store->mutex());
  {
    std::lock_guard<std::mutex> l2(s.mu);
    if (s.deleted) return engine::NotFound("scene '" + s.name + "' was deleted");
  }
  VOPT_RETURN_IF_ERROR(store->WriteTemp(SceneFile(s.name), kSceneMagic, parts));
  return store->CommitLocked(SceneFile(s.name));
}

Status SceneCore::Impl::StageTimestep(const Scene& s, const TimestepMeta& meta, int64_t received_unix_ms,
                                      const engine::Volume& v) const {
  if (!durable()) return Status::Ok();
  const std::string head = detail::EncodeTimestepHeader(s.name, meta, received_unix_ms, v);
  const std::span<const char> parts[] = {
      Bytes(head), {reinterpret_cast<const char*>(v.data.data()), v.data.size() * sizeof(float)}};
  return store->WriteTemp(TimestepFile(s.name), kTimestepMagic, parts)
      .WithContext("keeping step " + std::to_string(meta.step) + " of scene '" + s.name + "'");
}

Status SceneCore::Impl::CommitTimestep(Scene& s) {
  if (!durable()) return Status::Ok();
  std::lock_guard<std::mutex> lock(store->mutex());
  bool deleted;
  {
    std::lock_guard<std::mutex> l2(s.mu);
    deleted = s.deleted;
  }
  if (deleted) {
    store->DropTemp(TimestepFile(s.name));
    return engine::NotFound("scene '" + s.name + "' was deleted during the push");
  }
  return store->CommitLocked(TimestepFile(s.name)).WithContext("keeping a step of scene '" + s.name + "'");
}

void SceneCore::Impl::DropTimestep(const Scene& s) const {
  if (durable()) store->DropTemp(TimestepFile(s.name));
}

Status SceneCore::Impl::ForgetScene(const std::string& name) {
  if (!durable()) return Status::Ok();
  // The settings first: a crash between the two leaves an orphan timestep,
  // which LoadState removes; never a scene without its removal.
  const std::string files[] = {SceneFile(name), TimestepFile(name)};
  return store->Remove(files);
}

StatusOr<SceneCore::StateReport> SceneCore::LoadState() {
  StateReport report;
  Impl& im = *impl_;
  if (!im.durable()) return report;
  if (im.store) return engine::FailedPrecondition("LoadState() runs once");
  const auto t0 = Clock::now();
  VOPT_ASSIGN_OR_RETURN(detail::StateDir dir, detail::StateDir::Open(im.options.state_dir));
  auto names = dir.List();
  if (!names.ok()) return engine::InvalidArgument("state directory: " + names.status().message());
  std::vector<std::string> scenes, steps, leftovers;
  for (const auto& f : *names) {
    if (EndsWith(f, ".tmp")) {
      leftovers.push_back(f);
    } else if (EndsWith(f, detail::kSceneSuffix)) {
      scenes.push_back(f.substr(0, f.size() - std::strlen(detail::kSceneSuffix)));
    } else if (EndsWith(f, detail::kTimestepSuffix)) {
      steps.push_back(f.substr(0, f.size() - std::strlen(detail::kTimestepSuffix)));
    } else {
      report.skipped.push_back(dir.PathOf(f) + ": not a vopt state file (left alone)");
    }
  }
  for (const auto& name : steps) {
    if (!std::binary_search(scenes.begin(), scenes.end(), name)) leftovers.push_back(TimestepFile(name));
  }
  for (const auto& f : leftovers) report.removed.push_back(dir.PathOf(f));
  if (Status s = dir.Remove(leftovers); !s.ok()) return engine::InvalidArgument("state directory: " + s.message());

  for (const auto& name : scenes) {
    const std::string file = dir.PathOf(SceneFile(name));
    if (!FileSafe(name)) {
      report.skipped.push_back(file + ": not a scene name");
      continue;
    }
    size_t format = 0;
    auto payload = dir.Read(SceneFile(name), kSceneMagics, &format);
    StatusOr<detail::SceneRecord> rec = payload.ok() ? detail::DecodeScene(*payload, file, static_cast<int>(format) + 1)
                                                     : StatusOr<detail::SceneRecord>(payload.status());
    if (rec.ok() && rec->name != name) rec = engine::DataLoss("'" + file + "' damaged: it names scene '" +
                                                              engine::Printable(rec->name) + "'");
    if (!rec.ok()) {
      report.skipped.push_back(file + ": " + rec.status().message());
      if (std::binary_search(steps.begin(), steps.end(), name)) {
        report.skipped.push_back(dir.PathOf(TimestepFile(name)) + ": its scene's file is damaged");
      }
      continue;
    }
    if (static_cast<int>(im.scenes.size()) >= im.options.max_scenes) {
      report.skipped.push_back(file + ": more scenes than --max-scenes " + std::to_string(im.options.max_scenes));
      continue;
    }
    auto s = std::make_shared<Scene>(name, im.options.view_cache_entries);
    s->created_unix_ms = rec->created_unix_ms;
    s->settings = std::move(rec->settings);
    im.scenes[name] = s;
    ++report.scenes;
    if (!std::binary_search(steps.begin(), steps.end(), name)) continue;

    const std::string sfile = dir.PathOf(TimestepFile(name));
    size_t tformat = 0;
    auto tpayload = dir.Read(TimestepFile(name), kTimestepMagics, &tformat);
    StatusOr<detail::TimestepRecord> t =
        tpayload.ok() ? detail::DecodeTimestep(*tpayload, sfile, static_cast<int>(tformat) + 1, name)
                      : StatusOr<detail::TimestepRecord>(tpayload.status());
    tpayload = std::vector<char>();  // the copy in t is the one kept
    if (!t.ok()) {
      report.skipped.push_back(sfile + ": " + t.status().message());
      continue;
    }
    const uint64_t needed = static_cast<uint64_t>(t->volume.voxel_count()) * sizeof(float);
    uint64_t resident = 0;
    for (const auto& [n, x] : im.scenes) resident += x->volume ? x->volume->device_bytes : 0;
    if (im.options.max_resident_bytes > 0 && resident + needed > im.options.max_resident_bytes) {
      report.skipped.push_back(sfile + ": past the resident budget " + std::to_string(im.options.max_resident_bytes));
      continue;
    }
    TimestepInfo info;
    info.meta = t->meta;
    const auto& v = t->volume;
    info.nx = v.nx, info.ny = v.ny, info.nz = v.nz;
    info.sx = v.sx, info.sy = v.sy, info.sz = v.sz;
    info.origin = {v.ox, v.oy, v.oz};
    info.received_unix_ms = t->received_unix_ms;
    auto up = im.engine->UploadOwned(std::move(t->volume), s->settings.view.metric.nan_policy);
    if (!up.ok()) {
      report.skipped.push_back(sfile + ": " + up.status().message());
      continue;
    }
    const auto& r = **up;
    info.value_min = r.value_min;
    info.value_max = r.value_max;
    info.nan_nodes = r.nan_nodes;
    info.device_bytes = r.device_bytes;
    s->volume = std::move(up).value();
    s->info = info;
    s->generation = 1;
    ++report.timesteps;
  }
  im.store.emplace(std::move(dir));
  report.ms = MsSince(t0);
  return report;
}

}  // namespace vopt::core
