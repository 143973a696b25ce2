// Issue 36, "No client can take the server from the others", against the
// vopt-server executable (VOPT_SERVER_PATH; $VOPT_SERVER_UNDER_TEST
// overrides it, e.g. to check that these fail on an older build):
//  - an address beyond loopback needs a token, mutual TLS or --insecure-open;
//  - a malformed PEM is named (flag, path, what is wrong);
//  - a .step copied from another scene is skipped at restart;
//  - steps never go backwards unless the push says replace;
//  - header-only pushes take no memory, are bounded by the staging budget
//    and its per-client share, and end after the push idle timeout.
#include <gtest/gtest.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "scene_fixtures.h"
#include "server_process.h"
#include "service_fixtures.h"
#include "service_util.h"
#include "tls_certs.h"
#include "vopt/client/client.h"

namespace {

namespace fs = std::filesystem;
namespace pb = ::vopt::v1;
using Clock = std::chrono::steady_clock;
using vopt::testing::ServerProcess;

std::string ServerBinary() {
  const char* e = std::getenv("VOPT_SERVER_UNDER_TEST");
  return e != nullptr && *e != '\0' ? e : VOPT_SERVER_PATH;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// VmRSS of process `pid`, bytes.
uint64_t RssOf(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  }
  return 0;
}

class ServerSafetyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ = vopt::testing::MakeTempDir("vopt_safety_");
    ASSERT_NE(work_, "");
    log_ = work_ + "/server.log";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }

  // Starts the server with `args` (plus the CPU engine and a port file);
  // its address once serving, empty when it exited first.
  std::string Start(ServerProcess& p, std::vector<std::string> args) {
    fs::remove(work_ + "/address");
    args.insert(args.end(), {"--engine", "cpu", "--engine-threads", "2", "--port-file", work_ + "/address"});
    std::string error;
    if (!p.Start(ServerBinary(), args, log_, &error)) {
      ADD_FAILURE() << error;
      return "";
    }
    return p.WaitForAddress(work_ + "/address", std::chrono::seconds(20));
  }

  // Runs the server with `args`, expecting it to refuse to start: its exit
  // code (-1 when it served instead) and *log its output.
  int Refused(std::vector<std::string> args, std::string* log) {
    fs::remove(log_);
    ServerProcess p;
    const std::string address = Start(p, std::move(args));
    *log = ReadAll(log_);
    if (!address.empty()) return -1;
    return WIFEXITED(p.exit_status()) ? WEXITSTATUS(p.exit_status()) : -2;
  }

  std::unique_ptr<vopt::client::Client> Connect(const std::string& address, const std::string& token = "") {
    vopt::client::ClientOptions o;
    o.address = address;
    o.token = token;
    o.deadline = std::chrono::seconds(30);
    auto c = vopt::client::Client::Connect(o);
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    return c.ok() ? std::move(c).value() : nullptr;
  }

  std::string work_, log_;
};

// 1a. Beyond loopback without a token or mutual TLS: refused, naming the
// address and --insecure-open.
TEST_F(ServerSafetyTest, OpenListenNeedsTokenMtlsOrInsecureOpen) {
  std::string log;
  EXPECT_EQ(Refused({"--listen", "0.0.0.0:0"}, &log), 2) << log;
  EXPECT_NE(log.find("--insecure-open"), std::string::npos) << log;
  EXPECT_NE(log.find("'0.0.0.0:0'"), std::string::npos) << log;
  EXPECT_NE(log.find("token"), std::string::npos) << log;
  EXPECT_EQ(Refused({"--listen", "[::]:0"}, &log), 2) << log;

  const std::string token = work_ + "/token";
  std::ofstream(token) << "s3cret\n";
  for (const std::vector<std::string>& ok : std::vector<std::vector<std::string>>{
           {"--listen", "0.0.0.0:0", "--insecure-open"},
           {"--listen", "0.0.0.0:0", "--auth-token-file", token},
           {"--listen", "127.0.0.1:0"},
           {"--listen", "127.0.0.2:0"},
           {"--listen", "localhost:0"},
           {"--listen", "unix:" + work_ + "/sock"}}) {
    ServerProcess p;
    EXPECT_NE(Start(p, ok), "") << ok[1] << (ok.size() > 2 ? " " + ok[2] : "") << ": " << ReadAll(log_);
  }
}

// 1b. A malformed PEM: the flag, the path and what is wrong with it.
TEST_F(ServerSafetyTest, MalformedPemIsNamed) {
  auto certs = vopt::testing::MakeTestCerts();
  if (!certs) GTEST_SKIP() << "no openssl CLI";
  const std::string cert = certs->Pem("server"), key = certs->Key("server"), ca = certs->Pem("ca");
  {  // the good files serve
    ServerProcess p;
    ASSERT_NE(Start(p, {"--listen", "127.0.0.1:0", "--tls-cert", cert, "--tls-key", key, "--tls-client-ca", ca}), "")
        << ReadAll(log_);
  }
  const std::string pem = vopt::testing::Slurp(cert);
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = work_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  };
  const std::string garbled = write("garbled.pem", "-----BEGIN CERTIFICATE-----\nthis is not base64!\n-----END CERTIFICATE-----\n");
  const std::string truncated = write("truncated.pem", pem.substr(0, pem.size() / 2));
  const std::string empty = write("empty.pem", "");
  const std::string not_pem = write("not.pem", "hello\n");
  struct Case {
    std::vector<std::string> args;
    std::string flag, path, problem;
  };
  const std::vector<Case> cases = {
      {{"--tls-cert", garbled, "--tls-key", key}, "--tls-cert", garbled, "not base64"},
      {{"--tls-cert", truncated, "--tls-key", key}, "--tls-cert", truncated, "no END line"},
      {{"--tls-cert", empty, "--tls-key", key}, "--tls-cert", empty, "empty"},
      {{"--tls-cert", not_pem, "--tls-key", key}, "--tls-cert", not_pem, "not PEM"},
      {{"--tls-cert", cert, "--tls-key", cert}, "--tls-key", cert, "no PRIVATE KEY block"},
      {{"--tls-cert", key, "--tls-key", key}, "--tls-cert", key, "no CERTIFICATE block"},
      {{"--tls-cert", cert, "--tls-key", key, "--tls-client-ca", garbled}, "--tls-client-ca", garbled, "not base64"},
      {{"--tls-cert", cert, "--tls-key", work_ + "/missing.key"}, "--tls-key", work_ + "/missing.key", "cannot read"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"--listen", "127.0.0.1:0"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    std::string log;
    EXPECT_EQ(Refused(args, &log), 2) << c.flag << " " << c.path << ": " << log;
    EXPECT_NE(log.find(c.flag + " '" + c.path + "'"), std::string::npos) << log;
    EXPECT_NE(log.find(c.problem), std::string::npos) << "want '" << c.problem << "': " << log;
    EXPECT_EQ(log.find("address is in use"), std::string::npos) << log;
  }
}

// 1c. A .step copied from another scene is skipped at restart, the log
// naming the file and both scenes; the scene it came from still serves.
TEST_F(ServerSafetyTest, StepFileOfAnotherSceneIsSkipped) {
  const std::string state = work_ + "/state";
  const auto va = vopt::testing::TestVolume(16), vq = vopt::testing::TestVolume(12, 0.2f);
  {
    ServerProcess p;
    const std::string address = Start(p, {"--listen", "127.0.0.1:0", "--state-dir", state});
    ASSERT_NE(address, "") << ReadAll(log_);
    auto c = Connect(address);
    ASSERT_TRUE(c);
    ASSERT_TRUE(c->CreateScene("a", vopt::testing::SmallScene()).ok());
    ASSERT_TRUE(c->CreateScene("q", vopt::testing::SmallScene()).ok());
    vopt::testing::Push(*c, "a", 1, va);
    vopt::testing::Push(*c, "q", 7, vq);
  }  // SIGKILL: what was acknowledged is on disk
  fs::copy_file(state + "/q.step", state + "/a.step", fs::copy_options::overwrite_existing);
  ServerProcess p;
  const std::string address = Start(p, {"--listen", "127.0.0.1:0", "--state-dir", state});
  ASSERT_NE(address, "") << ReadAll(log_);
  auto c = Connect(address);
  ASSERT_TRUE(c);
  auto a = c->GetScene("a");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_FALSE(a->has_timestep && a->current.step == 7) << "scene a serves scene q's step 7";
  EXPECT_FALSE(a->has_timestep) << "step " << a->current.step;
  auto q = c->GetScene("q");
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_TRUE(q->has_timestep);
  EXPECT_EQ(q->current.step, 7);
  const std::string log = ReadAll(log_);
  EXPECT_NE(log.find("a.step"), std::string::npos) << log;
  EXPECT_NE(log.find("scene 'q'"), std::string::npos) << log;
  EXPECT_NE(log.find("expected scene 'a'"), std::string::npos) << log;
  vopt::testing::Push(*c, "a", 2, va);  // the scene takes pushes again
}

// 1c. A .step of the previous format (VOPTSTP1: no scene name) still loads.
TEST_F(ServerSafetyTest, PreviousStepFormatLoads) {
  const std::string state = work_ + "/state";
  {
    ServerProcess p;
    const std::string address = Start(p, {"--listen", "127.0.0.1:0", "--state-dir", state});
    ASSERT_NE(address, "") << ReadAll(log_);
    auto c = Connect(address);
    ASSERT_TRUE(c && c->CreateScene("old", vopt::testing::SmallScene()).ok());
  }
  const auto v = vopt::testing::TestVolume(10);
  std::string payload;
  auto put = [&](auto x) { payload.append(reinterpret_cast<const char*>(&x), sizeof x); };
  put(int64_t{41});                             // step
  put(int32_t{4});                              // dtype f32
  put(uint64_t{v.data.size() * 4});             // raw bytes
  put(uint8_t{0});                              // no CRC of the push
  put(uint32_t{0});
  put(int64_t{1700000000000});                  // received
  put(int32_t{v.nx}), put(int32_t{v.ny}), put(int32_t{v.nz});
  put(1.0f), put(1.0f), put(1.0f);
  put(0.0), put(0.0), put(0.0);
  put(uint64_t{v.data.size()});
  payload.append(reinterpret_cast<const char*>(v.data.data()), v.data.size() * 4);
  std::string file = "VOPTSTP1";
  const uint64_t length = payload.size();
  file.append(reinterpret_cast<const char*>(&length), sizeof length);
  file += payload;
  const uint32_t crc = vopt::Crc32c(file.data(), file.size());
  file.append(reinterpret_cast<const char*>(&crc), sizeof crc);
  std::ofstream(state + "/old.step", std::ios::binary) << file;

  ServerProcess p;
  const std::string address = Start(p, {"--listen", "127.0.0.1:0", "--state-dir", state});
  ASSERT_NE(address, "") << ReadAll(log_);
  auto c = Connect(address);
  ASSERT_TRUE(c);
  auto s = c->GetScene("old");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_TRUE(s->has_timestep) << ReadAll(log_);
  EXPECT_EQ(s->current.step, 41);
}

// 1d. Steps never go backwards per scene, unless the push says replace.
TEST_F(ServerSafetyTest, StepsDoNotGoBackwardsUnlessReplace) {
  ServerProcess p;
  const std::string address = Start(p, {"--listen", "127.0.0.1:0"});
  ASSERT_NE(address, "") << ReadAll(log_);
  auto c = Connect(address);
  ASSERT_TRUE(c && c->CreateScene("s", vopt::testing::SmallScene()).ok());
  const auto v = vopt::testing::TestVolume(12), w = vopt::testing::TestVolume(12, 0.1f);
  const vopt::client::Dims dims{v.nx, v.ny, v.nz};
  auto push = [&](int64_t step, const vopt::engine::Volume& x, bool replace) {
    return c->PushTimestep("s", step, x.data.data(), vopt::engine::DataType::kF32, dims, {}, {},
                           vopt::client::PushOptions{.replace = replace});
  };
  ASSERT_TRUE(push(5, v, false).ok());
  auto back = push(3, w, false);
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.status().code(), vopt::engine::StatusCode::kFailedPrecondition) << back.status().ToString();
  EXPECT_NE(back.status().message().find("step 3"), std::string::npos) << back.status().ToString();
  EXPECT_NE(back.status().message().find("step 5"), std::string::npos) << back.status().ToString();
  auto s = c->GetScene("s");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->current.step, 5);  // nothing accepted is lost
  EXPECT_TRUE(push(5, v, false).ok());   // the same step again (a retry): accepted
  EXPECT_TRUE(push(5, w, false).ok());   // the same step, other data: accepted as before
  EXPECT_TRUE(push(3, w, true).ok());    // replace: accepted
  s = c->GetScene("s");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->current.step, 3);
  EXPECT_FALSE(push(-1, v, false).ok());  // negative steps are ordered too
  EXPECT_TRUE(push(-1, v, true).ok());
  EXPECT_TRUE(push(0, v, false).ok());
}

// 2. Eight streams that each send the header of a 4 GiB f32 timestep and
// then nothing: the server's RSS stays under 300 MB, another scene's query
// is answered within 50 ms meanwhile, streams past the staging budget (or
// the client's share) are refused naming it, and the admitted ones end after
// the push idle timeout (a few seconds by default).
TEST_F(ServerSafetyTest, HeaderOnlyPushesTakeNoMemory) {
  ServerProcess p;
  const std::string address = Start(p, {"--listen", "127.0.0.1:0"});
  ASSERT_NE(address, "") << ReadAll(log_);
  auto c = Connect(address);
  ASSERT_TRUE(c);
  ASSERT_TRUE(c->CreateScene("small", vopt::testing::SmallScene()).ok());
  vopt::testing::Push(*c, "small", 1, vopt::testing::TestVolume(24));
  ASSERT_TRUE(c->EvaluateView("small", {0.3, 0.2}).ok());  // warm
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(c->CreateScene("big" + std::to_string(i), vopt::testing::SmallScene()).ok());
  const uint64_t rss0 = RssOf(p.pid());

  vopt::testing::RawStub raw(address);
  struct Stream {
    grpc::Status status;
    double ms = 0;
    std::thread thread;
  };
  std::vector<Stream> streams(8);
  const auto t0 = Clock::now();
  for (int i = 0; i < 8; ++i) {
    streams[i].thread = std::thread([&, i] {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
      pb::PushTimestepResponse resp;
      auto w = raw.stub->PushTimestep(&ctx, &resp);
      pb::PushTimestepRequest m;
      auto* h = m.mutable_header();
      h->set_scene("big" + std::to_string(i));
      h->set_step(1);
      h->set_nx(1024), h->set_ny(1024), h->set_nz(1024);
      h->set_dtype(pb::DATA_TYPE_F32);
      h->set_total_bytes(uint64_t{4} << 30);
      w->Write(m);
      streams[i].status = w->Finish();  // the header, then nothing
      streams[i].ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    });
  }
  uint64_t rss_max = 0;
  double query_max_ms = 0;
  bool staged = false;
  while (Clock::now() - t0 < std::chrono::seconds(3)) {
    const auto q0 = Clock::now();
    auto e = c->EvaluateView("small", {0.3, 0.2});
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - q0).count();
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    query_max_ms = std::max(query_max_ms, ms);
    auto st = c->GetStats();
    staged = staged || (st.ok() && st->pushes_in_progress > 0);
    rss_max = std::max(rss_max, RssOf(p.pid()));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(staged) << "no push was ever admitted";
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // A sanitizer's shadow of the staging's address-space reservations (an
  // eighth of each 4 GiB under AddressSanitizer: 512 MiB) counts in the RSS
  // there: the bound is the plain build's (the test stage's run).
  std::printf("RSS %llu MB under a sanitizer (before the pushes %llu MB): not bounded here\n",
              static_cast<unsigned long long>(rss_max >> 20), static_cast<unsigned long long>(rss0 >> 20));
#else
  EXPECT_LT(rss_max, uint64_t{300} << 20) << "RSS before the pushes " << rss0;
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  constexpr double kQueryBoundMs = 500.0;  // a sanitizer's build: 10x the plain build's bound
#else
  constexpr double kQueryBoundMs = 50.0;   // the bound (the stall before was about 24 s)
#endif
  EXPECT_LT(query_max_ms, kQueryBoundMs);
  for (auto& s : streams) s.thread.join();
  int refused = 0, ended = 0;
  for (const auto& s : streams) {
    if (s.status.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
      ++refused;
      EXPECT_TRUE(s.status.error_message().find("--max-staging-bytes") != std::string::npos ||
                  s.status.error_message().find("--max-client-staging-bytes") != std::string::npos)
          << s.status.error_message();
      EXPECT_NE(s.status.error_message().find("4294967296 bytes"), std::string::npos) << s.status.error_message();
    } else {
      ++ended;  // admitted: cancelled once idle
      EXPECT_NE(s.status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << "not ended by the idle timeout";
      EXPECT_LT(s.ms, 10000.0) << s.status.error_message();
    }
  }
  EXPECT_GE(refused, 6);
  EXPECT_GE(ended, 1);
  EXPECT_EQ(vopt::testing::WaitForNoStaging(*c).staging_bytes, 0u);
}

}  // namespace
