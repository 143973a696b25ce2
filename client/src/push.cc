// Client::PushTimestep: the header, the chunks, and (with
// ClientOptions::push_resumes) a broken stream resumed from the offset the
// server holds (GetUploadOffset) instead of started over.
#include <algorithm>
#include <cstdio>
#include <random>
#include <thread>

#include "detail/client_impl.h"
#include "vopt/engine/crc32c.h"
#include "vopt/wire/convert.h"

namespace vopt::client {

namespace {

constexpr std::chrono::milliseconds kOffsetWait{5000};

// A fresh id per push: 16 random hex digits.
std::string NewUploadId() {
  static thread_local std::mt19937_64 rng{std::random_device{}() ^
                                          static_cast<uint64_t>(Clock::now().time_since_epoch().count())};
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(rng()));
  return b;
}

}  // namespace

StatusOr<uint64_t> CheckPush(Dims dims, engine::DataType dtype, const void* data, Spacing spacing, Origin origin) {
  const auto dims_text = [&] {
    return std::to_string(dims.nx) + "x" + std::to_string(dims.ny) + "x" + std::to_string(dims.nz);
  };
  if (dims.nx < 0 || dims.ny < 0 || dims.nz < 0) return engine::InvalidArgument("dims " + dims_text() + " invalid");
  uint64_t bytes = engine::DataTypeSize(dtype);
  for (const int n : {dims.nx, dims.ny, dims.nz}) {
    if (__builtin_mul_overflow(bytes, static_cast<uint64_t>(n), &bytes)) {
      return engine::InvalidArgument("dims " + dims_text() + " invalid: the timestep's size does not fit 64 bits");
    }
  }
  if (data == nullptr && bytes > 0) return engine::InvalidArgument("push data is null");
  pb::TimestepHeader geometry;
  geometry.set_sx(spacing.sx);
  geometry.set_sy(spacing.sy);
  geometry.set_sz(spacing.sz);
  geometry.mutable_origin()->set_x(origin.ox);
  geometry.mutable_origin()->set_y(origin.oy);
  geometry.mutable_origin()->set_z(origin.oz);
  VOPT_RETURN_IF_ERROR(wire::CheckGeometry(geometry));
  return bytes;
}

StatusOr<UploadOffset> Client::GetUploadOffset(const std::string& scene, const std::string& upload_id) {
  pb::GetUploadOffsetRequest req;
  req.set_scene(scene);
  req.set_upload_id(upload_id);
  // After a broken stream the channel reconnects first (wait for ready). The
  // first call can still go out on the connection that is closing and fail
  // with it ("Socket closed"): an UNAVAILABLE is asked again, on the new
  // connection, until kOffsetWait (or the call deadline if shorter) has
  // passed, so a server that is gone answers UNAVAILABLE after that long.
  const auto give_up = Clock::now() + std::min(impl_->options.deadline, kOffsetWait);
  for (;;) {
    pb::GetUploadOffsetResponse resp;
    grpc::ClientContext ctx;
    // At least 1 ms: Prepare sets no deadline for 0.
    impl_->Prepare(&ctx, std::max(std::chrono::milliseconds(1),
                                  std::chrono::duration_cast<std::chrono::milliseconds>(give_up - Clock::now())));
    ctx.set_wait_for_ready(true);
    Status s = FromGrpc(impl_->stub->GetUploadOffset(&ctx, req, &resp), "GetUploadOffset " + scene, ctx);
    if (s.ok()) return UploadOffset{resp.offset(), resp.total_bytes()};
    if (s.code() != engine::StatusCode::kUnavailable || Clock::now() + std::chrono::milliseconds(10) >= give_up) {
      return s;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

StatusOr<PushResult> Client::PushTimestep(const std::string& scene, int64_t step, const void* data,
                                          engine::DataType dtype, Dims dims, Spacing spacing, Origin origin,
                                          const std::function<void(uint64_t, uint64_t)>& progress) {
  return Push(scene, step, data, dtype, dims, spacing, origin, nullptr, PushOptions{}, progress);
}

StatusOr<PushResult> Client::PushTimestep(const std::string& scene, int64_t step, const void* data,
                                          engine::DataType dtype, Dims dims, Spacing spacing, Origin origin,
                                          const PushOptions& options,
                                          const std::function<void(uint64_t, uint64_t)>& progress) {
  return Push(scene, step, data, dtype, dims, spacing, origin, nullptr, options, progress);
}

StatusOr<PushResult> Client::PushBrick(const std::string& scene, int64_t step, const void* data,
                                       engine::DataType dtype, Dims dims, BrickPlacement placement, Spacing spacing,
                                       Origin origin, const std::function<void(uint64_t, uint64_t)>& progress) {
  return Push(scene, step, data, dtype, dims, spacing, origin, &placement, PushOptions{}, progress);
}

StatusOr<PushResult> Client::Push(const std::string& scene, int64_t step, const void* data,
                                  engine::DataType dtype, Dims dims, Spacing spacing, Origin origin,
                                  const BrickPlacement* brick, const PushOptions& options,
                                  const std::function<void(uint64_t, uint64_t)>& progress) {
  const auto t0 = Clock::now();
  StatusOr<uint64_t> checked = CheckPush(dims, dtype, data, spacing, origin);
  if (!checked.ok()) return checked.status();
  const uint64_t total = *checked;
  const std::string what = "PushTimestep " + scene + " step " + std::to_string(step);
  pb::PushTimestepRequest head;
  auto* h = head.mutable_header();
  h->set_scene(scene);
  h->set_step(step);
  h->set_nx(dims.nx);
  h->set_ny(dims.ny);
  h->set_nz(dims.nz);
  h->set_dtype(wire::ToProto(dtype));
  h->set_sx(spacing.sx);
  h->set_sy(spacing.sy);
  h->set_sz(spacing.sz);
  h->mutable_origin()->set_x(origin.ox);
  h->mutable_origin()->set_y(origin.oy);
  h->mutable_origin()->set_z(origin.oz);
  h->set_total_bytes(total);
  h->set_crc32c(Crc32c(data, total));
  h->set_replace(options.replace);
  if (brick != nullptr) {
    auto* b = h->mutable_brick();
    b->set_x0(brick->x0);
    b->set_y0(brick->y0);
    b->set_z0(brick->z0);
    b->set_global_nx(brick->global.nx);
    b->set_global_ny(brick->global.ny);
    b->set_global_nz(brick->global.nz);
  }
  if (impl_->options.push_resumes > 0) h->set_upload_id(NewUploadId());
  const auto* bytes = static_cast<const char*>(data);
  const size_t chunk = impl_->options.chunk_bytes;

  PushResult r;
  uint64_t from = 0;
  for (;;) {
    h->set_resume_offset(from);
    grpc::ClientContext ctx;
    impl_->Prepare(&ctx, impl_->options.push_deadline);
    pb::PushTimestepResponse resp;
    auto writer = impl_->stub->PushTimestep(&ctx, &resp);
    bool ok = writer->Write(head);
    pb::PushTimestepRequest msg;
    for (uint64_t off = from; ok && off < total; off += chunk) {
      const size_t n = static_cast<size_t>(std::min<uint64_t>(chunk, total - off));
      msg.Clear();
      msg.set_chunk(bytes + off, n);
      ok = writer->Write(msg);
      if (ok && progress) progress(off + n, total);
    }
    if (ok) writer->WritesDone();
    Status s = FromGrpc(writer->Finish(), what, ctx);
    if (s.ok()) {
      r.timestep = FromProto(resp.timestep());
      r.server_ms = resp.elapsed_ms();
      r.receive_ms = resp.receive_ms();
      r.land_ms = resp.land_ms();
      r.identical = resp.identical();
      r.resumed_offset = resp.resumed_offset();
      r.elapsed_ms = MsSince(t0);
      return r;
    }
    // A broken stream (the connection went: UNAVAILABLE), or a resume the
    // server no longer holds (FAILED_PRECONDITION): ask what it holds.
    const bool broken = s.code() == engine::StatusCode::kUnavailable;
    const bool stale = from > 0 && s.code() == engine::StatusCode::kFailedPrecondition;
    if ((!broken && !stale) || r.resumes >= impl_->options.push_resumes) return s;
    ++r.resumes;
    auto held = GetUploadOffset(scene, h->upload_id());
    if (!held.ok()) return s;  // the push's own error says more
    from = held->total_bytes == total ? std::min(held->offset, total) : 0;
  }
}

}  // namespace vopt::client
