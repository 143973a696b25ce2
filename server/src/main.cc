// vopt-server: flags (docs/interface.md), logging, signals; the rest is
// vopt_server_lib.
#include <signal.h>
#include <spdlog/spdlog.h>

#include <charconv>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "vopt/server/server.h"

namespace {

const char* kUsage =
    "usage: vopt-server [--listen ADDR] [--engine auto|cpu|cuda] [--engine-threads N]\n"
    "                   [--max-volume-bytes N] [--max-scenes N] [--max-concurrent-queries N]\n"
    "                   [--auth-token-file FILE] [--tls-cert FILE --tls-key FILE]\n"
    "                   [--drain-timeout-s S] [--log-level trace|debug|info|warn|error|off]\n"
    "  --listen ADDR   HOST:PORT (default 127.0.0.1:50051; port 0 picks one) or unix:PATH\n"
    "  --port-file F   write the address actually bound to F once serving\n"
    "SIGTERM/SIGINT: health NOT_SERVING, in-flight work finished, then stop.\n";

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
  *out = v * mul;
  return true;
}

bool ParseInt(const std::string& s, int* out) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

int Fail(const std::string& m) {
  std::fprintf(stderr, "vopt-server: %s\n", m.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  vopt::server::ServerOptions opt;
  std::string token_file, tls_cert, tls_key, log_level = "info", port_file;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i], v;
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a.rfind("--", 0) != 0) return Fail("unexpected argument '" + a + "'\n" + kUsage);
    const auto eq = a.find('=');
    if (eq != std::string::npos) {
      v = a.substr(eq + 1);
      a = a.substr(0, eq);
    } else {
      if (i + 1 >= argc) return Fail("option " + a + " needs a value");
      v = argv[++i];
    }
    if (a == "--listen") {
      opt.listen = v;
    } else if (a == "--engine") {
      auto k = vopt::engine::ParseEngineKind(v);
      if (!k.ok()) return Fail("--engine: " + k.status().message());
      opt.engine = *k;
    } else if (a == "--engine-threads") {
      if (!ParseInt(v, &opt.engine_options.threads) || opt.engine_options.threads < 0) {
        return Fail("--engine-threads value '" + v + "' invalid: expected an integer >= 0");
      }
    } else if (a == "--max-volume-bytes") {
      if (!ParseBytes(v, &opt.max_volume_bytes)) return Fail("--max-volume-bytes value '" + v + "' invalid: expected bytes, e.g. 4294967296 or 4G");
    } else if (a == "--max-scenes") {
      if (!ParseInt(v, &opt.max_scenes) || opt.max_scenes < 1) return Fail("--max-scenes value '" + v + "' invalid: expected an integer >= 1");
    } else if (a == "--max-concurrent-queries") {
      if (!ParseInt(v, &opt.max_concurrent_queries) || opt.max_concurrent_queries < 1) {
        return Fail("--max-concurrent-queries value '" + v + "' invalid: expected an integer >= 1");
      }
    } else if (a == "--auth-token-file") {
      token_file = v;
    } else if (a == "--tls-cert") {
      tls_cert = v;
    } else if (a == "--tls-key") {
      tls_key = v;
    } else if (a == "--log-level") {
      log_level = v;
    } else if (a == "--port-file") {
      port_file = v;
    } else if (a == "--drain-timeout-s") {
      int s = 0;
      if (!ParseInt(v, &s) || s < 0) return Fail("--drain-timeout-s value '" + v + "' invalid");
      opt.drain_timeout = std::chrono::seconds(s);
    } else {
      return Fail("unknown option " + a + "\n" + kUsage);
    }
  }
  const auto level = spdlog::level::from_str(log_level);
  if (level == spdlog::level::off && log_level != "off") return Fail("--log-level value '" + log_level + "' unknown");
  spdlog::set_level(level);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e%z level=%l %v");
  if (!token_file.empty()) {
    if (!ReadFile(token_file, &opt.auth_token)) return Fail("cannot read --auth-token-file " + token_file);
    while (!opt.auth_token.empty() && std::isspace(static_cast<unsigned char>(opt.auth_token.back()))) opt.auth_token.pop_back();
    if (opt.auth_token.empty()) return Fail("--auth-token-file " + token_file + " is empty");
  }
  if (!tls_cert.empty() || !tls_key.empty()) {
    if (tls_cert.empty() || tls_key.empty()) return Fail("--tls-cert and --tls-key go together");
    if (!ReadFile(tls_cert, &opt.tls_cert_pem)) return Fail("cannot read --tls-cert " + tls_cert);
    if (!ReadFile(tls_key, &opt.tls_key_pem)) return Fail("cannot read --tls-key " + tls_key);
  }

  // Signals go to one thread (blocked everywhere else, before gRPC starts
  // its threads).
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  signal(SIGPIPE, SIG_IGN);

  auto server = vopt::server::Server::Start(opt);
  if (!server.ok()) return Fail(server.status().ToString());
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    {
      std::ofstream out(tmp);
      out << (*server)->address() << "\n";
    }
    std::rename(tmp.c_str(), port_file.c_str());
  }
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
