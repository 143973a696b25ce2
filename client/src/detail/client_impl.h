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

// The server's status, `what` (the call) before its message.
inline Status FromGrpc(const grpc::Status& s, const std::string& what) {
  if (s.ok()) return Status::Ok();
  std::string m = s.error_message();
  if (m.empty()) m = "(no message)";
  // `what` may quote the caller's scene name, `m` comes from the server:
  // no raw control bytes either way.
  return Status(static_cast<engine::StatusCode>(s.error_code()), engine::WithoutControlBytes(what + ": " + m));
}

inline double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

TimestepInfo FromProto(const pb::TimestepInfo& t);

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
    return FromGrpc((stub.get()->*method)(&ctx, req, resp), what);
  }
};

}  // namespace vopt::client
