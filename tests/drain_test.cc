// Calls during a drain: what the client library (and the C API over it)
// reports when the server goes away under busy clients. docs/service.md
// promises UNAVAILABLE; gRPC 1.51's core ends with CANCELLED the calls that
// reach the server after grpc::Server::Shutdown began and before the client
// got the GOAWAY (no handler sees them, so the server cannot answer them
// itself), and the client library reports a CANCELLED it did not cause as
// UNAVAILABLE "the server ended the call" (docs/reliability.md).
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "remote_backend.h"
#include "service_fixtures.h"
#include "vopt/client/c_api.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"

namespace {

using namespace std::chrono_literals;
using vopt::engine::StatusCode;
using vopt::testing::Connect;
using vopt::testing::Push;
using vopt::testing::SmallScene;
using vopt::testing::StartServer;
using vopt::testing::TestVolume;
namespace pb = vopt::v1;

constexpr const char* kServerEnded = vopt::client::kServerEndedTheCall;

// Review finding: about one call per busy client got CANCELLED from gRPC
// core during a drain (reproduced 4 of 4 runs before the client's mapping:
// 1-8 CANCELLED of ~1,300-6,800 calls).
TEST(DrainTest, CallsDuringDrainAreUnavailable) {
  auto server = StartServer();
  ASSERT_TRUE(server);
  auto c = Connect(*server);
  vopt::client::SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.camera.width = s.camera.height = 64;
  ASSERT_TRUE(c->CreateScene("dr", s).ok());
  const auto volume = TestVolume(24);
  Push(*c, "dr", 1, volume);
  vopt::client::BestViewRequest slow;
  slow.options.max_evals = 112;
  slow.options.tol_deg = 1e-6;
  std::thread query([&] { (void)c->BestView("dr", slow); });
  for (int i = 0; i < 200; ++i) {  // the search is running
    auto st = c->GetStats();
    if (st.ok() && st->queue_depth > 0) break;
    std::this_thread::sleep_for(5ms);
  }
  std::atomic<bool> drained{false};
  std::thread drain([&] {
    server->Drain();
    drained = true;
  });
  std::map<StatusCode, int> codes;
  int server_ended = 0;
  std::mutex mu;
  auto count = [&](const vopt::engine::Status& st) {
    std::lock_guard<std::mutex> lock(mu);
    ++codes[st.code()];
    if (st.ok()) return;
    const std::string m = st.message();
    if (m.find(kServerEnded) != std::string::npos) ++server_ended;
    // What a user sees: refused or gone, never CANCELLED (nobody here
    // cancels), and no other code.
    EXPECT_EQ(st.code(), StatusCode::kUnavailable) << st.ToString();
  };
  std::vector<std::thread> callers;
  for (int t = 0; t < 8; ++t) {
    callers.emplace_back([&, t] {
      vopt::client::ClientOptions o;
      o.address = server->address();
      o.deadline = 30s;
      // A broken push would ask the gone server for its offset, waiting up
      // to 5 s each time for it to come back (a restart); not here.
      o.push_resumes = 0;
      auto connected = vopt::client::Client::Connect(o);
      ASSERT_TRUE(connected.ok()) << connected.status().ToString();
      auto cc = std::move(connected).value();
      auto call = [&] {
        if (t == 0) {  // one pusher: a client stream
          count(cc->PushTimestep("dr", 2, volume.data.data(), vopt::engine::DataType::kF32,
                                 vopt::testing::DimsOf(volume))
                    .status());
        } else {
          count(cc->EvaluateView("dr", {0, 0}).status());
        }
      };
      while (!drained) call();
      for (int i = 0; i < 5; ++i) call();  // after the drain: refused
    });
  }
  query.join();
  drain.join();
  for (auto& t : callers) t.join();
  EXPECT_GT(codes[StatusCode::kUnavailable], 0);
  EXPECT_EQ(codes[StatusCode::kCancelled], 0);
  for (auto& [code, n] : codes) std::printf("code %d: %d calls\n", static_cast<int>(code), n);
  std::printf("UNAVAILABLE '%s' (CANCELLED by gRPC core): %d\n", kServerEnded, server_ended);
}

// The mapping on its own, deterministically: a server whose every answer
// is CANCELLED (as gRPC core's at shutdown, or the push-idle cancel).
class CancellingService final : public pb::ViewOptimiser::CallbackService {
  grpc::ServerUnaryReactor* EvaluateView(grpc::CallbackServerContext* ctx, const pb::EvaluateViewRequest*,
                                         pb::EvaluateViewResponse*) override {
    auto* r = ctx->DefaultReactor();
    r->Finish(grpc::Status(grpc::StatusCode::CANCELLED, "Cancelled"));
    return r;
  }
};

TEST(DrainTest, CancelledByTheServerIsUnavailableInTheClientCliAndCApi) {
  CancellingService service;
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  auto server = builder.BuildAndStart();
  ASSERT_TRUE(server && port > 0);
  const std::string address = "127.0.0.1:" + std::to_string(port);

  vopt::client::ClientOptions o;
  o.address = address;
  o.deadline = 30s;
  auto c = vopt::client::Client::Connect(o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  auto r = (*c)->EvaluateView("sc", {0.1, 0.2});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().ToString();
  EXPECT_EQ(r.status().message(),
            "EvaluateView sc: the server ended the call (it is shutting down, or dropped a stalled stream); gRPC "
            "said CANCELLED: Cancelled");

  // The CLI keeps the message (not its "cannot reach" hint): the server
  // answered, and ended the call.
  const auto explained = vopt::cli::ExplainRemote(r.status(), address, 30);
  EXPECT_EQ(explained.code(), StatusCode::kUnavailable);
  EXPECT_EQ(explained.message(), "vopt-server at " + address + ": " + r.status().message());
  const auto draining = vopt::cli::ExplainRemote(vopt::engine::Unavailable("EvaluateView sc: server is draining"),
                                                 address, 30);
  EXPECT_EQ(draining.message(), "vopt-server at " + address + ": EvaluateView sc: server is draining");
  const auto unreachable =
      vopt::cli::ExplainRemote(vopt::engine::Unavailable("failed to connect to all addresses"), address, 30);
  EXPECT_EQ(unreachable.message().rfind("cannot reach vopt-server at " + address, 0), 0u) << unreachable.message();

  vopt_client* cc = vopt_connect(address.c_str(), nullptr);
  ASSERT_NE(cc, nullptr) << vopt_last_error(nullptr);
  double mi = 0;
  EXPECT_EQ(vopt_evaluate(cc, "sc", 0.1, 0.2, &mi), 14);  // UNAVAILABLE
  EXPECT_NE(std::string(vopt_last_error(cc)).find(kServerEnded), std::string::npos) << vopt_last_error(cc);
  vopt_close(cc);
  server->Shutdown();
}

}  // namespace
