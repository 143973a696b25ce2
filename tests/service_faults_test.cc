// Service tests: review findings (cancelled streams, renders past their
// deadline, huge dims, a second server on a bound port, f64 range).
#include "service_test_prelude.h"
#include "vopt/core/scene_settings.h"


// Review finding 1: a stream cancelled after its first message must not leave
// the executor task touching the freed call (an ASan build aborted on the
// 2nd-3rd cancel). Cancels each stream kind 20 times, then the server must
// still answer.
TEST(ServiceTest, CancelledStreamsAfterFirstMessageLeaveTheServerWhole) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.camera.width = s.camera.height = 64;
  ASSERT_TRUE(c->CreateScene("cx", s).ok());
  Push(*c, "cx", 1, TestVolume(24));
  RawStub raw(server->address());
  int best_first = 0, map_first = 0;
  for (int i = 0; i < 20; ++i) {
    {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + 30s);
      pb::BestViewRequest req;
      req.set_scene("cx");
      req.mutable_optimiser()->mutable_max_evals()->set_value(400);
      req.mutable_optimiser()->mutable_tol_deg()->set_value(1e-6);
      req.mutable_optimiser()->mutable_coarse_views()->set_value(64);
      auto reader = raw.stub->BestViewStream(&ctx, req);
      pb::BestViewEvent e;
      if (reader->Read(&e)) ++best_first;
      ctx.TryCancel();
      while (reader->Read(&e)) {
      }
      reader->Finish();
    }
    {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + 30s);
      pb::MapViewsRequest req;
      req.set_scene("cx");
      req.mutable_grid()->set_n_theta(60);
      req.mutable_grid()->set_n_phi(60);
      auto reader = raw.stub->MapViewsStream(&ctx, req);
      pb::MapViewsEvent e;
      if (reader->Read(&e)) ++map_first;
      ctx.TryCancel();
      while (reader->Read(&e)) {
      }
      reader->Finish();
    }
  }
  EXPECT_GE(best_first, 15);
  EXPECT_GE(map_first, 15);
  // Still answering, from a fresh connection too.
  EXPECT_TRUE(c->EvaluateView("cx", {0.3, 0.2}).ok());
  auto c2 = Connect(*server);
  EXPECT_TRUE(c2->EvaluateView("cx", {0.1, 0.4}).ok());
  EXPECT_TRUE(c2->GetStats().ok());
}

// Review finding 2: a render past its deadline ran on and held the one engine
// thread (the next EvaluateView waited 207 s). The render must stop soon
// after its deadline and give the engine back.
TEST(ServiceTest, RenderPastItsDeadlineGivesTheEngineBack) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("rd", s).ok());
  Push(*c, "rd", 1, TestVolume(24));
  RawStub raw(server->address());
  grpc::ClientContext ctx;
  const auto deadline = std::chrono::system_clock::now() + 300ms;
  ctx.set_deadline(deadline);
  pb::RenderViewRequest req;
  req.set_scene("rd");
  req.mutable_pose()->set_theta(0.4);
  req.mutable_pose()->set_phi(0.3);
  req.set_width(8192);  // tens of seconds on two CPU threads
  req.set_height(8192);
  pb::RenderViewResponse resp;
  const grpc::Status st = raw.stub->RenderView(&ctx, req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << st.error_message();
  ClientOptions co;
  co.address = server->address();
  co.deadline = 1s;  // counted from the render's deadline below
  auto quick = std::move(Client::Connect(co)).value();
  auto r = quick->EvaluateView("rd", {0.1, 0.2});
  const auto answered = std::chrono::system_clock::now();
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(answered - deadline, 1s);
  // The server's own account: the render ended as DEADLINE_EXCEEDED.
  grpc::ClientContext ctx2;
  pb::RenderViewRequest small = req;
  small.set_width(16);
  small.set_height(16);
  pb::RenderViewResponse resp2;
  EXPECT_TRUE(raw.stub->RenderView(&ctx2, small, &resp2).ok());
}

namespace {
// The status of a push that sends only header h.
grpc::Status PushHeaderOnly(const Server& server, const pb::TimestepHeader& h) {
  RawStub raw(server.address());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  pb::PushTimestepResponse resp;
  auto w = raw.stub->PushTimestep(&ctx, &resp);
  pb::PushTimestepRequest m;
  *m.mutable_header() = h;
  w->Write(m);
  w->WritesDone();
  return w->Finish();
}
}  // namespace

// Review finding 4: dims 2^30 x 2^30 x 4 said "(0 bytes as float)" (the
// product wrapped at 2^64).
TEST(ServiceTest, HugeDimsNameTheRealSize) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("big", SmallScene()).ok());
  pb::TimestepHeader h;
  h.set_scene("big");
  h.set_step(1);
  h.set_nx(1 << 30);
  h.set_ny(1 << 30);
  h.set_nz(4);
  h.set_dtype(pb::DATA_TYPE_U8);
  h.set_total_bytes(uint64_t{1} << 62);
  grpc::Status st = PushHeaderOnly(*server, h);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_EQ(st.error_message().find("(0 bytes"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("18446744073709551616 bytes as float"), std::string::npos) << st.error_message();
  EXPECT_EQ(st.error_message().find('\n'), std::string::npos);
  // f32: the size itself is past 2^64, so total_bytes can never match.
  h.set_dtype(pb::DATA_TYPE_F32);
  st = PushHeaderOnly(*server, h);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("needs 18446744073709551616 bytes"), std::string::npos) << st.error_message();
}

// Review finding 3: a second server on the same port started (gRPC's
// SO_REUSEPORT) and took half the new connections.
TEST(ServiceTest, SecondServerOnTheSamePortIsRefused) {
  auto first = StartServer();
  ASSERT_NE(first, nullptr);
  ServerOptions o = LoopbackOptions();
  o.listen = first->address();
  auto second = Server::Start(o);
  ASSERT_FALSE(second.ok()) << "a second server started on " << first->address();
  EXPECT_EQ(second.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(second.status().message().find("'" + first->address() + "'"), std::string::npos)
      << second.status().message();
  EXPECT_EQ(second.status().message().find('\n'), std::string::npos);
  auto c = Connect(*first);  // the first still serves
  EXPECT_TRUE(c->ListScenes().ok());
}

// Review finding 5: f64 +-1e308 was refused as "-inf" (the cast to float
// overflowed); the refusal names the value and float's range.
TEST(ServiceTest, F64BeyondFloatRangeIsNamed) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("f64", SmallScene()).ok());
  const Volume v = TestVolume(8);
  for (double bad : {1e308, -1e308, 3.5e38}) {
    std::vector<double> d(v.data.begin(), v.data.end());
    d[3 + v.nx * (2 + v.ny * static_cast<size_t>(1))] = bad;  // node (3,2,1)
    auto r = c->PushTimestep("f64", 1, d.data(), DataType::kF64, DimsOf(v));
    ASSERT_FALSE(r.ok());
    const std::string m = r.status().message();
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << m;
    EXPECT_EQ(m.find("inf"), std::string::npos) << m;
    EXPECT_NE(m.find("node (3,2,1)"), std::string::npos) << m;
    char want[64];
    std::snprintf(want, sizeof want, "is %.17g", bad);
    EXPECT_NE(m.find(want), std::string::npos) << m;
    EXPECT_NE(m.find("exceeds float's range"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  // In range: accepted.
  std::vector<double> d(v.data.begin(), v.data.end());
  d[0] = 3.0e38;
  EXPECT_TRUE(c->PushTimestep("f64", 2, d.data(), DataType::kF64, DimsOf(v)).ok());
}
