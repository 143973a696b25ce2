// PushTimestep: the header is checked and staging allocated, chunks are
// appended with a running CRC-32C, and the whole, checked timestep goes to
// the scene core to land (vopt/core/scene_core.h).
#include <spdlog/spdlog.h>

#include "core_convert.h"
#include "service.h"
#include "status_map.h"
#include "vopt/engine/number_text.h"

namespace vopt::server {

using engine::Status;
using Clock = std::chrono::steady_clock;

namespace {
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
}  // namespace

class PushReactor : public grpc::ServerReadReactor<pb::PushTimestepRequest> {
 public:
  // caller: the ACL's entry for the caller's token (null: no ACL).
  PushReactor(ServiceImpl* svc, grpc::CallbackServerContext* ctx, pb::PushTimestepResponse* resp,
              const Acl::Caller* caller)
      : svc_(svc), ctx_(ctx), resp_(resp), caller_(caller), t0_(Clock::now()) {
    ++svc_->in_flight_;
    StartRead(&req_);
  }

  void OnReadDone(bool ok) override {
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
    staged_.reset();
    --svc_->in_flight_;
    delete this;
  }

 private:
  Status Begin() {
    if (!req_.has_header()) return engine::InvalidArgument("the first PushTimestep message must be the header");
    const std::string& name = req_.header().scene();
    VOPT_RETURN_IF_ERROR(wire::CheckSceneName(name, "header.scene"));
    VOPT_RETURN_IF_ERROR(Permit(caller_, name, kAclPush));
    VOPT_RETURN_IF_ERROR(svc_->core_->GetScene(name).status());
    std::vector<float> recycled = svc_->core_->TakeSpare(name);
    auto staged = StagedPush::Begin(req_.header(), svc_->staging_limits_, &svc_->staging_, &recycled);
    if (!recycled.empty()) svc_->core_->GiveSpare(name, std::move(recycled));  // not used: give it back
    if (!staged.ok()) return staged.status();
    staged_ = std::move(staged).value();
    return Status::Ok();
  }

  void Fail(const Status& s) {
    staged_.reset();  // frees the buffer now
    ++svc_->stats_.pushes_failed;
    spdlog::warn("event=push_failed code={} message=\"{}\"", engine::StatusCodeName(s.code()), engine::WithoutControlBytes(s.message()));
    Finish(ToGrpcStatus(s));
  }

  void End() {
    if (!staged_) return Fail(engine::InvalidArgument("PushTimestep stream ended before its header"));
    if (ctx_->IsCancelled()) {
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
    staged_.reset();
    if (!volume.ok()) return Fail(volume.status());
    const double receive_ms = MsSince(t0_);
    // Lands before any query's next batch; never refused for a full query queue.
    svc_->core_->Land(header.scene(), std::move(volume).value(), meta,
                      [this, header, receive_ms](engine::StatusOr<core::LandReply> r) {
                        if (!r.ok()) return Fail(r.status());
                        const double ms = MsSince(t0_);
                        ToProto(r->info, resp_->mutable_timestep());
                        resp_->set_elapsed_ms(ms);
                        resp_->set_receive_ms(receive_ms);
                        resp_->set_land_ms(r->land_ms);
                        resp_->set_identical(r->identical);
                        ++svc_->stats_.pushes;
                        svc_->stats_.push_bytes += r->info.meta.bytes;
                        svc_->stats_.push.Add(ms);
                        svc_->metrics_.OnTimestepLanded(header.scene(), r->info.meta.bytes, ms, r->land_ms);
                        spdlog::info(
                            "event=push scene={} step={} bytes={} ms={:.1f} receive_ms={:.1f} land_ms={:.1f} "
                            "identical={} mb_per_s={:.0f}",
                            header.scene(), header.step(), r->info.meta.bytes, ms, receive_ms, r->land_ms, r->identical,
                            r->info.meta.bytes / 1e3 / std::max(ms, 1e-3));
                        Finish(grpc::Status::OK);
                      });
  }

  ServiceImpl* svc_;
  grpc::CallbackServerContext* ctx_;
  pb::PushTimestepResponse* resp_;
  const Acl::Caller* caller_;  // the ACL's; lives as long as the server
  Clock::time_point t0_;
  pb::PushTimestepRequest req_;
  std::unique_ptr<StagedPush> staged_;
};

grpc::ServerReadReactor<pb::PushTimestepRequest>* ServiceImpl::PushTimestep(grpc::CallbackServerContext* ctx,
                                                                            pb::PushTimestepResponse* resp) {
  const Acl::Caller* caller = nullptr;
  if (Status s = Admit(ctx, &caller); !s.ok()) return new RejectedRead<pb::PushTimestepRequest>(ToGrpcStatus(s));
  return new PushReactor(this, ctx, resp, caller);
}

}  // namespace vopt::server
