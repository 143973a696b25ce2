// TLS and mutual TLS through the C API (vopt_connect_tls), against an
// in-process server with certificates made at run time by the openssl CLI
// (tests/tls_certs.h, as ServiceTest.MutualTls); and the scene options'
// binning and sample offset, over plaintext.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "service_fixtures.h"
#include "test_util.h"
#include "tls_certs.h"
#include "vopt/engine/io.h"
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

// A plaintext client of an in-process server, and the scene options'
// defaults (vopt_scene_options_init).
struct Plain {
  std::unique_ptr<vopt::server::Server> server = StartServer();
  vopt_client* c = server ? vopt_connect(server->address().c_str(), nullptr) : nullptr;
  vopt_scene_options o = Defaults();
  static vopt_scene_options Defaults() {
    vopt_scene_options d;
    vopt_scene_options_init(&d);
    return d;
  }
};

TEST(CApiTest, SceneOptionsCarryBinningAndSampleOffset) {
  Plain p;
  ASSERT_TRUE(p.server);
  ASSERT_NE(p.c, nullptr) << LastError(nullptr);
  auto& server = p.server;
  vopt_client* c = p.c;
  vopt_scene_options& o = p.o;
  EXPECT_EQ(o.binning, VOPT_BINNING_LINEAR);  // the engine's defaults
  EXPECT_EQ(o.sample_offset, VOPT_SAMPLE_OFFSET_R2);
  o.width = o.height = 16;
  ASSERT_EQ(vopt_create_scene(c, "lin", &o, 0), 0) << LastError(c);
  o.binning = VOPT_BINNING_NEAREST;  // the paper's, one option away
  o.sample_offset = VOPT_SAMPLE_OFFSET_CENTRE;
  ASSERT_EQ(vopt_create_scene(c, "paper", &o, 0), 0) << LastError(c);
  auto info = Connect(*server)->GetScene("lin");
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->settings.metric.binning, vopt::engine::Binning::kLinear);
  EXPECT_EQ(info->settings.metric.sample_offset, vopt::engine::SampleOffset::kR2);
  EXPECT_EQ(info->settings.metric.estimator, vopt::engine::Estimator::kPlugin);  // AUTO, as in effect
  auto paper = Connect(*server)->GetScene("paper");
  ASSERT_TRUE(paper.ok()) << paper.status().ToString();
  EXPECT_EQ(paper->settings.metric.binning, vopt::engine::Binning::kNearest);
  EXPECT_EQ(paper->settings.metric.sample_offset, vopt::engine::SampleOffset::kCentre);
  EXPECT_EQ(paper->settings.metric.estimator, vopt::engine::Estimator::kMillerMadow);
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

// How sure a best-view answer is (docs/spec.md §6), through the C API:
// vopt_best_view_confidence fills noise_bits (> 0 on a real volume) and the
// margin with has_margin 1 after a search with a scan; the scene's latest
// pose (that search, recorded) carries the same values; NULL outputs are
// allowed, and the older calls still answer.
TEST(CApiTest, BestViewSaysHowSureTheAnswerIs) {
  Plain p;
  ASSERT_TRUE(p.server);
  ASSERT_NE(p.c, nullptr) << LastError(nullptr);
  auto& server = p.server;
  vopt_client* c = p.c;
  vopt_scene_options& o = p.o;
  o.width = o.height = 24;
  o.value_bins = 64;
  o.coarse_views = 16;
  o.starts = 1;
  o.max_evals = 12;
  o.auto_best_view = 0;  // the latest pose is the explicit query's
  ASSERT_EQ(vopt_create_scene(c, "iron", &o, 0), 0) << LastError(c);
  auto vol = vopt::engine::ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
  ASSERT_TRUE(vol.ok()) << vol.status().ToString();
  ASSERT_EQ(vopt_push(c, "iron", 5, vol->data.data(), VOPT_F32, vol->nx, vol->ny, vol->nz, vol->sx, vol->sy, vol->sz),
            0)
      << LastError(c);
  double theta = 0, phi = 0, mi = 0;
  vopt_confidence sure;
  sure.noise_bits = -1;
  sure.margin_bits = -1;
  sure.has_margin = -1;
  ASSERT_EQ(vopt_best_view_confidence(c, "iron", &theta, &phi, &mi, nullptr, &sure), 0) << LastError(c);
  EXPECT_GT(mi, 0.0);
  EXPECT_GT(sure.noise_bits, 0.0);
  EXPECT_EQ(sure.has_margin, 1);
  EXPECT_GE(sure.margin_bits, 0.0);  // the answer is the best view evaluated
  int64_t step = -1;
  double ltheta = 0, lphi = 0, lmi = 0;
  vopt_confidence latest;
  ASSERT_EQ(vopt_latest_pose_confidence(c, "iron", &step, &ltheta, &lphi, &lmi, nullptr, &latest), 0)
      << LastError(c);
  EXPECT_EQ(step, 5);
  EXPECT_EQ(ltheta, theta);
  EXPECT_EQ(lphi, phi);
  EXPECT_EQ(latest.noise_bits, sure.noise_bits);
  EXPECT_EQ(latest.margin_bits, sure.margin_bits);
  EXPECT_EQ(latest.has_margin, sure.has_margin);
  EXPECT_EQ(vopt_best_view_confidence(c, "iron", nullptr, nullptr, nullptr, nullptr, nullptr), 0) << LastError(c);
  EXPECT_EQ(vopt_best_view(c, "iron", &theta, &phi, &mi), 0) << LastError(c);
  EXPECT_EQ(vopt_best_view_confidence(c, "no-such-scene", &theta, &phi, &mi, nullptr, &sure), 5);
  EXPECT_EQ(vopt_latest_pose_confidence(nullptr, "iron", &step, &ltheta, &lphi, &lmi, nullptr, &latest), 3);
  vopt_close(c);
  server->Drain();
}

// Steps never go backwards: a lower step is refused naming both, unless
// pushed with vopt_push_replace, which replaces the scene's timestep.
TEST(CApiTest, ALowerStepIsRefusedUnlessItReplaces) {
  Plain p;
  ASSERT_TRUE(p.server);
  ASSERT_NE(p.c, nullptr) << LastError(nullptr);
  vopt_client* c = p.c;
  p.o.width = p.o.height = 16;
  p.o.auto_best_view = 0;
  ASSERT_EQ(vopt_create_scene(c, "rerun", &p.o, 0), 0) << LastError(c);
  std::vector<float> field(8 * 8 * 8);
  for (size_t i = 0; i < field.size(); ++i) field[i] = static_cast<float>(i % 7);
  ASSERT_EQ(vopt_push(c, "rerun", 5, field.data(), VOPT_F32, 8, 8, 8, 1, 1, 1), 0) << LastError(c);
  EXPECT_EQ(vopt_push(c, "rerun", 3, field.data(), VOPT_F32, 8, 8, 8, 1, 1, 1), 9);  // FAILED_PRECONDITION
  const std::string refused = LastError(c);
  EXPECT_NE(refused.find('3'), std::string::npos) << refused;
  EXPECT_NE(refused.find('5'), std::string::npos) << refused;
  ASSERT_EQ(vopt_push_replace(c, "rerun", 3, field.data(), VOPT_F32, 8, 8, 8, 1, 1, 1, 0, 0, 0), 0) << LastError(c);
  // The scene's latest step is now 3: 4 is accepted without replacing.
  EXPECT_EQ(vopt_push(c, "rerun", 4, field.data(), VOPT_F32, 8, 8, 8, 1, 1, 1), 0) << LastError(c);
  vopt_close(c);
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
