#include "status_map.h"

namespace vopt::server {

grpc::Status ToGrpcStatus(const engine::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  if (code < 0 || code > 16) return grpc::Status(grpc::StatusCode::UNKNOWN, status.message());
  return grpc::Status(static_cast<grpc::StatusCode>(code), status.message());
}

}  // namespace vopt::server
