// The one place engine::Status becomes grpc::Status: the codes share gRPC's
// numbers, so the mapping is one to one.
#pragma once

#include <grpcpp/support/status.h>

#include "vopt/engine/status.h"

namespace vopt::server {

grpc::Status ToGrpcStatus(const engine::Status& status);

}  // namespace vopt::server
