// vopt-server as a library: the gRPC service around one engine, its
// executor, the scenes and their volume store, health and reflection, and
// drain-then-stop. The executable (server/src/main.cc) parses flags and
// signals; tests start it in-process on a loopback port.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include <mutex>

#include "vopt/engine/engine.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/status.h"

namespace grpc {
class Server;
}  // namespace grpc

namespace vopt::server {

struct ServerOptions {
  // "HOST:PORT" (port 0 picks a free one) or "unix:PATH".
  std::string listen = "127.0.0.1:50051";
  engine::EngineKind engine = engine::EngineKind::kAuto;
  engine::EngineOptions engine_options;
  // Raw bytes of one pushed timestep, and its float form, must fit.
  uint64_t max_volume_bytes = engine::kDefaultMaxVolumeBytes;
  int max_scenes = engine::kDefaultMaxScenes;
  // Every scene's resident timesteps together; a push past it is refused.
  // 0: from the machine (90% of the device's memory on CUDA, 80% of the
  // host's on the CPU engine).
  uint64_t max_resident_bytes = 0;
  // Non-empty: durable scenes (core::CoreOptions::state_dir): Start()
  // returns once every scene kept there is loaded; health answers
  // NOT_SERVING and calls UNAVAILABLE until then.
  std::string state_dir;
  // A broken push with an upload_id is held this long for the client to
  // resume (GetUploadOffset, then a header with resume_offset); at most
  // max_held_uploads at once (the oldest goes). 0: not held.
  std::chrono::milliseconds resume_hold{60000};
  size_t max_held_uploads = 16;
  // A push stream that receives nothing for this long is cancelled (its
  // bytes dropped, or held for a resume); 0: never. Dead connections are
  // found by HTTP/2 keepalive: a ping after keepalive_time without traffic,
  // the connection closed when no answer comes within keepalive_timeout
  // (keepalive_time 0: no pings).
  std::chrono::milliseconds push_idle_timeout{5000};
  std::chrono::milliseconds keepalive_time{60000};
  std::chrono::milliseconds keepalive_timeout{20000};
  // Staging (docs/service.md "Memory"): a push reserves its staging (its
  // raw bytes, plus the float copy for types other than f32) at its header
  // against max_staging_bytes (every push in progress together; 0: the
  // larger of 2 x max_volume_bytes and 1 GiB) and against its client's share
  // max_client_staging_bytes (0: half of max_staging_bytes); past either it
  // is refused RESOURCE_EXHAUSTED. A client is the ACL caller (its token)
  // with --acl, else the peer's host (every port of it; every unix-socket
  // peer is one client). Memory itself is taken as chunks arrive.
  uint64_t max_staging_bytes = 0;
  uint64_t max_client_staging_bytes = 0;
  // Listening beyond loopback (not 127.0.0.0/8, ::1, localhost or unix:)
  // needs a token (auth_token or acl_text) or mutual TLS; true: allowed
  // without (--insecure-open).
  bool insecure_open = false;
  // Explicit queries waiting or running at once, every client together;
  // beyond it RESOURCE_EXHAUSTED, except for a client with none waiting or
  // running (its first query always gets in).
  int max_concurrent_queries = 16;
  // One client's explicit queries waiting or running at once (a client as
  // for the staging share above); beyond it RESOURCE_EXHAUSTED. 0: half of
  // max_concurrent_queries, at least 1 (MaxClientQueries).
  int max_client_queries = 0;
  // Non-empty: every call needs `authorization: Bearer <auth_token>`.
  std::string auth_token;
  // Non-empty: the --acl file's text (docs/service.md "Security"): the
  // tokens accepted, each with the scenes it may push to, query or delete.
  // Not with auth_token. acl_source names it in errors ("FILE:LINE: ...").
  std::string acl_text;
  std::string acl_source = "--acl";
  // PEM contents (not paths); both set: TLS.
  std::string tls_cert_pem, tls_key_pem;
  // Non-empty (PEM; needs TLS): mutual TLS, every client must present a
  // certificate that this CA signed, else the handshake fails.
  std::string tls_client_ca_pem;
  // Health (grpc.health.v1) answers without the token (for probes); false:
  // it needs the token as every other call does. Reflection always needs
  // the token when one is set.
  bool open_health = true;
  // Keep large freed blocks in the heap (glibc mallopt) so that the 4 MiB
  // message buffers of a push reuse memory instead of faulting in fresh
  // pages for every chunk. Process-wide; on by default.
  bool tune_malloc = true;
  // How long Drain() waits for in-flight work before stopping anyway.
  std::chrono::milliseconds drain_timeout{30000};
  // Non-empty: serve Prometheus /metrics (plain HTTP, no auth) on
  // "HOST:PORT" (port 0 picks one); docs/service.md "Metrics".
  std::string metrics_listen;
};

// max_client_queries with its default applied (the rule stated there).
inline int MaxClientQueries(const ServerOptions& o) {
  return o.max_client_queries > 0 ? o.max_client_queries : std::max(1, o.max_concurrent_queries / 2);
}

class ServiceImpl;
class MpiRole;
class ReflectionV1;
class ReflectionV1Alpha;
class HealthService;

class Server {
 public:
  // Listening and SERVING when it returns.
  // role: one rank of an MPI service (vopt/server/mpi_server.h; null: a
  // plain server).
  static engine::StatusOr<std::unique_ptr<Server>> Start(const ServerOptions& options, MpiRole* role = nullptr);
  ~Server();  // drains if still running

  // "127.0.0.1:PORT" (the port actually bound) or "unix:PATH".
  const std::string& address() const { return address_; }
  int port() const { return port_; }
  // The port /metrics is served on (0: --metrics-listen not given).
  int metrics_port() const;
  std::string engine_description() const;

  // Health NOT_SERVING, new calls refused with UNAVAILABLE, in-flight work
  // finished (up to drain_timeout), watch streams closed, then stop.
  // Idempotent; thread-safe.
  void Drain();
  // Blocks until the server has stopped.
  void Wait();

 private:
  Server() = default;
  void SetHealth(bool serving);
  std::unique_ptr<ServiceImpl> service_;
  std::unique_ptr<ReflectionV1> reflection_v1_;
  std::unique_ptr<ReflectionV1Alpha> reflection_v1alpha_;
  std::unique_ptr<HealthService> health_;  // grpc.health.v1, NOT_SERVING until started
  std::unique_ptr<grpc::Server> grpc_server_;
  std::string address_;
  int port_ = 0;
  std::chrono::milliseconds drain_timeout_{30000};
  std::mutex drain_mu_;
  bool stopped_ = false;
};

}  // namespace vopt::server
