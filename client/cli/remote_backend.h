// Remote mode's backend: a scene on a vopt-server, through the client
// library. Errors name the server's address and what to check.
#pragma once

#include <memory>
#include <string>

#include "backend.h"
#include "flags.h"
#include "vopt/client/client.h"

namespace vopt::cli {

// Connects with --server/$VOPT_SERVER, the token and TLS flags, and
// --timeout as every call's deadline.
StatusOr<std::unique_ptr<client::Client>> ConnectRemote(const RemoteFlags& flags);

// The kind of a server's engine, from GetStats' description ("cuda:N ..."
// is the CUDA engine; anything else takes the CPU engine's presets).
engine::EngineKind ServerEngineKind(const client::ServerStats& stats);

// A failed call's status, its message saying which server and what to
// check (reachability, token, deadline) instead of gRPC's own words.
Status ExplainRemote(const Status& status, const std::string& address, double timeout_s);

class RemoteBackend : public Backend {
 public:
  RemoteBackend(std::unique_ptr<client::Client> client, std::string scene, double timeout_s);

  bool remote() const override { return true; }
  std::string scene() const override { return scene_; }
  StatusOr<SceneFacts> Facts() override;
  StatusOr<engine::EngineKind> engine_kind() override;
  StatusOr<std::vector<engine::ViewResult>> Evaluate(std::span<const engine::Pose> poses, CallMeta* meta) override;
  StatusOr<BestReply> BestView(const BestQuery& query) override;
  StatusOr<MapReply> Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) override;
  StatusOr<std::vector<uint8_t>> RenderPng(engine::Pose* pose, int width, int height, bool use_best, bool transparent,
                                           CallMeta* meta) override;

 private:
  Status Explain(const Status& s) const;

  std::unique_ptr<client::Client> client_;
  std::string scene_;
  double timeout_s_;
};

}  // namespace vopt::cli
