// Resumable pushes (docs/service.md "Resumable pushes"): a push whose
// connection a proxy cuts mid-stream continues, in the client library, from
// the offset the server holds instead of starting over, and lands the same
// timestep a direct push does; the resume protocol's refusals, raw.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "cut_proxy.h"
#include "service_util.h"
#include "status_matchers.h"
#include "synthetic.h"
#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/server/server.h"

namespace vopt {
namespace {

namespace pb = ::vopt::v1;
using engine::StatusCode;

std::unique_ptr<server::Server> StartServer() {
  server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.engine = engine::EngineKind::kCpu;
  o.engine_options.threads = 2;
  auto s = server::Server::Start(o);
  EXPECT_TRUE(s.ok()) << s.status().message();
  return s.ok() ? std::move(s).value() : nullptr;
}

std::unique_ptr<client::Client> Connect(const std::string& address, size_t chunk_bytes = 64 << 10) {
  client::ClientOptions o;
  o.address = address;
  o.deadline = std::chrono::seconds(20);
  o.push_deadline = std::chrono::seconds(60);
  o.chunk_bytes = chunk_bytes;
  auto c = client::Client::Connect(o);
  EXPECT_TRUE(c.ok()) << c.status().message();
  return c.ok() ? std::move(c).value() : nullptr;
}

client::SceneSettings Small() {
  client::SceneSettings s;
  s.camera.width = s.camera.height = 32;
  s.metric.value_bins = 64;
  s.auto_search = core::AutoSearch::kNever;
  return s;
}

TEST(PushResumeTest, ABrokenPushContinuesFromTheHeldOffset) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  const engine::Volume v = testing::MakeBlobs(96);  // 3.4 MiB of f32
  const uint64_t total = v.data.size() * sizeof(float), cut = uint64_t{2} << 20;
  auto direct = Connect(server->address());
  ASSERT_OK(direct->CreateScene("whole", Small()).status());
  ASSERT_OK(direct->PushTimestep("whole", 7, v.data.data(), engine::DataType::kF32, {v.nx, v.ny, v.nz}).status());
  ASSERT_OK_AND_ASSIGN(auto b, direct->GetScene("whole"));
  ASSERT_OK_AND_ASSIGN(auto mb, direct->EvaluateView("whole", {0.4, 0.3}));
  // What the server held at the cut is what its reader had taken off the
  // connection by then: on a loaded machine it lagged the bytes sent by a
  // flow-control window (all four tries held 0 bytes), so the proxy keeps
  // the connection open 300 ms after its last byte before cutting it; a few
  // tries, each checked, until one resumed from past 0.
  int resumed_past_zero = 0;
  for (int attempt = 0; attempt < 4 && resumed_past_zero == 0; ++attempt) {
    SCOPED_TRACE("attempt " + std::to_string(attempt));
    const std::string scene = "resumed" + std::to_string(attempt);
    ASSERT_OK(direct->CreateScene(scene, Small()).status());
    testing::CutProxy proxy(server->port(), cut, std::chrono::milliseconds(300));
    auto via = Connect("127.0.0.1:" + std::to_string(proxy.port()));
    ASSERT_OK_AND_ASSIGN(client::PushResult r, via->PushTimestep(scene, 7, v.data.data(), engine::DataType::kF32,
                                                               {v.nx, v.ny, v.nz}));
    EXPECT_TRUE(proxy.cut());
    EXPECT_EQ(proxy.connections(), 2);
    EXPECT_EQ(r.resumes, 1);
    EXPECT_EQ(r.timestep.step, 7);
    EXPECT_LT(r.resumed_offset, cut);
    EXPECT_EQ(r.resumed_offset % (64 << 10), 0u);  // whole chunks only
    if (r.resumed_offset > 0) {
      ++resumed_past_zero;
      // Only the rest went up again: less than the cut connection's bytes
      // plus the whole volume.
      EXPECT_LE(proxy.bytes_up(), cut + total - r.resumed_offset + (64 << 10));
    }
    // The same timestep as the push that was never broken: bit for bit.
    ASSERT_OK_AND_ASSIGN(auto a, direct->GetScene(scene));
    EXPECT_EQ(a.current.value_min, b.current.value_min);
    EXPECT_EQ(a.current.value_max, b.current.value_max);
    ASSERT_OK_AND_ASSIGN(auto ma, direct->EvaluateView(scene, {0.4, 0.3}));
    EXPECT_EQ(ma.mi.mi_bits, mb.mi.mi_bits);
  }
  EXPECT_EQ(resumed_past_zero, 1);
  const auto st = testing::WaitForNoStaging(*direct);
  EXPECT_EQ(st.staging_bytes, 0u);  // nothing left held
}

TEST(PushResumeTest, WithoutResumesABrokenPushFails) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  const engine::Volume v = testing::MakeBlobs(96);
  testing::CutProxy proxy(server->port(), 1 << 20);
  client::ClientOptions o;
  o.address = "127.0.0.1:" + std::to_string(proxy.port());
  o.chunk_bytes = 64 << 10;
  o.push_resumes = 0;
  ASSERT_OK_AND_ASSIGN(auto c, client::Client::Connect(o));
  ASSERT_OK(c->CreateScene("s", Small()).status());
  auto r = c->PushTimestep("s", 1, v.data.data(), engine::DataType::kF32, {v.nx, v.ny, v.nz});
  EXPECT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().message();
  // Asked of the server itself: the proxy's cut connection may still be
  // closing for the first client (a GetScene through it then fails with
  // "Socket closed", which says nothing about the scene).
  auto direct = Connect("127.0.0.1:" + std::to_string(server->port()));
  ASSERT_NE(direct, nullptr);
  ASSERT_OK_AND_ASSIGN(auto scene, direct->GetScene("s"));
  EXPECT_FALSE(scene.has_timestep);
}

// Half a push with an upload_id, then the client cancels (once the server
// has taken the header: its staging is counted): held.
void PushHalf(testing::RawStub& raw, client::Client& c, const pb::TimestepHeader& h, const engine::Volume& v,
              size_t chunk) {
  grpc::ClientContext ctx;
  pb::PushTimestepResponse resp;
  auto w = raw.stub->PushTimestep(&ctx, &resp);
  pb::PushTimestepRequest m;
  *m.mutable_header() = h;
  ASSERT_TRUE(w->Write(m));
  for (size_t off = 0; off < v.data.size() * 4 / 2; off += chunk) {
    m.Clear();
    m.set_chunk(reinterpret_cast<const char*>(v.data.data()) + off, chunk);
    ASSERT_TRUE(w->Write(m));
  }
  for (int i = 0; i < 1000; ++i) {
    auto st = c.GetStats();
    ASSERT_TRUE(st.ok()) << st.status().message();
    if (st->pushes_in_progress > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // polling the server's count
  }
  ctx.TryCancel();
  EXPECT_FALSE(w->Finish().ok());
}

grpc::Status Resume(testing::RawStub& raw, pb::TimestepHeader h, uint64_t offset) {
  grpc::ClientContext ctx;
  pb::PushTimestepResponse resp;
  auto w = raw.stub->PushTimestep(&ctx, &resp);
  pb::PushTimestepRequest m;
  h.set_resume_offset(offset);
  *m.mutable_header() = h;
  w->Write(m);
  w->WritesDone();
  return w->Finish();
}

TEST(PushResumeTest, TheServerRefusesAResumeItCannotContinue) {
  auto server = StartServer();
  ASSERT_NE(server, nullptr);
  auto c = Connect(server->address());
  ASSERT_OK(c->CreateScene("s", Small()).status());
  const engine::Volume v = testing::MakeBlobs(40);
  testing::RawStub raw(server->address());
  pb::TimestepHeader h = testing::HeaderFor("s", 3, v);
  h.set_upload_id("up-1");

  ASSERT_OK_AND_ASSIGN(client::UploadOffset none, c->GetUploadOffset("s", "up-1"));
  EXPECT_EQ(none.offset, 0u);
  grpc::Status st = Resume(raw, h, 4096);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
  EXPECT_NE(st.error_message().find("is not held"), std::string::npos) << st.error_message();

  // What is held is what the server's reader had taken off the stream at
  // the cancel (it can lag what was written): again until that is past 0.
  client::UploadOffset held;
  for (int attempt = 0; attempt < 5 && held.offset == 0; ++attempt) {
    PushHalf(raw, *c, h, v, 4096);
    for (int i = 0; i < 500; ++i) {  // the server sees the cancel after the client does
      ASSERT_OK_AND_ASSIGN(held, c->GetUploadOffset("s", "up-1"));
      if (held.total_bytes > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  ASSERT_GT(held.offset, 0u);
  EXPECT_EQ(held.total_bytes, v.data.size() * 4);
  EXPECT_EQ(held.offset % 4096, 0u);

  st = Resume(raw, h, held.offset + 4096);  // not what is held
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
  EXPECT_NE(st.error_message().find("the server holds " + std::to_string(held.offset) + " bytes"), std::string::npos)
      << st.error_message();
  pb::TimestepHeader other = h;
  other.set_step(4);
  st = Resume(raw, other, held.offset);  // another header
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  pb::TimestepHeader no_id = h;
  no_id.clear_upload_id();
  st = Resume(raw, no_id, held.offset);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  // Each refusal kept what was held; the right resume finishes the push.
  ASSERT_OK_AND_ASSIGN(client::UploadOffset still, c->GetUploadOffset("s", "up-1"));
  EXPECT_EQ(still.offset, held.offset);
  {
    grpc::ClientContext ctx;
    pb::PushTimestepResponse resp;
    auto w = raw.stub->PushTimestep(&ctx, &resp);
    pb::PushTimestepRequest m;
    h.set_resume_offset(held.offset);
    *m.mutable_header() = h;
    ASSERT_TRUE(w->Write(m));
    const size_t bytes = v.data.size() * 4;
    for (size_t off = held.offset; off < bytes; off += 4096) {
      m.Clear();
      m.set_chunk(reinterpret_cast<const char*>(v.data.data()) + off, std::min<size_t>(4096, bytes - off));
      ASSERT_TRUE(w->Write(m));
    }
    w->WritesDone();
    st = w->Finish();
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(resp.resumed_offset(), held.offset);
    EXPECT_EQ(resp.timestep().step(), 3);
  }
  ASSERT_OK_AND_ASSIGN(client::UploadOffset after, c->GetUploadOffset("s", "up-1"));
  EXPECT_EQ(after.offset, 0u);
  st = Resume(raw, h, 4096);  // finished: nothing held any more
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
}

}  // namespace
}  // namespace vopt
