// Broken and stalled pushes (issue 15, item 4): clients killed mid-push,
// a stalled stream, a frozen client found by keepalive. Clients killed mid-push:
// `vopt push` processes are
// SIGKILLed while the server holds part of their upload, 100 times. After
// each kill the staging memory returns to 0, the scene still serves the
// timestep it had (the last completed push), and over all the kills the
// server's resident memory grows by a bounded amount.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/server/server.h"
#include "service_fixtures.h"
#include "service_util.h"

extern char** environ;

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using vopt::client::Client;

// Resident set size of this process (the server runs in it), bytes.
using vopt::testing::RssBytes;

pid_t Spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

vopt::engine::Volume Field(int n, float shift) {
  vopt::engine::Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.resize(v.voxel_count());
  for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = static_cast<float>((i * 2654435761u) % 1000) * 1e-3f + shift;
  return v;
}

// A scene at step 1 (a 160^3 f32 field) and a 16 MiB NRRD of another field
// for `vopt push` to send: a push long enough to be caught in the middle.
// The file's folder goes with it.
struct BigPush {
  static constexpr int n = 160;
  std::filesystem::path dir;
  std::string file;
  vopt::engine::Volume first = Field(n, 0.0f);
  ~BigPush() {
    if (!dir.empty()) std::filesystem::remove_all(dir);
  }
  // Puts step 1 (first) on the scene.
  bool PushFirst(Client& c, const std::string& scene, int64_t step = 1) const {
    return c.PushTimestep(scene, step, first.data.data(), vopt::engine::DataType::kF32, {n, n, n}).ok();
  }
};

// Writes big's file (under a folder named by tag) and creates `scene` at step 1.
bool PrepareBigPush(Client& c, const std::string& scene, const std::string& tag, BigPush* big) {
  big->dir = std::filesystem::temp_directory_path() / ("vopt-" + tag + "-" + std::to_string(getpid()));
  std::filesystem::create_directories(big->dir);
  big->file = (big->dir / "big.nrrd").string();
  if (!vopt::engine::WriteNrrd(big->file, Field(BigPush::n, 0.5f), /*gzip=*/false).ok()) return false;
  vopt::client::SceneSettings s;
  s.camera.width = s.camera.height = 16;
  s.auto_search = vopt::core::AutoSearch::kNever;
  return c.CreateScene(scene, s).ok() && big->PushFirst(c, scene);
}

// A loopback server on the CPU engine whose broken pushes are dropped, not
// held for a resume (a held one keeps its staging for resume_hold:
// docs/service.md "Resumable pushes"), and a client of it.
struct Loopback {
  std::unique_ptr<vopt::server::Server> server;
  vopt::client::ClientOptions co;
  std::unique_ptr<Client> client;
  explicit Loopback(std::chrono::milliseconds push_idle = std::chrono::milliseconds(30000),
                    std::chrono::milliseconds keepalive = std::chrono::milliseconds(60000)) {
    vopt::server::ServerOptions so;
    so.listen = "127.0.0.1:0";
    so.engine = vopt::engine::EngineKind::kCpu;
    so.engine_options.threads = 1;
    so.resume_hold = std::chrono::milliseconds(0);
    so.push_idle_timeout = push_idle;
    so.keepalive_time = keepalive;
    so.keepalive_timeout = std::min(so.keepalive_timeout, keepalive);
    auto s = vopt::server::Server::Start(so);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    if (!s.ok()) return;
    server = std::move(s).value();
    co.address = server->address();
    co.deadline = 30s;
    auto c = Client::Connect(co);
    EXPECT_TRUE(c.ok());
    if (c.ok()) client = std::move(c).value();
  }
};

TEST(PushKillTest, ClientsKilledMidPushLeaveTheOldTimestepAndNoStaging) {
  Loopback lo;
  ASSERT_TRUE(lo.client);
  Client* c = lo.client.get();
  const vopt::client::ClientOptions& co = lo.co;

  BigPush big;
  ASSERT_TRUE(PrepareBigPush(*c, "k", "kill", &big));
  auto before = c->EvaluateView("k", {0.4, 0.3});
  ASSERT_TRUE(before.ok());

  const uint64_t rss0 = RssBytes();
  std::mt19937 rng(7);
  int killed_mid_push = 0, attempts = 0;
  uint64_t rss_half = 0;  // after 50 kills
  while (killed_mid_push < 100 && attempts < 400) {
    ++attempts;
    const pid_t pid = Spawn({VOPT_CLI_PATH, "push", big.file, "--server", co.address, "--scene", "k", "--timestep",
                             std::to_string(1000 + attempts), "--quiet"});
    ASSERT_GT(pid, 0);
    // Kill once the server holds part of this upload (after a random few
    // more ms), or give up on this one if it completed first.
    bool caught = false;
    const auto give_up = Clock::now() + 10s;
    while (Clock::now() < give_up) {
      auto st = c->GetStats();
      ASSERT_TRUE(st.ok());
      if (st->staging_bytes > 0) {
        std::this_thread::sleep_for(std::chrono::microseconds(rng() % 3000));
        caught = true;
        break;
      }
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) break;  // completed (or failed) before it was seen
      std::this_thread::sleep_for(200us);
    }
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    const bool was_killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
    // The staging memory of a broken upload goes back.
    vopt::client::ServerStats st;
    const auto until = Clock::now() + 10s;
    do {
      auto got = c->GetStats();
      ASSERT_TRUE(got.ok());
      st = *got;
      if (st.staging_bytes == 0 && st.pushes_in_progress == 0) break;
      std::this_thread::sleep_for(2ms);
    } while (Clock::now() < until);
    ASSERT_EQ(st.staging_bytes, 0u) << "after attempt " << attempts;
    ASSERT_EQ(st.pushes_in_progress, 0) << "after attempt " << attempts;
    auto scene = c->GetScene("k");
    ASSERT_TRUE(scene.ok());
    if (caught && was_killed && scene->current.step == 1 && ++killed_mid_push == 50) rss_half = RssBytes();
    if (scene->current.step != 1) {
      // The push completed before the kill: put the first timestep back.
      ASSERT_TRUE(big.PushFirst(*c, "k"));
    }
  }
  EXPECT_EQ(killed_mid_push, 100) << "in " << attempts << " attempts";
  auto after = c->EvaluateView("k", {0.4, 0.3});
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->mi.mi_bits, before->mi.mi_bits);  // the same timestep, whole
  const uint64_t rss1 = RssBytes();
  std::printf("push kills: %d mid-push in %d attempts; RSS %.1f -> %.1f (50 kills) -> %.1f MiB\n", killed_mid_push,
              attempts, rss0 / 1048576.0, rss_half / 1048576.0, rss1 / 1048576.0);
  // 100 broken 16 MiB uploads (1.6 GB): the allocator keeps some freed
  // staging blocks, but the growth levels off: under eight uploads' worth in
  // all, and under two uploads' worth over the second 50 kills.
  // Under AddressSanitizer the quarantine keeps up to 256 MiB of freed
  // memory on purpose: only the levelling off is checked there.
  const double MiB = 1048576.0;
#ifndef __SANITIZE_ADDRESS__
  EXPECT_LT(static_cast<double>(rss1), static_cast<double>(rss0) + 128.0 * MiB);
#endif
  EXPECT_LT(static_cast<double>(rss1), static_cast<double>(rss_half) + 32.0 * MiB);
}

// A stream that sends its header and one chunk, then nothing (its
// connection alive): cancelled after push_idle_timeout, its staging freed,
// the scene's timestep untouched.
TEST(PushIdleTest, AStalledPushIsCancelledAndItsStagingFreed) {
  Loopback lo(std::chrono::milliseconds(300));
  ASSERT_TRUE(lo.client);
  Client* c = lo.client.get();
  const vopt::client::ClientOptions& co = lo.co;
  vopt::client::SceneSettings s;
  s.camera.width = s.camera.height = 16;
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("i", s).ok());
  const auto v = Field(32, 0.0f);
  ASSERT_TRUE(c->PushTimestep("i", 1, v.data.data(), vopt::engine::DataType::kF32, {32, 32, 32}).ok());

  vopt::testing::RawStub raw(co.address);
  grpc::ClientContext ctx;
  vopt::v1::PushTimestepResponse resp;
  auto writer = raw.stub->PushTimestep(&ctx, &resp);
  vopt::v1::PushTimestepRequest header;
  *header.mutable_header() = vopt::testing::HeaderFor("i", 2, v);
  ASSERT_TRUE(writer->Write(header));
  vopt::v1::PushTimestepRequest chunk;
  chunk.set_chunk(std::string(reinterpret_cast<const char*>(v.data.data()), v.data.size() * 2));  // half
  ASSERT_TRUE(writer->Write(chunk));
  const auto last_write = Clock::now();
  bool held = false;
  vopt::client::ServerStats st;
  for (const auto until = Clock::now() + 5s; Clock::now() < until;) {
    auto got = c->GetStats();
    ASSERT_TRUE(got.ok());
    st = *got;
    held = held || st.staging_bytes > 0;
    if (held && st.staging_bytes == 0 && st.pushes_in_progress == 0) break;
    std::this_thread::sleep_for(5ms);
  }
  const double freed_after_s = std::chrono::duration<double>(Clock::now() - last_write).count();
  EXPECT_TRUE(held) << "the server never counted the stalled push's staging";
  EXPECT_EQ(st.staging_bytes, 0u);
  EXPECT_EQ(st.pushes_in_progress, 0);
  EXPECT_GE(freed_after_s, 0.3);  // not before the idle timeout
  EXPECT_LT(freed_after_s, 3.0);
  const grpc::Status end = writer->Finish();
  EXPECT_EQ(end.error_code(), grpc::StatusCode::CANCELLED) << end.error_message();
  auto scene = c->GetScene("i");
  ASSERT_TRUE(scene.ok());
  EXPECT_EQ(scene->current.step, 1);
  // The server still takes pushes.
  EXPECT_TRUE(c->PushTimestep("i", 3, v.data.data(), vopt::engine::DataType::kF32, {32, 32, 32}).ok());
}

// A client frozen mid-push (SIGSTOP: its socket stays open and the kernel
// still acknowledges TCP, but nothing answers HTTP/2 pings) is a dead peer
// only keepalive can find: push_idle_timeout is off here. With keepalive
// 1 s (a ping after 1 s without an answer to the last, the connection closed
// when none comes within 1 s) the server drops the connection, and with it
// the stream and its staging, within a few seconds; the scene keeps its step.
TEST(KeepaliveTest, AFrozenClientsPushIsDroppedByKeepalive) {
  Loopback lo(/*push_idle=*/std::chrono::milliseconds(0), /*keepalive=*/std::chrono::milliseconds(1000));
  ASSERT_TRUE(lo.client);
  Client* c = lo.client.get();
  BigPush big;
  ASSERT_TRUE(PrepareBigPush(*c, "ka", "keepalive", &big));

  struct Child {  // never left stopped, whatever fails
    pid_t pid = -1;
    ~Child() { Reap(); }
    void Reap() {
      if (pid <= 0) return;
      kill(pid, SIGKILL);
      int status = 0;
      waitpid(pid, &status, 0);
      pid = -1;
    }
  } child;
  bool frozen = false;
  Clock::time_point stopped_at;
  for (int attempt = 0; attempt < 10 && !frozen; ++attempt) {
    child.pid = Spawn({VOPT_CLI_PATH, "push", big.file, "--server", lo.co.address, "--scene", "ka", "--timestep",
                       std::to_string(100 + attempt), "--quiet"});
    ASSERT_GT(child.pid, 0);
    for (const auto give_up = Clock::now() + 10s; Clock::now() < give_up;) {
      auto st = c->GetStats();
      ASSERT_TRUE(st.ok());
      if (st->staging_bytes > 0) {
        kill(child.pid, SIGSTOP);
        stopped_at = Clock::now();
        break;
      }
      int status = 0;
      if (waitpid(child.pid, &status, WNOHANG) == child.pid) {  // done before it was seen
        child.pid = -1;
        break;
      }
      std::this_thread::sleep_for(200us);
    }
    std::this_thread::sleep_for(50ms);
    auto st = c->GetStats();
    ASSERT_TRUE(st.ok());
    frozen = child.pid > 0 && st->pushes_in_progress > 0;
    if (!frozen) {  // it finished first: put step 1 back and try again
      child.Reap();
      ASSERT_TRUE(big.PushFirst(*c, "ka"));
    }
  }
  ASSERT_TRUE(frozen) << "no push was caught in the middle in 10 attempts";
  vopt::client::ServerStats st;
  for (const auto until = stopped_at + 10s; Clock::now() < until;) {  // a hang guard
    auto got = c->GetStats();
    ASSERT_TRUE(got.ok());
    st = *got;
    if (st.staging_bytes == 0 && st.pushes_in_progress == 0) break;
    std::this_thread::sleep_for(10ms);
  }
  const double freed_after_s = std::chrono::duration<double>(Clock::now() - stopped_at).count();
  std::printf("keepalive: the frozen client's push dropped %.2f s after SIGSTOP\n", freed_after_s);
  EXPECT_EQ(st.staging_bytes, 0u) << "the frozen client's push still held " << freed_after_s << " s after SIGSTOP";
  EXPECT_EQ(st.pushes_in_progress, 0);
  EXPECT_LT(freed_after_s, 8.0);  // 1 s + 1 s, with room for a loaded machine
  auto scene = c->GetScene("ka");
  ASSERT_TRUE(scene.ok());
  EXPECT_EQ(scene->current.step, 1);
  child.Reap();
  EXPECT_TRUE(big.PushFirst(*c, "ka", /*step=*/2));
}

}  // namespace
