// Certificates for the TLS tests, made at run time with the openssl CLI,
// and a loopback server's options serving TLS with them.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "service_fixtures.h"

namespace vopt::testing {

// Certificates made at run time with the openssl CLI in a fresh directory:
// ca (a CA), server (signed by ca, for localhost and 127.0.0.1), client
// (signed by ca), other-ca and other-client (signed by other-ca). Each as
// NAME.pem and NAME.key. Empty when openssl is missing.
struct TestCerts {
  std::filesystem::path dir;
  std::string Pem(const std::string& name) const { return (dir / (name + ".pem")).string(); }
  std::string Key(const std::string& name) const { return (dir / (name + ".key")).string(); }
  ~TestCerts() {
    if (!dir.empty()) std::filesystem::remove_all(dir);
  }
};

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::unique_ptr<TestCerts> MakeTestCerts() {
  auto certs = std::make_unique<TestCerts>();
  certs->dir = std::filesystem::temp_directory_path() / ("vopt_tls_" + std::to_string(::getpid()));
  std::filesystem::create_directories(certs->dir);
  const std::string d = certs->dir.string() + "/";
  {
    std::ofstream ext(d + "server.ext");
    ext << "subjectAltName=DNS:localhost,IP:127.0.0.1\n";
  }
  const std::string q = " > /dev/null 2>&1";
  const std::string ec = " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  auto ca = [&](const std::string& n) {
    return "openssl req -x509" + ec + " -days 1 -subj /CN=" + n + " -keyout " + d + n + ".key -out " + d + n + ".pem" + q;
  };
  auto leaf = [&](const std::string& n, const std::string& cn, const std::string& by, const std::string& extra,
                  int serial) {
    return "openssl req" + ec + " -subj /CN=" + cn + " -keyout " + d + n + ".key -out " + d + n + ".csr" + q +
           " && openssl x509 -req -days 1 -in " + d + n + ".csr -CA " + d + by + ".pem -CAkey " + d + by +
           ".key -set_serial " + std::to_string(serial) + extra + " -out " + d + n + ".pem" + q;
  };
  const std::string cmd = ca("ca") + " && " + ca("other-ca") + " && " +
                          leaf("server", "localhost", "ca", " -extfile " + d + "server.ext", 2) + " && " +
                          leaf("client", "vopt-test-client", "ca", "", 3) + " && " +
                          leaf("other-client", "vopt-test-client", "other-ca", "", 4);
  if (std::system(cmd.c_str()) != 0) return nullptr;
  return certs;
}

inline vopt::server::ServerOptions TlsOptions(const TestCerts& certs) {
  vopt::server::ServerOptions o = LoopbackOptions();
  o.tls_cert_pem = Slurp(certs.Pem("server"));
  o.tls_key_pem = Slurp(certs.Key("server"));
  return o;
}

}  // namespace vopt::testing
