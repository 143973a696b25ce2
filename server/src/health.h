// grpc.health.v1.Health behind the token (--no-open-health with a token):
// Check and Watch refuse a call without the token UNAUTHENTICATED, else
// answer as gRPC's default health service does: "" and
// vopt.v1.ViewOptimiser are known (SERVING or NOT_SERVING), any other name
// is NOT_FOUND (Check) or SERVICE_UNKNOWN (Watch). With open health the
// server uses gRPC's default service instead.
#pragma once

#include <condition_variable>
#include <mutex>
#include <string>

#include "auth.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace vopt::server {

class TokenHealth final : public grpc::health::v1::Health::Service {
 public:
  TokenHealth(Gate gate, std::string service_name) : gate_(std::move(gate)), service_name_(std::move(service_name)) {}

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
