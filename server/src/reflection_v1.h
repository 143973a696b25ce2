// Server reflection, grpc.reflection.v1 and v1alpha (the same protocol under
// two package names; gRPC 1.51's plugin serves only v1alpha and cannot check
// a token, so both are answered here, v1alpha with v1's messages, which are
// the same on the wire). Answers from the generated descriptor pool, as
// gRPC's plugin does. With a token set, a stream without it is refused
// UNAUTHENTICATED before any answer.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <vector>

#include "auth.h"
#include "grpc/reflection/v1/reflection.grpc.pb.h"

namespace vopt::server {

class ReflectionV1 final : public ::grpc::reflection::v1::ServerReflection::Service {
 public:
  // gate.needed() false: no token needed.
  explicit ReflectionV1(Gate gate) : gate_(std::move(gate)) {}

  // The names of the services the server registers (the server's own list;
  // read at each ListServices, set once the server is built).
  void SetServiceList(const std::vector<std::string>* services) { services_ = services; }

  grpc::Status ServerReflectionInfo(
      grpc::ServerContext* ctx,
      grpc::ServerReaderWriter<::grpc::reflection::v1::ServerReflectionResponse,
                               ::grpc::reflection::v1::ServerReflectionRequest>* stream) override;

 private:
  const Gate gate_;
  const std::vector<std::string>* services_ = nullptr;
};

// grpc.reflection.v1alpha.ServerReflection, answered by a ReflectionV1.
class ReflectionV1Alpha final : public grpc::Service {
 public:
  explicit ReflectionV1Alpha(ReflectionV1* v1);
};

// Registers `service` and `alpha` on the builder and hands `service` the
// server's service list once built (through a ServerBuilderPlugin, the way
// gRPC's plugin learns it). Both must outlive the server.
void AddReflection(grpc::ServerBuilder* builder, ReflectionV1* service, ReflectionV1Alpha* alpha);

}  // namespace vopt::server
