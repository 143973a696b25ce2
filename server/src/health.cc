#include "health.h"

#include <chrono>

#include "auth.h"
#include "status_map.h"

namespace vopt::server {

namespace hpb = grpc::health::v1;

void HealthService::SetServing(bool serving) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    serving_ = serving;
  }
  changed_.notify_all();
}

void HealthService::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    serving_ = false;
    shutdown_ = true;
  }
  changed_.notify_all();
}

hpb::HealthCheckResponse::ServingStatus HealthService::StatusOf(const std::string& service) const {
  if (!service.empty() && service != service_name_) return hpb::HealthCheckResponse::SERVICE_UNKNOWN;
  return serving_ ? hpb::HealthCheckResponse::SERVING : hpb::HealthCheckResponse::NOT_SERVING;
}

grpc::Status HealthService::Check(grpc::ServerContext* ctx, const hpb::HealthCheckRequest* req,
                                hpb::HealthCheckResponse* resp) {
  if (engine::Status s = gate_.Check(ctx->client_metadata()); !s.ok()) return ToGrpcStatus(s);
  std::lock_guard<std::mutex> lock(mu_);
  const auto status = StatusOf(req->service());
  if (status == hpb::HealthCheckResponse::SERVICE_UNKNOWN) {
    return grpc::Status(grpc::StatusCode::NOT_FOUND, "service name unknown");
  }
  resp->set_status(status);
  return grpc::Status::OK;
}

grpc::Status HealthService::Watch(grpc::ServerContext* ctx, const hpb::HealthCheckRequest* req,
                                grpc::ServerWriter<hpb::HealthCheckResponse>* writer) {
  if (engine::Status s = gate_.Check(ctx->client_metadata()); !s.ok()) return ToGrpcStatus(s);
  std::unique_lock<std::mutex> lock(mu_);
  bool first = true;
  auto last = hpb::HealthCheckResponse::UNKNOWN;
  // A sync handler: woken by a change, and every 100 ms to notice a cancel.
  while (!ctx->IsCancelled()) {
    const auto now = StatusOf(req->service());
    if (first || now != last) {
      hpb::HealthCheckResponse resp;
      resp.set_status(now);
      lock.unlock();
      if (!writer->Write(resp)) return grpc::Status::OK;
      lock.lock();
      first = false;
      last = now;
      continue;
    }
    if (shutdown_) break;
    changed_.wait_for(lock, std::chrono::milliseconds(100));
  }
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is stopping");
}

}  // namespace vopt::server
