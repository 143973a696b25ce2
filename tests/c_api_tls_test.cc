// TLS and mutual TLS through the C API (vopt_connect_tls), against an
// in-process server with certificates made at run time by the openssl CLI
// (tests/tls_certs.h, as ServiceTest.MutualTls); and the scene options'
// binning and sample offset, over plaintext.
#include <gtest/gtest.h>

#include <string>

#include "service_fixtures.h"
#include "tls_certs.h"
#include "vopt/client/c_api.h"

namespace {

using vopt::testing::Connect;
using vopt::testing::MakeTestCerts;
using vopt::testing::Slurp;
using vopt::testing::StartServer;
using vopt::testing::TestCerts;
using vopt::testing::TlsOptions;

constexpr int kUnavailable = 14;

std::string LastError(const vopt_client* c) { return vopt_last_error(c); }

// One call that needs the server: the scene does not exist, so a served
// client gets NOT_FOUND (5), a refused handshake UNAVAILABLE (14).
int Probe(vopt_client* c) {
  double mi = 0;
  return vopt_evaluate(c, "no-such-scene", 0.1, 0.2, &mi);
}

TEST(CApiTest, SceneOptionsCarryBinningAndSampleOffset) {
  auto server = StartServer();
  ASSERT_TRUE(server);
  const std::string address = server->address();
  vopt_client* c = vopt_connect(address.c_str(), nullptr);
  ASSERT_NE(c, nullptr) << LastError(nullptr);
  vopt_scene_options o;
  vopt_scene_options_init(&o);
  EXPECT_EQ(o.binning, VOPT_BINNING_NEAREST);
  EXPECT_EQ(o.sample_offset, VOPT_SAMPLE_OFFSET_CENTRE);
  o.width = o.height = 16;
  o.binning = VOPT_BINNING_LINEAR;
  o.sample_offset = VOPT_SAMPLE_OFFSET_R2;
  ASSERT_EQ(vopt_create_scene(c, "lin", &o, 0), 0) << LastError(c);
  auto info = Connect(*server)->GetScene("lin");
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->settings.metric.binning, vopt::engine::Binning::kLinear);
  EXPECT_EQ(info->settings.metric.sample_offset, vopt::engine::SampleOffset::kR2);
  EXPECT_EQ(info->settings.metric.estimator, vopt::engine::Estimator::kPlugin);  // AUTO, as in effect
  o.binning = 5;
  EXPECT_EQ(vopt_create_scene(c, "bad", &o, 0), 3);
  EXPECT_NE(LastError(c).find("binning 5 unknown: expected VOPT_BINNING_NEAREST (0) or VOPT_BINNING_LINEAR (1)"),
            std::string::npos) << LastError(c);
  o.binning = VOPT_BINNING_LINEAR;
  o.sample_offset = -1;
  EXPECT_EQ(vopt_create_scene(c, "bad", &o, 0), 3);
  EXPECT_NE(LastError(c).find("sample_offset -1 unknown"), std::string::npos) << LastError(c);
  EXPECT_NE(LastError(c).find("VOPT_SAMPLE_OFFSET_R2"), std::string::npos) << LastError(c);
  vopt_close(c);
  server->Drain();
}

TEST(CApiTlsTest, ServerTls) {
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  auto server = StartServer(TlsOptions(*certs));
  ASSERT_TRUE(server);
  const std::string address = server->address();
  vopt_client* c = vopt_connect_tls(address.c_str(), nullptr, certs->Pem("ca").c_str(), nullptr, nullptr);
  ASSERT_NE(c, nullptr) << LastError(nullptr);
  EXPECT_EQ(Probe(c), 5) << LastError(c);
  vopt_close(c);
  // Plaintext against TLS (vopt_connect, and vopt_connect_tls without a CA).
  for (vopt_client* plain : {vopt_connect(address.c_str(), nullptr),
                             vopt_connect_tls(address.c_str(), nullptr, "", nullptr, nullptr)}) {
    ASSERT_NE(plain, nullptr) << LastError(nullptr);
    EXPECT_EQ(Probe(plain), kUnavailable) << LastError(plain);
    vopt_close(plain);
  }
  server->Drain();
}

TEST(CApiTlsTest, MutualTls) {
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  vopt::server::ServerOptions o = TlsOptions(*certs);
  o.tls_client_ca_pem = Slurp(certs->Pem("ca"));
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  const std::string address = server->address();
  const std::string ca = certs->Pem("ca");
  vopt_client* good =
      vopt_connect_tls(address.c_str(), nullptr, ca.c_str(), certs->Pem("client").c_str(), certs->Key("client").c_str());
  ASSERT_NE(good, nullptr) << LastError(nullptr);
  EXPECT_EQ(Probe(good), 5) << LastError(good);  // served
  // No certificate, another CA's, and a self-signed one: refused in the
  // handshake, seen at the first call.
  vopt_client* none = vopt_connect_tls(address.c_str(), nullptr, ca.c_str(), nullptr, nullptr);
  ASSERT_NE(none, nullptr) << LastError(nullptr);
  EXPECT_EQ(Probe(none), kUnavailable) << LastError(none);
  vopt_close(none);
  for (const char* name : {"other-client", "other-ca"}) {
    vopt_client* bad =
        vopt_connect_tls(address.c_str(), nullptr, ca.c_str(), certs->Pem(name).c_str(), certs->Key(name).c_str());
    ASSERT_NE(bad, nullptr) << LastError(nullptr);
    EXPECT_EQ(Probe(bad), kUnavailable) << name << ": " << LastError(bad);
    vopt_close(bad);
  }
  EXPECT_EQ(Probe(good), 5) << LastError(good);  // refusals leave the server serving
  vopt_close(good);
  server->Drain();
}

TEST(CApiTlsTest, ArgumentsChecked) {
  const char* address = "127.0.0.1:1";
  EXPECT_EQ(vopt_connect_tls(address, nullptr, "/nonexistent/ca.pem", "/nonexistent/client.pem", nullptr), nullptr);
  EXPECT_EQ(LastError(nullptr), "vopt_connect_tls: cert_file and key_file go together (cert_file given alone)");
  EXPECT_EQ(vopt_connect_tls(address, nullptr, "/nonexistent/ca.pem", "", "/nonexistent/client.key"), nullptr);
  EXPECT_EQ(LastError(nullptr), "vopt_connect_tls: cert_file and key_file go together (key_file given alone)");
  EXPECT_EQ(vopt_connect_tls(address, nullptr, nullptr, "/nonexistent/client.pem", "/nonexistent/client.key"),
            nullptr);
  EXPECT_EQ(LastError(nullptr),
            "vopt_connect_tls: cert_file and key_file need ca_file (a client certificate is sent over TLS)");
  EXPECT_EQ(vopt_connect_tls(address, nullptr, "/nonexistent/ca.pem", nullptr, nullptr), nullptr);
  EXPECT_NE(LastError(nullptr).find("/nonexistent/ca.pem"), std::string::npos) << LastError(nullptr);
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  EXPECT_EQ(vopt_connect_tls(address, nullptr, certs->Pem("ca").c_str(), "/nonexistent/client.pem",
                             certs->Key("client").c_str()),
            nullptr);
  EXPECT_NE(LastError(nullptr).find("/nonexistent/client.pem"), std::string::npos) << LastError(nullptr);
  EXPECT_EQ(vopt_connect_tls(address, nullptr, certs->Pem("ca").c_str(), certs->Pem("client").c_str(),
                             "/nonexistent/client.key"),
            nullptr);
  EXPECT_NE(LastError(nullptr).find("/nonexistent/client.key"), std::string::npos) << LastError(nullptr);
}

}  // namespace
