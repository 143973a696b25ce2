// grpc.reflection.v1.ServerReflection beside gRPC's v1alpha plugin (gRPC 1.51
// ships only v1alpha; the protocol is the same under another package name).
// Answers from the generated descriptor pool, as the v1alpha service does.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <vector>

#include "grpc/reflection/v1/reflection.grpc.pb.h"

namespace vopt::server {

class ReflectionV1 final : public ::grpc::reflection::v1::ServerReflection::Service {
 public:
  // The names of the services the server registers (the server's own list;
  // read at each ListServices, set once the server is built).
  void SetServiceList(const std::vector<std::string>* services) { services_ = services; }

  grpc::Status ServerReflectionInfo(
      grpc::ServerContext* ctx,
      grpc::ServerReaderWriter<::grpc::reflection::v1::ServerReflectionResponse,
                               ::grpc::reflection::v1::ServerReflectionRequest>* stream) override;

 private:
  const std::vector<std::string>* services_ = nullptr;
};

// Registers `service` on the builder and hands it the server's service list
// once built (through a ServerBuilderPlugin, the way the v1alpha plugin
// learns it). `service` must outlive the server.
void AddReflectionV1(grpc::ServerBuilder* builder, ReflectionV1* service);

}  // namespace vopt::server
