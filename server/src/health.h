// The server's grpc.health.v1.Health: "" and vopt.v1.ViewOptimiser are
// known (SERVING or NOT_SERVING), any other name is NOT_FOUND (Check) or
// SERVICE_UNKNOWN (Watch), as gRPC's default health service answers. Unlike
// that one it starts NOT_SERVING: the server turns it SERVING only once the
// engine is up and --state-dir is loaded (gRPC's default service answers
// SERVING from the moment the port is bound). With --no-open-health and a
// token, Check and Watch refuse a call without the token UNAUTHENTICATED.
// Thread safety: every method may be called from any thread.
#pragma once

#include <condition_variable>
#include <mutex>
#include <string>

#include "auth.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace vopt::server {

class HealthService final : public grpc::health::v1::Health::Service {
 public:
  HealthService(Gate gate, std::string service_name) : gate_(std::move(gate)), service_name_(std::move(service_name)) {}

  // Every known name at once, as the server's SetHealth does.
  void SetServing(bool serving);
  // Watches end (the server is stopping).
  void Shutdown();

  grpc::Status Check(grpc::ServerContext* ctx, const grpc::health::v1::HealthCheckRequest* req,
                     grpc::health::v1::HealthCheckResponse* resp) override;
  grpc::Status Watch(grpc::ServerContext* ctx, const grpc::health::v1::HealthCheckRequest* req,
                     grpc::ServerWriter<grpc::health::v1::HealthCheckResponse>* writer) override;

 private:
  grpc::health::v1::HealthCheckResponse::ServingStatus StatusOf(const std::string& service) const;

  const Gate gate_;
  const std::string service_name_;
  mutable std::mutex mu_;
  std::condition_variable changed_;
  bool serving_ = false, shutdown_ = false;
};

}  // namespace vopt::server
