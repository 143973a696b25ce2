#include "status_map.h"
#include "vopt/engine/number_text.h"

namespace vopt::server {

grpc::Status ToGrpcStatus(const engine::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  // Quoted input is escaped where it is quoted (engine::Printable); this
  // catches anything else before it reaches a client's terminal.
  std::string message = engine::WithoutControlBytes(status.message());
  if (code < 0 || code > 16) return grpc::Status(grpc::StatusCode::UNKNOWN, std::move(message));
  return grpc::Status(static_cast<grpc::StatusCode>(code), std::move(message));
}

}  // namespace vopt::server
