#include "reflection_v1.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/impl/server_builder_plugin.h>
#include <grpcpp/impl/server_initializer.h>

#include <unordered_set>

#include "auth.h"
#include "status_map.h"

namespace vopt::server {

namespace rpb = ::grpc::reflection::v1;
using google::protobuf::Descriptor;
using google::protobuf::DescriptorPool;
using google::protobuf::FieldDescriptor;
using google::protobuf::FileDescriptor;

namespace {

void Error(rpb::ServerReflectionResponse* resp, grpc::StatusCode code, const std::string& message) {
  auto* e = resp->mutable_error_response();
  e->set_error_code(static_cast<int32_t>(code));
  e->set_error_message(message);
}

// The file and, transitively, the files it imports, each sent at most once
// per stream (as the v1alpha service does).
void FillFile(const FileDescriptor* file, std::unordered_set<std::string>* sent,
              rpb::FileDescriptorResponse* out) {
  if (!sent->insert(file->name()).second) return;
  google::protobuf::FileDescriptorProto proto;
  file->CopyTo(&proto);
  out->add_file_descriptor_proto(proto.SerializeAsString());
  for (int i = 0; i < file->dependency_count(); ++i) FillFile(file->dependency(i), sent, out);
}

}  // namespace

grpc::Status ReflectionV1::ServerReflectionInfo(
    grpc::ServerContext* ctx,
    grpc::ServerReaderWriter<rpb::ServerReflectionResponse, rpb::ServerReflectionRequest>* stream) {
  if (engine::Status s = gate_.Check(ctx->client_metadata()); !s.ok()) return ToGrpcStatus(s);
  const DescriptorPool* pool = DescriptorPool::generated_pool();
  std::unordered_set<std::string> sent;
  rpb::ServerReflectionRequest req;
  while (stream->Read(&req)) {
    rpb::ServerReflectionResponse resp;
    resp.set_valid_host(req.host());
    *resp.mutable_original_request() = req;
    switch (req.message_request_case()) {
      case rpb::ServerReflectionRequest::kFileByFilename: {
        const FileDescriptor* f = pool->FindFileByName(req.file_by_filename());
        if (f == nullptr) {
          Error(&resp, grpc::StatusCode::NOT_FOUND, "File not found.");
        } else {
          FillFile(f, &sent, resp.mutable_file_descriptor_response());
        }
        break;
      }
      case rpb::ServerReflectionRequest::kFileContainingSymbol: {
        const FileDescriptor* f = pool->FindFileContainingSymbol(req.file_containing_symbol());
        if (f == nullptr) {
          Error(&resp, grpc::StatusCode::NOT_FOUND, "Symbol not found.");
        } else {
          FillFile(f, &sent, resp.mutable_file_descriptor_response());
        }
        break;
      }
      case rpb::ServerReflectionRequest::kFileContainingExtension: {
        const auto& ext = req.file_containing_extension();
        const Descriptor* d = pool->FindMessageTypeByName(ext.containing_type());
        if (d == nullptr) {
          Error(&resp, grpc::StatusCode::NOT_FOUND, "Type not found.");
          break;
        }
        const FieldDescriptor* field = pool->FindExtensionByNumber(d, ext.extension_number());
        if (field == nullptr) {
          Error(&resp, grpc::StatusCode::NOT_FOUND, "Extension not found.");
        } else {
          FillFile(field->file(), &sent, resp.mutable_file_descriptor_response());
        }
        break;
      }
      case rpb::ServerReflectionRequest::kAllExtensionNumbersOfType: {
        const Descriptor* d = pool->FindMessageTypeByName(req.all_extension_numbers_of_type());
        if (d == nullptr) {
          Error(&resp, grpc::StatusCode::NOT_FOUND, "Type not found.");
          break;
        }
        std::vector<const FieldDescriptor*> exts;
        pool->FindAllExtensions(d, &exts);
        auto* out = resp.mutable_all_extension_numbers_response();
        out->set_base_type_name(d->full_name());
        for (const auto* e : exts) out->add_extension_number(e->number());
        break;
      }
      case rpb::ServerReflectionRequest::kListServices: {
        auto* out = resp.mutable_list_services_response();
        if (services_ != nullptr) {
          for (const auto& name : *services_) out->add_service()->set_name(name);
        }
        break;
      }
      default:
        Error(&resp, grpc::StatusCode::UNIMPLEMENTED, "The request is not implemented.");
    }
    if (!stream->Write(resp)) break;
  }
  return grpc::Status::OK;
}

namespace {

class ListPlugin final : public grpc::ServerBuilderPlugin {
 public:
  explicit ListPlugin(ReflectionV1* service) : service_(service) {}
  std::string name() override { return "vopt_reflection_v1"; }
  void InitServer(grpc::ServerInitializer*) override {}
  void Finish(grpc::ServerInitializer* si) override { service_->SetServiceList(si->GetServiceList()); }
  void ChangeArguments(const std::string&, void*) override {}

 private:
  ReflectionV1* service_;
};

class ListOption final : public grpc::ServerBuilderOption {
 public:
  explicit ListOption(ReflectionV1* service) : service_(service) {}
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    plugins->push_back(std::make_unique<ListPlugin>(service_));
  }

 private:
  ReflectionV1* service_;
};

}  // namespace

ReflectionV1Alpha::ReflectionV1Alpha(ReflectionV1* v1) {
  AddMethod(new grpc::internal::RpcServiceMethod(
      "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", grpc::internal::RpcMethod::BIDI_STREAMING,
      new grpc::internal::BidiStreamingHandler<ReflectionV1, rpb::ServerReflectionRequest,
                                               rpb::ServerReflectionResponse>(
          [](ReflectionV1* service, grpc::ServerContext* ctx,
             grpc::ServerReaderWriter<rpb::ServerReflectionResponse, rpb::ServerReflectionRequest>* stream) {
            return service->ServerReflectionInfo(ctx, stream);
          },
          v1)));
}

void AddReflection(grpc::ServerBuilder* builder, ReflectionV1* service, ReflectionV1Alpha* alpha) {
  builder->RegisterService(service);
  builder->RegisterService(alpha);
  builder->SetOption(std::make_unique<ListOption>(service));
}

}  // namespace vopt::server
