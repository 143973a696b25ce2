// vopt-server: flags (docs/interface.md), logging, signals; the rest is
// vopt_server_lib.
#include <signal.h>
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <charconv>
#include <limits>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <atomic>
#include <thread>

#include "vopt/server/server.h"
#include "vopt/engine/number_text.h"
#ifdef VOPT_HAVE_MPI
#include "vopt/server/mpi_server.h"
#endif

namespace {

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  *out = s.str();
  return true;
}

// Accepts 123, 64M, 4G, 512Mi, 1GiB ...
bool ParseBytes(const std::string& s, uint64_t* out) {
  uint64_t v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p == s.data()) return false;
  std::string suffix(p);
  for (auto& c : suffix) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  uint64_t mul = 1;
  if (suffix.empty() || suffix == "B") mul = 1;
  else if (suffix == "K" || suffix == "KI" || suffix == "KIB" || suffix == "KB") mul = 1ull << 10;
  else if (suffix == "M" || suffix == "MI" || suffix == "MIB" || suffix == "MB") mul = 1ull << 20;
  else if (suffix == "G" || suffix == "GI" || suffix == "GIB" || suffix == "GB") mul = 1ull << 30;
  else return false;
  if (mul > 1 && v > UINT64_MAX / mul) return false;
  *out = v * mul;
  return true;
}

int Fail(const std::string& m) {
  std::fprintf(stderr, "vopt-server: %s\n", vopt::engine::WithoutControlBytes(m).c_str());
  return 2;
}

// Writes `text` to path through a temporary file and a rename.
void WritePortFile(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    out << text;
  }
  std::rename(tmp.c_str(), path.c_str());
}

#ifdef VOPT_HAVE_MPI
// `mpirun -n N vopt-server --mpi` (docs/service.md "MPI service"): every
// rank runs this; signals (blocked, as for the plain server) drain rank 0,
// which then stops the others.
int RunMpi(const vopt::server::ServerOptions& opt, const std::string& port_file, int argc, char** argv,
           sigset_t sigs) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int rc = 0;
  {
    auto server = vopt::server::MpiServer::Start(opt, MPI_COMM_WORLD);
    if (!server.ok()) {
      rc = rank == 0 ? Fail(server.status().ToString()) : 2;
    } else {
      if (rank == 0 && !port_file.empty()) {
        std::string all;
        for (const auto& a : (*server)->addresses()) all += a + "\n";
        WritePortFile(port_file, all);
      }
      std::atomic<bool> done{false};
      std::thread signal_thread([&] {
        for (;;) {
          int sig = 0;
          sigwait(&sigs, &sig);
          if (done) return;
          spdlog::info("event=signal signal={} rank={}{}", sig == SIGTERM ? "SIGTERM" : "SIGINT", rank,
                       rank == 0 ? "" : " note=\"rank 0 stops every rank\"");
          (*server)->Drain();
        }
      });
      if (vopt::engine::Status s = (*server)->Run(); !s.ok()) rc = Fail(s.ToString());
      done = true;
      pthread_kill(signal_thread.native_handle(), SIGTERM);
      signal_thread.join();
    }
  }
  MPI_Finalize();
  return rc;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  vopt::server::ServerOptions opt;
  std::string token_file, acl_file, tls_cert, tls_key, tls_client_ca, log_level = "info", port_file, engine_name = "auto";
  std::string max_volume_bytes = std::to_string(opt.max_volume_bytes);
  std::string max_resident_bytes = "0";
  int drain_timeout_s = static_cast<int>(opt.drain_timeout.count() / 1000);
  int push_idle_s = static_cast<int>(opt.push_idle_timeout.count() / 1000);
  int keepalive_s = static_cast<int>(opt.keepalive_time.count() / 1000);
  int resume_hold_s = static_cast<int>(opt.resume_hold.count() / 1000);
  CLI::App app{"vopt-server: keeps each scene's current timestep resident (on the GPU when there is one) and "
               "answers best-view queries over gRPC (vopt.v1). SIGTERM/SIGINT: health NOT_SERVING, in-flight work "
               "finished, then stop."};
  app.name("vopt-server");
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", std::string("vopt-server ") + VOPT_VERSION + " (cuda engine " +
                                        (vopt::engine::CudaCompiledIn() ? "built in" : "not built") + ")");
  app.add_option("--listen", opt.listen, "HOST:PORT (port 0 picks one) or unix:PATH");
  app.add_option("--port-file", port_file, "write the address actually bound to this file once serving (--mpi: every rank's, one a line, in rank order)");
  app.add_option("--metrics-listen", opt.metrics_listen,
                 "serve Prometheus /metrics over plain HTTP, no auth, on HOST:PORT (e.g. 127.0.0.1:9464; "
                 "empty: off)");
  app.add_option("--engine", engine_name, "engine (auto: CUDA if a device is present, else CPU)")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  app.add_option("--engine-threads", opt.engine_options.threads, "CPU engine threads (0: one per core)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  app.add_option("--max-volume-bytes", max_volume_bytes, "largest pushed timestep, raw and as float (e.g. 4G, 512M)");
  app.add_option("--max-resident-bytes", max_resident_bytes,
                 "every scene's resident timesteps together; a push past it is refused (e.g. 64G; 0: 90% of the "
                 "device's memory on CUDA, 80% of the host's on the CPU)");
  app.add_option("--state-dir", opt.state_dir,
                 "keep every scene's config and current timestep in DIR (created if missing): each written, "
                 "fsynced and renamed before the call is acknowledged, reloaded and CRC-checked at start (health "
                 "NOT_SERVING until done); a push not yet acknowledged is lost (docs/service.md \"Durable state\")");
  app.add_option("--max-scenes", opt.max_scenes, "scenes held at once")->check(CLI::Range(1, std::numeric_limits<int>::max()));
  app.add_option("--max-concurrent-queries", opt.max_concurrent_queries,
                 "queries waiting or running at once; beyond it RESOURCE_EXHAUSTED")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  app.add_option("--auth-token-file", token_file, "bearer token every call must carry");
  app.add_option("--acl", acl_file,
                 "per-scene access: lines 'SHA256-OF-TOKEN SCENE-PATTERN ACTIONS' (pattern NAME, PREFIX* or *; "
                 "actions push,query,delete or all); its tokens are the accepted ones (not with --auth-token-file)");
  app.add_option("--tls-cert", tls_cert, "TLS certificate (PEM), with --tls-key");
  app.add_option("--tls-key", tls_key, "TLS private key (PEM), with --tls-cert");
  app.add_option("--tls-client-ca", tls_client_ca,
                 "mutual TLS: every client must present a certificate signed by this CA (PEM); needs --tls-cert");
  app.add_flag("--open-health,!--no-open-health", opt.open_health,
               "grpc.health.v1 answers without the token (for probes); --no-open-health: it needs the token too "
               "(reflection always does when a token is set)");
  app.add_option("--drain-timeout-s", drain_timeout_s, "how long a drain waits for in-flight work (seconds)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  app.add_option("--resume-hold-s", resume_hold_s,
                 "hold the bytes of a broken push that has an upload_id this long, for the client to resume it "
                 "(0: not held; docs/service.md \"Resumable pushes\")")
      ->check(CLI::Range(0, 86400));
  app.add_option("--push-idle-timeout-s", push_idle_s,
                 "cancel a push stream that receives nothing this long (seconds; 0: never)")
      ->check(CLI::Range(0, 86400));
  app.add_option("--keepalive-s", keepalive_s,
                 "ping a connection idle this long and close it when no answer comes within 20 s (seconds; 0: no pings)")
      ->check(CLI::Range(0, 86400));
  bool use_mpi = false;
  app.add_flag("--mpi", use_mpi,
               "run as one rank of `mpirun -n N vopt-server --mpi`: rank 0 serves every call over the MPI engine, "
               "rank r listens on PORT+r and takes pushes of the brick it holds (docs/service.md \"MPI service\")");
  app.add_option("--log-level", log_level, "log level")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Fail(std::string(e.what()) + " (vopt-server --help lists every option)");
  }
  opt.engine = vopt::engine::ParseEngineKind(engine_name).value();
  if (!ParseBytes(max_volume_bytes, &opt.max_volume_bytes)) {
    return Fail("--max-volume-bytes value '" + vopt::engine::Printable(max_volume_bytes) + "' invalid: expected bytes, e.g. 4294967296 or 4G");
  }
  if (!ParseBytes(max_resident_bytes, &opt.max_resident_bytes)) {
    return Fail("--max-resident-bytes value '" + vopt::engine::Printable(max_resident_bytes) + "' invalid: expected bytes, e.g. 68719476736 or 64G");
  }
  opt.drain_timeout = std::chrono::seconds(drain_timeout_s);
  opt.resume_hold = std::chrono::seconds(resume_hold_s);
  opt.push_idle_timeout = std::chrono::seconds(push_idle_s);
  opt.keepalive_time = std::chrono::seconds(keepalive_s);
  const auto level = spdlog::level::from_str(log_level);
  if (level == spdlog::level::off && log_level != "off") return Fail("--log-level value '" + vopt::engine::Printable(log_level) + "' unknown");
  spdlog::set_level(level);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e%z level=%l %v");
  if (!token_file.empty()) {
    if (!ReadFile(token_file, &opt.auth_token)) return Fail("cannot read --auth-token-file " + token_file);
    while (!opt.auth_token.empty() && std::isspace(static_cast<unsigned char>(opt.auth_token.back()))) opt.auth_token.pop_back();
    if (opt.auth_token.empty()) return Fail("--auth-token-file " + token_file + " is empty");
  }
  if (!acl_file.empty()) {
    if (!token_file.empty()) {
      return Fail("--acl and --auth-token-file: give one (the ACL lists every accepted token; give an admin token a "
                  "'* all' line)");
    }
    if (!ReadFile(acl_file, &opt.acl_text)) return Fail("cannot read --acl " + acl_file);
    opt.acl_source = acl_file;
    if (opt.acl_text.empty()) return Fail("--acl " + acl_file + " is empty");
  }
  if (!tls_cert.empty() || !tls_key.empty()) {
    if (tls_cert.empty() || tls_key.empty()) return Fail("--tls-cert and --tls-key go together");
    if (!ReadFile(tls_cert, &opt.tls_cert_pem)) return Fail("cannot read --tls-cert " + tls_cert);
    if (!ReadFile(tls_key, &opt.tls_key_pem)) return Fail("cannot read --tls-key " + tls_key);
  }
  if (!tls_client_ca.empty()) {
    if (tls_cert.empty()) return Fail("--tls-client-ca needs TLS: give --tls-cert and --tls-key too");
    if (!ReadFile(tls_client_ca, &opt.tls_client_ca_pem) || opt.tls_client_ca_pem.empty()) {
      return Fail("cannot read --tls-client-ca " + tls_client_ca);
    }
  }

  if (use_mpi) {
    if (engine_name == "cuda") return Fail("--engine cuda cannot be used with --mpi (the MPI service's ranks march on the CPU)");
    if (!opt.state_dir.empty()) return Fail("--state-dir cannot be used with --mpi (a timestep's bricks are never whole on one node)");
    if (opt.engine_options.threads != 0) return Fail("--engine-threads cannot be used with --mpi (one thread marches per rank: ranks are the parallelism)");
    if (opt.listen.rfind("unix:", 0) == 0) return Fail("--listen unix:PATH cannot be used with --mpi: give HOST:PORT (rank r listens on PORT+r)");
#ifndef VOPT_HAVE_MPI
    return Fail("--mpi: this vopt-server was built without MPI (install libopenmpi-dev and configure with -DVOPT_ENABLE_MPI=ON)");
#endif
  }

  // Signals go to one thread (blocked everywhere else, before gRPC starts
  // its threads).
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  signal(SIGPIPE, SIG_IGN);
#ifdef VOPT_HAVE_MPI
  if (use_mpi) return RunMpi(opt, port_file, argc, argv, sigs);
#endif

  auto server = vopt::server::Server::Start(opt);
  if (!server.ok()) return Fail(server.status().ToString());
  if (!port_file.empty()) WritePortFile(port_file, (*server)->address() + "\n");
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&sigs, &sig);
    spdlog::info("event=signal signal={}", sig == SIGTERM ? "SIGTERM" : "SIGINT");
    (*server)->Drain();
  });
  (*server)->Wait();
  signal_thread.join();
  return 0;
}
