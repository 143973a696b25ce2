#include "vopt/server/server.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <malloc.h>
#include <spdlog/spdlog.h>

#include "auth.h"
#include "health.h"
#include "metrics.h"
#include "push_reactor.h"
#include "reflection_v1.h"
#include "service.h"
#include "vopt/server/startup_checks.h"
#include "vopt/wire/convert.h"

namespace vopt::server {

namespace {
constexpr const char* kServiceName = "vopt.v1.ViewOptimiser";

// The options' ranges and pairings, each error naming its flag.
engine::Status CheckServerOptions(const ServerOptions& options) {
  if (options.max_scenes < 1) {
    return engine::InvalidArgument("--max-scenes " + std::to_string(options.max_scenes) + " invalid: must be >= 1");
  }
  if (options.max_concurrent_queries < 1) {
    return engine::InvalidArgument("--max-concurrent-queries " + std::to_string(options.max_concurrent_queries) +
                                   " invalid: must be >= 1");
  }
  if (options.max_client_queries < 0) {
    return engine::InvalidArgument("--max-client-queries " + std::to_string(options.max_client_queries) +
                                   " invalid: must be >= 0 (0: half of --max-concurrent-queries)");
  }
  if (options.max_volume_bytes < 8) {
    return engine::InvalidArgument("--max-volume-bytes " + std::to_string(options.max_volume_bytes) + " invalid: too small");
  }
  if (options.tls_cert_pem.empty() != options.tls_key_pem.empty()) {
    return engine::InvalidArgument("--tls-cert and --tls-key go together");
  }
  if (!options.tls_client_ca_pem.empty() && options.tls_cert_pem.empty()) {
    return engine::InvalidArgument(
        "--tls-client-ca needs TLS: give --tls-cert and --tls-key too (client certificates are checked in the TLS "
        "handshake)");
  }
  return CheckOpenListen(options);
}

// Who may call: the token, or the ACL (one of the two).
engine::StatusOr<Gate> GateOf(const ServerOptions& options) {
  Gate gate{options.auth_token, nullptr};
  if (options.acl_text.empty()) return gate;
  if (!options.auth_token.empty()) {
    return engine::InvalidArgument("--acl and --auth-token-file: give one (the ACL lists every accepted token; "
                                   "give an admin token a '* all' line)");
  }
  auto acl = Acl::Parse(options.acl_text, options.acl_source);
  if (!acl.ok()) return acl.status();
  gate.acl = std::move(acl).value();
  return gate;
}

// TLS (mutual with a client CA) or none.
std::shared_ptr<grpc::ServerCredentials> CredentialsOf(const ServerOptions& options) {
  if (options.tls_cert_pem.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions ssl;
  ssl.pem_key_cert_pairs.push_back({options.tls_key_pem, options.tls_cert_pem});
  if (!options.tls_client_ca_pem.empty()) {  // mutual TLS
    ssl.pem_root_certs = options.tls_client_ca_pem;
    ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(ssl);
}
}  // namespace

void Server::SetHealth(bool serving) {
  health_->SetServing(serving);  // every service, and ""
}

engine::StatusOr<std::unique_ptr<Server>> Server::Start(const ServerOptions& options, MpiRole* role) {
  VOPT_RETURN_IF_ERROR(CheckServerOptions(options));
  VOPT_ASSIGN_OR_RETURN(const Gate gate, GateOf(options));
  if (options.tune_malloc) {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  }
  std::unique_ptr<Server> server(new Server());
  server->service_ = std::make_unique<ServiceImpl>(options, gate, role);
  if (!options.metrics_listen.empty()) {
    if (engine::Status s = server->service_->metrics().Listen(options.metrics_listen); !s.ok()) return s;
  }

  // Health: ours (NOT_SERVING until Init is done), open to all (probes
  // carry no token) unless --no-open-health with a token. gRPC's default
  // service (process-wide, read when a server is built) stays off: it
  // answers SERVING as soon as the port is bound.
  const bool health_needs_token = gate.needed() && !options.open_health;
  grpc::EnableDefaultHealthCheckService(false);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen, CredentialsOf(options), &port);
  // gRPC sets SO_REUSEPORT by default: a second server on the same port
  // would start and take half the new connections. Off, the bind fails.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  if (options.keepalive_time.count() > 0) {
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, static_cast<int>(options.keepalive_time.count()));
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, static_cast<int>(options.keepalive_timeout.count()));
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  }
  builder.RegisterService(server->service_.get());
  server->health_ = std::make_unique<HealthService>(health_needs_token ? gate : Gate{}, kServiceName);
  builder.RegisterService(server->health_.get());
  server->reflection_v1_ = std::make_unique<ReflectionV1>(gate);
  server->reflection_v1alpha_ = std::make_unique<ReflectionV1Alpha>(server->reflection_v1_.get());
  AddReflection(&builder, server->reflection_v1_.get(), server->reflection_v1alpha_.get());
  if (!options.metrics_listen.empty()) {  // no per-call cost with metrics off
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
    interceptors.push_back(server->service_->metrics().InterceptorFactory());
    builder.experimental().SetInterceptorCreators(std::move(interceptors));
  }
  // A chunk is at most 4 MiB of data plus framing.
  builder.SetMaxReceiveMessageSize(static_cast<int>(wire::kMaxChunkBytes + (64 << 10)));
  builder.SetMaxSendMessageSize(-1);

  server->grpc_server_ = builder.BuildAndStart();
  const bool is_unix = options.listen.rfind("unix:", 0) == 0;
  if (!server->grpc_server_ || (!is_unix && port == 0)) {
    return engine::Unavailable("cannot listen on '" + options.listen +
                               "': the address is in use (another server?) or invalid" +
                               (options.tls_cert_pem.empty() ? ""
                                                             : ", or gRPC refused the TLS credentials (does "
                                                               "--tls-key belong to --tls-cert?)"));
  }
  server->SetHealth(false);  // starting
  server->port_ = port;
  server->drain_timeout_ = options.drain_timeout;
  if (is_unix) {
    server->address_ = options.listen;
  } else {
    const auto colon = options.listen.rfind(':');
    server->address_ = options.listen.substr(0, colon) + ":" + std::to_string(port);
  }
  if (engine::Status s = server->service_->Init(); !s.ok()) {
    server->grpc_server_->Shutdown();
    return s;
  }
  server->SetHealth(true);
  spdlog::info(
      "event=serving address={} tls={} mtls={} auth={} acl_tokens={} open_health={} max_volume_bytes={} max_resident_bytes={} max_scenes={} "
      "max_concurrent_queries={} max_client_queries={} max_staging_bytes={} max_client_staging_bytes={} "
      "push_idle_timeout_ms={} insecure_open={}",
      server->address_, !options.tls_cert_pem.empty(), !options.tls_client_ca_pem.empty(), gate.needed(),
      gate.acl ? gate.acl->callers() : 0, options.open_health, options.max_volume_bytes,
      server->service_->max_resident_bytes(), options.max_scenes, options.max_concurrent_queries,
      MaxClientQueries(options), StagingLimitsFor(options).max_staging_bytes, StagingLimitsFor(options).max_client_staging_bytes,
      options.push_idle_timeout.count(), options.insecure_open);
  if (!options.metrics_listen.empty()) {
    spdlog::info("event=metrics_serving listen={} port={} path=/metrics", options.metrics_listen,
                 server->service_->metrics().port());
  }
  return server;
}

Server::~Server() { Drain(); }

int Server::metrics_port() const { return service_ ? service_->metrics().port() : 0; }

std::string Server::engine_description() const { return service_ ? service_->engine_description() : ""; }

void Server::Drain() {
  std::lock_guard<std::mutex> lock(drain_mu_);
  if (stopped_ || !grpc_server_) return;
  spdlog::info("event=draining");
  SetHealth(false);
  service_->BeginDrain();
  const auto t0 = std::chrono::steady_clock::now();
  const bool clean = service_->WaitInFlight(drain_timeout_);
  health_->Shutdown();  // health watches end
  grpc_server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  service_->StopExecutor();
  stopped_ = true;
  spdlog::info("event=stopped clean={} drain_ms={:.0f}", clean,
               std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
}

void Server::Wait() {
  if (grpc_server_) grpc_server_->Wait();
}

}  // namespace vopt::server
