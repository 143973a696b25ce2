// Issue 36, "No client can take the server from the others": the fair
// shares of docs/service.md "Execution", against the vopt-server executable
// (VOPT_SERVER_PATH; $VOPT_SERVER_UNDER_TEST overrides it, e.g. to check
// that these fail on an older build):
//  - one client with its queue full (16 long BestViews) does not get
//    another client's first query refused: it is admitted and answered;
//  - pushes arriving back to back on one scene leave another scene's
//    queries their turns (pushes and queries alternate on the engine).
#include <gtest/gtest.h>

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

#include "../server/src/auth.h"
#include "scene_fixtures.h"
#include "server_process.h"
#include "service_fixtures.h"
#include "vopt/client/client.h"
#include "vopt/server/server.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using vopt::engine::StatusCode;
using vopt::testing::ServerProcess;

std::string ServerBinary() {
  const char* e = std::getenv("VOPT_SERVER_UNDER_TEST");
  return e != nullptr && *e != '\0' ? e : VOPT_SERVER_PATH;
}

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

class FairShareTest : public ::testing::Test {
 protected:
  void SetUp() override {
    work_ = vopt::testing::MakeTempDir("vopt_fair_");
    ASSERT_NE(work_, "");
    log_ = work_ + "/server.log";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(work_);
  }

  // The server on the CPU engine (2 threads) with `args`; its address.
  std::string Start(ServerProcess& p, std::vector<std::string> args) {
    args.insert(args.end(), {"--listen", "127.0.0.1:0", "--engine", "cpu", "--engine-threads", "2", "--port-file",
                             work_ + "/address"});
    std::string error;
    if (!p.Start(ServerBinary(), args, log_, &error)) {
      ADD_FAILURE() << error;
      return "";
    }
    return p.WaitForAddress(work_ + "/address", std::chrono::seconds(20));
  }

  // An --acl file granting each token everything.
  std::string AclFor(const std::vector<std::string>& tokens) {
    const std::string path = work_ + "/acl.txt";
    std::ofstream out(path);
    for (const auto& t : tokens) out << vopt::server::Sha256Hex(t) << " * all\n";
    return path;
  }

  static std::unique_ptr<vopt::client::Client> Connect(const std::string& address, const std::string& token = "") {
    vopt::client::ClientOptions o;
    o.address = address;
    o.token = token;
    o.deadline = std::chrono::seconds(60);
    o.push_resumes = 0;
    auto c = vopt::client::Client::Connect(o);
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    return c.ok() ? std::move(c).value() : nullptr;
  }

  static vopt::client::SceneSettings Quiet() {
    vopt::client::SceneSettings s = vopt::testing::SmallScene();
    s.auto_search = vopt::core::AutoSearch::kNever;
    return s;
  }

  std::string work_, log_;
};

// (a) Client A sends 16 BestViews of 10^5 scan views each (tens of seconds
// apiece here); client B's EvaluateView of another scene is admitted and
// answered within a generous bound. Before the shares every query of B was
// refused RESOURCE_EXHAUSTED (--max-concurrent-queries 16 counted A's 16).
TEST_F(FairShareTest, OneClientsQueueDoesNotRefuseAnothersQuery) {
  ServerProcess p;
  const std::string address = Start(p, {"--acl", AclFor({"client-a", "client-b"})});
  ASSERT_NE(address, "");
  auto a = Connect(address, "client-a"), b = Connect(address, "client-b");
  ASSERT_TRUE(a && b);
  for (const char* name : {"a", "b"}) {
    ASSERT_TRUE(a->CreateScene(name, Quiet()).ok());
    vopt::testing::Push(*a, name, 1, vopt::testing::TestVolume(24));
  }
  ASSERT_TRUE(b->EvaluateView("b", {0.1, 0.1}).ok());  // warm
  auto t0 = Clock::now();
  ASSERT_TRUE(b->EvaluateView("b", {0.2, 0.1}).ok());
  const double solo_ms = MsSince(t0);

  vopt::client::BestViewRequest slow;
  slow.options.coarse_views = 100000;
  slow.warm_start = false;
  slow.include_views = false;
  std::atomic<int> refused{0}, finished{0};
  std::string refusal;
  std::mutex mu;
  std::vector<std::thread> long_queries;
  struct Ending {  // A's long queries end with the server, however the test ends
    ServerProcess& p;
    std::vector<std::thread>& threads;
    ~Ending() {
      p.Kill();
      for (auto& t : threads) t.join();
    }
  } ending{p, long_queries};
  for (int i = 0; i < 16; ++i) {
    long_queries.emplace_back([&] {
      auto r = a->BestView("a", slow);
      if (!r.ok() && r.status().code() == StatusCode::kResourceExhausted) {
        std::lock_guard<std::mutex> lock(mu);
        ++refused;
        refusal = r.status().message();
      }
      ++finished;
    });
  }
  int depth = 0;  // A's queries admitted, waiting or running
  for (t0 = Clock::now(); MsSince(t0) < 10000 && (depth < 8 || refused + depth < 16);) {
    auto st = b->GetStats();
    if (st.ok()) depth = st->queue_depth;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::printf("client A: %d of its 16 BestViews in (waiting or running), %d refused\n", depth, refused.load());
  EXPECT_GE(depth, 8);

  t0 = Clock::now();
  auto e = b->EvaluateView("b", {0.7, 0.3});
  const double ms = MsSince(t0);
  std::printf("client B's EvaluateView: %.1f ms (solo %.1f ms): %s\n", ms, solo_ms, e.status().ToString().c_str());
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_LT(ms, 10000.0);
  // B's second and third queries, while its first is answered: still in.
  auto e2 = b->EvaluateView("b", {0.9, 0.3});
  EXPECT_TRUE(e2.ok()) << e2.status().ToString();

  // A's own share (default: half of --max-concurrent-queries 16) refused
  // the rest of A's, naming the flag.
  {
    std::lock_guard<std::mutex> lock(mu);
    EXPECT_EQ(refused.load(), 8);
    EXPECT_NE(refusal.find("--max-client-queries 8"), std::string::npos) << refusal;
  }
}

// (b) Four clients push 64^3 timesteps back to back to scene p (each push
// lands with an engine turn, before the queries' turns before the
// alternation); another scene's EvaluateViews (new poses: no cache) are
// answered meanwhile.
TEST_F(FairShareTest, PushesArrivingContinuouslyLeaveAnotherScenesQueryItsTurn) {
  ServerProcess p;
  const std::vector<std::string> tokens = {"q", "p0", "p1", "p2", "p3"};
  const std::string address = Start(p, {"--acl", AclFor(tokens)});
  ASSERT_NE(address, "");
  auto q = Connect(address, "q");
  ASSERT_TRUE(q);
  ASSERT_TRUE(q->CreateScene("p", Quiet()).ok());
  ASSERT_TRUE(q->CreateScene("q", Quiet()).ok());
  vopt::testing::Push(*q, "q", 1, vopt::testing::TestVolume(24));
  std::vector<vopt::engine::Volume> volumes;
  for (int i = 0; i < 3; ++i) volumes.push_back(vopt::testing::TestVolume(64, 0.05f * static_cast<float>(i)));
  double pose = 0.05;
  auto next_pose = [&] {
    pose += 0.013;
    return vopt::engine::Pose{pose, 0.3};
  };
  std::vector<double> solo;
  for (int i = 0; i < 10; ++i) {
    const auto t0 = Clock::now();
    ASSERT_TRUE(q->EvaluateView("q", next_pose()).ok());
    solo.push_back(MsSince(t0));
  }

  std::atomic<bool> stop{false};
  std::atomic<int> pushes{0}, push_errors{0};
  std::vector<std::thread> pushers;
  struct Ending {
    std::atomic<bool>& stop;
    std::vector<std::thread>& threads;
    void Now() {
      stop = true;
      for (auto& t : threads) if (t.joinable()) t.join();
    }
    ~Ending() { Now(); }
  } ending{stop, pushers};
  for (int k = 0; k < 4; ++k) {
    pushers.emplace_back([&, k] {
      auto c = Connect(address, tokens[1 + k]);
      if (!c) return;
      vopt::client::PushOptions replace;
      replace.replace = true;  // four streams racing: their steps may land out of order
      for (int step = k; !stop; step += 4) {
        const auto& v = volumes[static_cast<size_t>(step) % volumes.size()];
        auto r = c->PushTimestep("p", step, v.data.data(), vopt::engine::DataType::kF32, vopt::testing::DimsOf(v), {},
                                 {}, replace);
        if (r.ok()) ++pushes;
        else ++push_errors;
      }
    });
  }
  while (pushes < 8) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<double> loaded;
  for (int i = 0; i < 40; ++i) {
    const auto t0 = Clock::now();
    auto e = q->EvaluateView("q", next_pose());
    loaded.push_back(MsSince(t0));
    ASSERT_TRUE(e.ok()) << e.status().ToString();
  }
  const int pushed_meanwhile = pushes;
  ending.Now();
  std::sort(solo.begin(), solo.end());
  std::sort(loaded.begin(), loaded.end());
  std::printf("EvaluateView of scene q: solo p50 %.2f ms; under pushes p50 %.2f ms, max %.2f ms (%zu queries); "
              "%d pushes landed, %d failed\n",
              solo[solo.size() / 2], loaded[loaded.size() / 2], loaded.back(), loaded.size(), pushed_meanwhile,
              push_errors.load());
  EXPECT_EQ(push_errors.load(), 0);
  EXPECT_LT(loaded.back(), 10000.0);
}

// The share's default and a bad value (in-process: Server::Start checks
// what the flag's parser does not, e.g. for an embedding program).
TEST(FairShareOptionsTest, DefaultIsHalfTheTotalAndANegativeShareIsNamed) {
  vopt::server::ServerOptions o;
  EXPECT_EQ(vopt::server::MaxClientQueries(o), 8);  // --max-concurrent-queries 16
  o.max_concurrent_queries = 1;
  EXPECT_EQ(vopt::server::MaxClientQueries(o), 1);
  o.max_client_queries = 3;
  EXPECT_EQ(vopt::server::MaxClientQueries(o), 3);
  o = vopt::testing::LoopbackOptions();
  o.max_client_queries = -1;
  auto s = vopt::server::Server::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("--max-client-queries -1 invalid"), std::string::npos) << s.status().ToString();
}

}  // namespace
