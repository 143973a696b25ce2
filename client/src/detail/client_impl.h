// What the client library's sources share: the connection (Client::Impl),
// the status conversion, and the wire form of a timestep's info.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "grpc/health/v1/health.grpc.pb.h"
#include "vopt/client/client.h"
#include "vopt/engine/number_text.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"

namespace vopt::client {

namespace pb = ::vopt::v1;
using Clock = std::chrono::steady_clock;

// The server's status, `what` (the call) before its message. `ctx` is the
// call's context: a CANCELLED the caller did not cause (this library cancels
// only a watch it stops, and drops that status; `ctx`'s deadline not passed)
// comes from the server's side: gRPC core (1.51) ends with CANCELLED the
// calls that reach a server after its shutdown began and before the client
// got its GOAWAY, before any handler sees them (docs/reliability.md), and
// the server cancels a push stream that stalled (--push-idle-timeout-s).
// The server is going or gone, so it is reported as UNAVAILABLE, with a
// message that says so.
inline Status FromGrpc(const grpc::Status& s, const std::string& what, const grpc::ClientContext& ctx) {
  if (s.ok()) return Status::Ok();
  std::string m = s.error_message();
  if (m.empty()) m = "(no message)";
  auto code = static_cast<engine::StatusCode>(s.error_code());
  if (code == engine::StatusCode::kCancelled && ctx.deadline() > std::chrono::system_clock::now()) {
    code = engine::StatusCode::kUnavailable;
    m = std::string(kServerEndedTheCall) +
        " (it is shutting down, or dropped a stalled stream); gRPC said CANCELLED: " + m;
  }
  // `what` may quote the caller's scene name, `m` comes from the server:
  // no raw control bytes either way.
  return Status(code, engine::WithoutControlBytes(what + ": " + m));
}

inline double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

TimestepInfo FromProto(const pb::TimestepInfo& t);

// A push's byte count, dims × the type's size, after checking its input:
// INVALID_ARGUMENT naming the dims when one is negative or the product does
// not fit 64 bits, when `data` is null with bytes to send, and naming the
// header field when a spacing or the origin breaks the server's rule
// (wire::CheckGeometry). PushTimestep, PushBrick and AsyncPusher::Push check
// their input with it, so a bad push is refused before anything is sent or
// queued.
StatusOr<uint64_t> CheckPush(Dims dims, engine::DataType dtype, const void* data, Spacing spacing, Origin origin);

struct Client::Impl {
  ClientOptions options;
  std::string address;
  std::string token;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<pb::ViewOptimiser::Stub> stub;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;

  void Prepare(grpc::ClientContext* ctx, std::chrono::milliseconds deadline) const {
    if (deadline.count() > 0) ctx->set_deadline(std::chrono::system_clock::now() + deadline);
    if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
  }

  // One unary RPC of the service with the default deadline and the token;
  // `what` names the call in the error.
  template <class Request, class Response>
  Status Call(grpc::Status (pb::ViewOptimiser::Stub::*method)(grpc::ClientContext*, const Request&, Response*),
              const Request& req, Response* resp, const std::string& what) const {
    grpc::ClientContext ctx;
    Prepare(&ctx, options.deadline);
    return FromGrpc((stub.get()->*method)(&ctx, req, resp), what, ctx);
  }
};

}  // namespace vopt::client
