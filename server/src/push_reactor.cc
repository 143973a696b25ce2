// PushTimestep: the header is checked and staging allocated, chunks are
// appended with a running CRC-32C, and the whole, checked timestep goes to
// the scene core to land (vopt/core/scene_core.h).
#include <spdlog/spdlog.h>

#include <optional>
#include <string>
#include <utility>

#include "core_convert.h"
#include "push_reactor.h"
#include "status_map.h"
#include "vopt/engine/number_text.h"

namespace vopt::server {

using engine::Status;
using Clock = std::chrono::steady_clock;

namespace {
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
}  // namespace

PushPath::PushPath(const ServerOptions& options, MpiRole* role_in, std::atomic<int>* in_flight_in,
                   Metrics* metrics_in)
    : role(role_in), in_flight(in_flight_in), metrics(metrics_in),
      held(options.resume_hold, options.max_held_uploads), idle(options.push_idle_timeout) {
  limits = StagingLimitsFor(options);
}

StagingLimits StagingLimitsFor(const ServerOptions& options) {
  StagingLimits l;
  l.max_volume_bytes = options.max_volume_bytes;
  const uint64_t twice = options.max_volume_bytes > UINT64_MAX / 2 ? UINT64_MAX : 2 * options.max_volume_bytes;
  l.max_staging_bytes = options.max_staging_bytes > 0 ? options.max_staging_bytes
                                                      : std::max<uint64_t>(twice, uint64_t{1} << 30);
  l.max_client_staging_bytes =
      options.max_client_staging_bytes > 0 ? options.max_client_staging_bytes : l.max_staging_bytes / 2;
  return l;
}

class PushReactor : public grpc::ServerReadReactor<pb::PushTimestepRequest> {
 public:
  // caller: the ACL's entry for the caller's token (null: no ACL).
  PushReactor(PushPath& path, grpc::CallbackServerContext* ctx, pb::PushTimestepResponse* resp,
              const Acl::Caller* caller)
      : path_(path), ctx_(ctx), resp_(resp), caller_(caller), t0_(Clock::now()), idle_id_(path_.idle.Watch(ctx)) {
    ++*path_.in_flight;
    StartRead(&req_);
  }

  void OnReadDone(bool ok) override {
    path_.idle.Touch(idle_id_);
    if (!ok) {
      End();
      return;
    }
    if (!staged_) {
      if (Status s = Begin(); !s.ok()) return Fail(s);
    } else {
      if (!req_.has_chunk()) {
        return Fail(engine::InvalidArgument("PushTimestep message after the header must be a chunk, got a second header"));
      }
      if (Status s = staged_->Append(req_.chunk()); !s.ok()) return Fail(s);
    }
    req_.Clear();
    StartRead(&req_);
  }

  void OnDone() override {
    path_.idle.Forget(idle_id_);
    staged_.reset();
    if (upload_) path_.held.Closed(upload_->first, upload_->second);  // after any Hold
    --*path_.in_flight;
    delete this;
  }

 private:
  Status Begin() {
    if (!req_.has_header()) return engine::InvalidArgument("the first PushTimestep message must be the header");
    const std::string& name = req_.header().scene();
    VOPT_RETURN_IF_ERROR(wire::CheckSceneName(name, "header.scene"));
    VOPT_RETURN_IF_ERROR(Permit(caller_, name, kAclPush));
    const pb::TimestepHeader& h = req_.header();
    MpiRole* role = path_.role;
    if (h.has_brick() && !role) {
      return engine::FailedPrecondition("header.brick: this server is not an MPI service (vopt-server --mpi): push "
                                        "the whole volume, without header.brick");
    }
    if (!h.has_brick() && role && role->rank() > 0) return NotLeaderStatus(*role);
    if (path_.core) {
      // Refused before any data is sent; the landing checks again (authoritative).
      auto scene = path_.core->GetScene(name);
      VOPT_RETURN_IF_ERROR(scene.status());
      VOPT_RETURN_IF_ERROR(core::CheckStepOrder(name, scene->has_timestep ? &scene->current.meta.step : nullptr,
                                                h.step(), h.replace()));
    }
    if (!h.upload_id().empty()) VOPT_RETURN_IF_ERROR(wire::CheckSceneName(h.upload_id(), "header.upload_id"));
    if (!h.upload_id().empty()) {
      upload_.emplace(name, h.upload_id());
      path_.held.Opened(name, h.upload_id());
    }
    std::unique_ptr<StagedPush> held = h.upload_id().empty() ? nullptr : path_.held.Take(name, h.upload_id());
    if (h.resume_offset() > 0) return Resume(std::move(held));
    held.reset();  // a fresh start of that upload: what was held goes
    std::vector<float> recycled = h.has_brick() ? std::vector<float>() : path_.core->TakeSpare(name);
    auto staged = StagedPush::Begin(req_.header(), path_.limits, &path_.staging, &recycled,
                                    ClientOf(*ctx_, caller_));
    if (!recycled.empty()) path_.core->GiveSpare(name, std::move(recycled));  // not used: give it back
    if (!staged.ok()) return staged.status();
    staged_ = std::move(staged).value();
    return Status::Ok();
  }

  // Continues a held push from header.resume_offset: the header must be the
  // first one's and the offset what is held (else the held push stays).
  Status Resume(std::unique_ptr<StagedPush> held) {
    const pb::TimestepHeader& h = req_.header();
    const std::string id = "upload '" + engine::Printable(h.upload_id()) + "' of scene '" + h.scene() + "'";
    if (h.upload_id().empty()) {
      return engine::InvalidArgument("header.resume_offset " + std::to_string(h.resume_offset()) +
                                     " invalid without header.upload_id");
    }
    if (!held) {
      return engine::FailedPrecondition("header.resume_offset " + std::to_string(h.resume_offset()) + ": " + id +
                                        " is not held (never broken, finished, expired or the server restarted): "
                                        "push it from offset 0");
    }
    pb::TimestepHeader first = held->header(), again = h;
    first.clear_resume_offset();
    again.clear_resume_offset();
    Status s = Status::Ok();
    if (first.SerializeAsString() != again.SerializeAsString()) {
      s = engine::InvalidArgument("header of " + id + " differs from the one it began with (only resume_offset may)");
    } else if (held->received() != h.resume_offset()) {
      s = engine::FailedPrecondition("header.resume_offset " + std::to_string(h.resume_offset()) + ": the server holds " +
                                     std::to_string(held->received()) + " bytes of " + id + " (GetUploadOffset)");
    }
    if (!s.ok()) {
      path_.held.Hold(std::move(held));
      return s;
    }
    resumed_offset_ = h.resume_offset();
    staged_ = std::move(held);
    return Status::Ok();
  }

  void Fail(const Status& s) {
    staged_.reset();  // frees the buffer now
    ++path_.counters.failed;
    spdlog::warn("event=push_failed code={} message=\"{}\"", engine::StatusCodeName(s.code()), engine::WithoutControlBytes(s.message()));
    Finish(ToGrpcStatus(s));
  }

  void End() {
    path_.idle.Forget(idle_id_);  // nothing more to read: landing is not idleness
    if (!staged_) return Fail(engine::InvalidArgument("PushTimestep stream ended before its header"));
    if (ctx_->IsCancelled()) {
      const bool resumable = !staged_->header().upload_id().empty() && staged_->received() < staged_->total();
      if (resumable) {
        spdlog::info("event=push_held scene={} step={} upload_id={} received={} total={}", staged_->header().scene(),
                     staged_->header().step(), staged_->header().upload_id(), staged_->received(), staged_->total());
        const Status s = engine::Cancelled("push of step " + std::to_string(staged_->header().step()) +
                                           " broken after " + std::to_string(staged_->received()) + " of " +
                                           std::to_string(staged_->total()) + " bytes (held for a resume)");
        path_.held.Hold(std::move(staged_));
        return Fail(s);
      }
      return Fail(engine::Cancelled("push of step " + std::to_string(staged_->header().step()) + " cancelled after " +
                                    std::to_string(staged_->received()) + " of " + std::to_string(staged_->total()) +
                                    " bytes"));
    }
    auto volume = staged_->Finish();
    const pb::TimestepHeader header = staged_->header();
    core::TimestepMeta meta;
    meta.step = header.step();
    meta.dtype = staged_->dtype();
    meta.bytes = staged_->received();
    meta.crc32c = header.crc32c();
    meta.replace = header.replace();
    staged_.reset();
    if (!volume.ok()) return Fail(volume.status());
    const double receive_ms = MsSince(t0_);
    auto landed = [this, header, receive_ms](engine::StatusOr<core::LandReply> r) { Landed(header, receive_ms, r); };
    if (header.has_brick()) {  // waits for the step's other bricks
      const pb::BrickPlacement& b = header.brick();
      BrickPush push{header.scene(), header.step(), b.x0(), b.y0(), b.z0(), b.global_nx(), b.global_ny(),
                     b.global_nz(), std::move(volume).value(), meta};
      if (Status s = path_.role->AddBrick(std::move(push), landed); !s.ok()) Fail(s);
      return;
    }
    // Lands before any query's next batch; never refused for a full query queue.
    path_.core->Land(header.scene(), std::move(volume).value(), meta, landed);
  }

  // The push's answer once its timestep landed (or was refused).
  void Landed(const pb::TimestepHeader& header, double receive_ms, const engine::StatusOr<core::LandReply>& r) {
    if (!r.ok()) return Fail(r.status());
    const double ms = MsSince(t0_);
    ToProto(r->info, resp_->mutable_timestep());
    resp_->set_elapsed_ms(ms);
    resp_->set_receive_ms(receive_ms);
    resp_->set_land_ms(r->land_ms);
    resp_->set_identical(r->identical);
    resp_->set_resumed_offset(resumed_offset_);
    ++path_.counters.pushes;
    path_.counters.bytes += r->info.meta.bytes;
    path_.counters.latency.Add(ms);
    path_.metrics->OnTimestepLanded(header.scene(), r->info.meta.bytes, ms, r->land_ms);
    spdlog::info(
        "event=push scene={} step={} bytes={} ms={:.1f} receive_ms={:.1f} land_ms={:.1f} "
        "identical={} mb_per_s={:.0f}",
        header.scene(), header.step(), r->info.meta.bytes, ms, receive_ms, r->land_ms, r->identical,
        r->info.meta.bytes / 1e3 / std::max(ms, 1e-3));
    Finish(grpc::Status::OK);
  }

  PushPath& path_;
  grpc::CallbackServerContext* ctx_;
  pb::PushTimestepResponse* resp_;
  const Acl::Caller* caller_;  // the ACL's; lives as long as the server
  Clock::time_point t0_;
  const uint64_t idle_id_;  // in path_.idle while the stream reads
  pb::PushTimestepRequest req_;
  std::unique_ptr<StagedPush> staged_;
  uint64_t resumed_offset_ = 0;
  std::optional<std::pair<std::string, std::string>> upload_;  // (scene, upload_id): open in path_.held
};

grpc::ServerReadReactor<pb::PushTimestepRequest>* StartPush(PushPath& path, grpc::CallbackServerContext* ctx,
                                                           pb::PushTimestepResponse* resp,
                                                           const Acl::Caller* caller) {
  return new PushReactor(path, ctx, resp, caller);
}

}  // namespace vopt::server
