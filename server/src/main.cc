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
#include "vopt/server/startup_checks.h"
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

// The flags' raw values (what is parsed, read or checked after CLI11).
struct Flags {
  std::string token_file, acl_file, tls_cert, tls_key, tls_client_ca, log_level = "info", port_file;
  std::string engine_name = "auto", max_volume_bytes, max_resident_bytes = "0";
  std::string max_staging_bytes = "0", max_client_staging_bytes = "0";
  int drain_timeout_s = 0, push_idle_s = 0, keepalive_s = 0, resume_hold_s = 0;
  bool use_mpi = false;
};

// Every flag, its help and its default (ServerOptions' own; docs/interface.md).
void AddFlags(CLI::App& app, vopt::server::ServerOptions& opt, Flags& f) {
  f.max_volume_bytes = std::to_string(opt.max_volume_bytes);
  f.drain_timeout_s = static_cast<int>(opt.drain_timeout.count() / 1000);
  f.push_idle_s = static_cast<int>(opt.push_idle_timeout.count() / 1000);
  f.keepalive_s = static_cast<int>(opt.keepalive_time.count() / 1000);
  f.resume_hold_s = static_cast<int>(opt.resume_hold.count() / 1000);
  app.add_option("--listen", opt.listen,
                 "HOST:PORT (port 0 picks one) or unix:PATH; beyond loopback it needs a token (--auth-token-file, "
                 "--acl) or mutual TLS (--tls-client-ca), or --insecure-open");
  app.add_flag("--insecure-open", opt.insecure_open,
               "serve a --listen address beyond loopback without a token or mutual TLS (anyone who reaches it may "
               "push, delete and query)");
  app.add_option("--port-file", f.port_file, "write the address actually bound to this file once serving (--mpi: every rank's, one a line, in rank order)");
  app.add_option("--metrics-listen", opt.metrics_listen,
                 "serve Prometheus /metrics over plain HTTP, no auth, on HOST:PORT (e.g. 127.0.0.1:9464; "
                 "empty: off)");
  app.add_option("--engine", f.engine_name, "engine (auto: CUDA if a device is present, else CPU)")
      ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
  app.add_option("--engine-threads", opt.engine_options.threads, "CPU engine threads (0: one per core)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  app.add_option("--max-volume-bytes", f.max_volume_bytes, "largest pushed timestep, raw and as float (e.g. 4G, 512M)");
  app.add_option("--max-resident-bytes", f.max_resident_bytes,
                 "every scene's resident timesteps together; a push past it is refused (e.g. 64G; 0: 90% of the "
                 "device's memory on CUDA, 80% of the host's on the CPU)");
  app.add_option("--max-staging-bytes", f.max_staging_bytes,
                 "staging of every push in progress together, reserved at each push's header; past it a push is "
                 "refused RESOURCE_EXHAUSTED (e.g. 16G; 0: the larger of 2 x --max-volume-bytes and 1G)");
  app.add_option("--max-client-staging-bytes", f.max_client_staging_bytes,
                 "one client's share of --max-staging-bytes (client: the --acl token, else the peer's host; 0: half "
                 "of --max-staging-bytes)");
  app.add_option("--state-dir", opt.state_dir,
                 "keep every scene's config and current timestep in DIR (created if missing): each written, "
                 "fsynced and renamed before the call is acknowledged, reloaded and CRC-checked at start (health "
                 "NOT_SERVING until done); a push not yet acknowledged is lost (docs/service.md \"Durable state\")");
  app.add_option("--max-scenes", opt.max_scenes, "scenes held at once")->check(CLI::Range(1, std::numeric_limits<int>::max()));
  app.add_option("--max-concurrent-queries", opt.max_concurrent_queries,
                 "queries waiting or running at once, every client together; beyond it RESOURCE_EXHAUSTED, except "
                 "for a client with none in")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  app.add_option("--max-client-queries", opt.max_client_queries,
                 "one client's queries waiting or running at once (client: the --acl token, else the peer's host); "
                 "beyond it RESOURCE_EXHAUSTED (0: half of --max-concurrent-queries, at least 1)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  app.add_option("--auth-token-file", f.token_file, "bearer token every call must carry");
  app.add_option("--acl", f.acl_file,
                 "per-scene access: lines 'SHA256-OF-TOKEN SCENE-PATTERN ACTIONS' (pattern NAME, PREFIX* or *; "
                 "actions push,query,delete or all); its tokens are the accepted ones (not with --auth-token-file)");
  app.add_option("--tls-cert", f.tls_cert, "TLS certificate (PEM), with --tls-key");
  app.add_option("--tls-key", f.tls_key, "TLS private key (PEM), with --tls-cert");
  app.add_option("--tls-client-ca", f.tls_client_ca,
                 "mutual TLS: every client must present a certificate signed by this CA (PEM); needs --tls-cert");
  app.add_flag("--open-health,!--no-open-health", opt.open_health,
               "grpc.health.v1 answers without the token (for probes); --no-open-health: it needs the token too "
               "(reflection always does when a token is set)");
  app.add_option("--drain-timeout-s", f.drain_timeout_s, "how long a drain waits for in-flight work (seconds)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  app.add_option("--resume-hold-s", f.resume_hold_s,
                 "hold the bytes of a broken push that has an upload_id this long, for the client to resume it "
                 "(0: not held; docs/service.md \"Resumable pushes\")")
      ->check(CLI::Range(0, 86400));
  app.add_option("--push-idle-timeout-s", f.push_idle_s,
                 "cancel a push stream that receives nothing this long, its staging freed (seconds; 0: never)")
      ->check(CLI::Range(0, 86400));
  app.add_option("--keepalive-s", f.keepalive_s,
                 "ping a connection idle this long and close it when no answer comes within 20 s (seconds; 0: no pings)")
      ->check(CLI::Range(0, 86400));
  app.add_flag("--mpi", f.use_mpi,
               "run as one rank of `mpirun -n N vopt-server --mpi`: rank 0 serves every call over the MPI engine, "
               "rank r listens on PORT+r and takes pushes of the brick it holds (docs/service.md \"MPI service\")");
  app.add_option("--log-level", f.log_level, "log level")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
}

// A size flag's value into *out; false (and *error) when it is no size.
bool SizeFlag(const std::string& flag, const std::string& value, const char* example, uint64_t* out,
              std::string* error) {
  if (ParseBytes(value, out)) return true;
  *error = flag + " value '" + vopt::engine::Printable(value) + "' invalid: expected bytes, e.g. " + example;
  return false;
}

// The numbers, the log level and the files the flags name into opt; an
// error message (empty: fine).
std::string ApplyFlags(const Flags& f, vopt::server::ServerOptions& opt) {
  using vopt::server::PemKind;
  opt.engine = vopt::engine::ParseEngineKind(f.engine_name).value();
  std::string e;
  if (!SizeFlag("--max-volume-bytes", f.max_volume_bytes, "4294967296 or 4G", &opt.max_volume_bytes, &e) ||
      !SizeFlag("--max-resident-bytes", f.max_resident_bytes, "68719476736 or 64G", &opt.max_resident_bytes, &e) ||
      !SizeFlag("--max-staging-bytes", f.max_staging_bytes, "17179869184 or 16G", &opt.max_staging_bytes, &e) ||
      !SizeFlag("--max-client-staging-bytes", f.max_client_staging_bytes, "8589934592 or 8G",
                &opt.max_client_staging_bytes, &e)) {
    return e;
  }
  opt.drain_timeout = std::chrono::seconds(f.drain_timeout_s);
  opt.resume_hold = std::chrono::seconds(f.resume_hold_s);
  opt.push_idle_timeout = std::chrono::seconds(f.push_idle_s);
  opt.keepalive_time = std::chrono::seconds(f.keepalive_s);
  const auto level = spdlog::level::from_str(f.log_level);
  if (level == spdlog::level::off && f.log_level != "off") return "--log-level value '" + vopt::engine::Printable(f.log_level) + "' unknown";
  spdlog::set_level(level);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e%z level=%l %v");
  if (!f.token_file.empty()) {
    if (!ReadFile(f.token_file, &opt.auth_token)) return "cannot read --auth-token-file " + f.token_file;
    while (!opt.auth_token.empty() && std::isspace(static_cast<unsigned char>(opt.auth_token.back()))) opt.auth_token.pop_back();
    if (opt.auth_token.empty()) return "--auth-token-file " + f.token_file + " is empty";
  }
  if (!f.acl_file.empty()) {
    if (!f.token_file.empty()) {
      return "--acl and --auth-token-file: give one (the ACL lists every accepted token; give an admin token a "
             "'* all' line)";
    }
    if (!ReadFile(f.acl_file, &opt.acl_text)) return "cannot read --acl " + f.acl_file;
    opt.acl_source = f.acl_file;
    if (opt.acl_text.empty()) return "--acl " + f.acl_file + " is empty";
  }
  if (!f.tls_cert.empty() || !f.tls_key.empty()) {
    if (f.tls_cert.empty() || f.tls_key.empty()) return "--tls-cert and --tls-key go together";
    if (auto s = ReadPemFile("--tls-cert", f.tls_cert, PemKind::kCertificate, &opt.tls_cert_pem); !s.ok()) return s.message();
    if (auto s = ReadPemFile("--tls-key", f.tls_key, PemKind::kPrivateKey, &opt.tls_key_pem); !s.ok()) return s.message();
  }
  if (!f.tls_client_ca.empty()) {
    if (f.tls_cert.empty()) return "--tls-client-ca needs TLS: give --tls-cert and --tls-key too";
    if (auto s = ReadPemFile("--tls-client-ca", f.tls_client_ca, PemKind::kCertificate, &opt.tls_client_ca_pem);
        !s.ok()) {
      return s.message();
    }
  }
  return "";
}

// --mpi's exclusions; an error message (empty: fine).
std::string CheckMpiFlags(const Flags& f, const vopt::server::ServerOptions& opt) {
  if (!f.use_mpi) return "";
  if (f.engine_name == "cuda") return "--engine cuda cannot be used with --mpi (the MPI service's ranks march on the CPU)";
  if (!opt.state_dir.empty()) return "--state-dir cannot be used with --mpi (a timestep's bricks are never whole on one node)";
  if (opt.engine_options.threads != 0) return "--engine-threads cannot be used with --mpi (one thread marches per rank: ranks are the parallelism)";
  if (opt.listen.rfind("unix:", 0) == 0) return "--listen unix:PATH cannot be used with --mpi: give HOST:PORT (rank r listens on PORT+r)";
#ifndef VOPT_HAVE_MPI
  return "--mpi: this vopt-server was built without MPI (install libopenmpi-dev and configure with -DVOPT_ENABLE_MPI=ON)";
#endif
  return "";
}

// Signals go to one thread (blocked everywhere else, before gRPC starts
// its threads).
sigset_t BlockSignals() {
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  signal(SIGPIPE, SIG_IGN);
  return sigs;
}

// The plain server: serves until a signal drains it.
int RunPlain(const vopt::server::ServerOptions& opt, const std::string& port_file, sigset_t sigs) {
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

}  // namespace

int main(int argc, char** argv) {
  vopt::server::ServerOptions opt;
  Flags flags;
  CLI::App app{"vopt-server: keeps each scene's current timestep resident (on the GPU when there is one) and "
               "answers best-view queries over gRPC (vopt.v1). SIGTERM/SIGINT: health NOT_SERVING, in-flight work "
               "finished, then stop."};
  app.name("vopt-server");
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version", std::string("vopt-server ") + VOPT_VERSION + " (cuda engine " +
                                        (vopt::engine::CudaCompiledIn() ? "built in" : "not built") + ")");
  AddFlags(app, opt, flags);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Fail(std::string(e.what()) + " (vopt-server --help lists every option)");
  }
  if (std::string e = ApplyFlags(flags, opt); !e.empty()) return Fail(e);
  if (std::string e = CheckMpiFlags(flags, opt); !e.empty()) return Fail(e);
  const sigset_t sigs = BlockSignals();
#ifdef VOPT_HAVE_MPI
  if (flags.use_mpi) return RunMpi(opt, flags.port_file, argc, argv, sigs);
#endif
  return RunPlain(opt, flags.port_file, sigs);
}
