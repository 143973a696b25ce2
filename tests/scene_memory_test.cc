// Memory given back (issue 15, item 4): after 1,000 scenes, each with a
// pushed timestep of ~1 MiB, are deleted, the resident bytes are 0 and the
// process's RSS is back near where it started. The server's mallopt keeps
// large freed blocks in the heap (docs/service.md); deleting a scene calls
// malloc_trim so that they go back to the system. Before that, RSS stayed
// at 942 MB after the deletes (docs/reliability.md "Memory budget").
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "service_fixtures.h"
#include "vopt/core/scene_settings.h"

namespace {

using vopt::testing::Connect;
using vopt::testing::Push;
using vopt::testing::SmallScene;
using vopt::testing::StartServer;
using vopt::testing::TestVolume;

constexpr double kMiB = 1048576.0;

// Resident set size of this process (the server runs in it), bytes.
double RssBytes() { return static_cast<double>(vopt::testing::RssBytes()); }

int ScenesToMake() {  // VOPT_MEMORY_SCENES=N to run it larger or smaller
  const char* e = std::getenv("VOPT_MEMORY_SCENES");
  return e && std::atoi(e) > 0 ? std::atoi(e) : 1000;
}

TEST(SceneMemoryTest, RssComesBackAfterDeletingAThousandScenes) {
#ifdef __SANITIZE_ADDRESS__
  GTEST_SKIP() << "AddressSanitizer's quarantine keeps freed memory on purpose";
#endif
  const int n = ScenesToMake();
  vopt::server::ServerOptions o = vopt::testing::LoopbackOptions();
  o.max_scenes = n + 1;
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  auto c = Connect(*server);
  vopt::client::SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  const auto volume = TestVolume(64);  // 64 x 62 x 66 f32: 1.0 MiB
  // One scene made, pushed, queried and deleted first: the pools of gRPC,
  // the engine and the allocator that any server keeps are counted in the
  // starting level.
  ASSERT_TRUE(c->CreateScene("warm", s).ok());
  Push(*c, "warm", 1, volume);
  ASSERT_TRUE(c->EvaluateView("warm", {0.3, 0.2}).ok());
  ASSERT_TRUE(c->DeleteScene("warm").ok());
  const double rss0 = RssBytes();

  for (int i = 0; i < n; ++i) {
    const std::string name = "m" + std::to_string(i);
    ASSERT_TRUE(c->CreateScene(name, s).ok()) << name;
    Push(*c, name, 1, volume);
    if (HasFatalFailure()) return;
  }
  auto full = c->GetStats();
  ASSERT_TRUE(full.ok());
  EXPECT_EQ(full->scenes, n);
  const double rss_full = RssBytes();
  for (int i = 0; i < n; ++i) ASSERT_TRUE(c->DeleteScene("m" + std::to_string(i)).ok()) << i;
  auto empty = c->GetStats();
  ASSERT_TRUE(empty.ok());
  const double rss1 = RssBytes();
  std::printf("%d scenes of %.2f MiB: resident %.1f MiB; RSS %.1f -> %.1f (all held) -> %.1f MiB (all deleted)\n", n,
              volume.data.size() * 4 / kMiB, full->resident_bytes / kMiB, rss0 / kMiB, rss_full / kMiB,
              rss1 / kMiB);
  EXPECT_EQ(empty->scenes, 0);
  EXPECT_EQ(empty->resident_bytes, 0u);
  EXPECT_EQ(empty->staging_bytes, 0u);
  // The scenes really held their timesteps: at least their data's size.
  const double data = static_cast<double>(n) * volume.data.size() * 4;
  ASSERT_GT(rss_full - rss0, 0.9 * data);
  // Given back: within a tenth of what they held plus 32 MiB (the heap's
  // fragments, gRPC's and the engine's caches).
  EXPECT_LT(rss1 - rss0, 0.1 * (rss_full - rss0) + 32 * kMiB)
      << "RSS " << rss0 / kMiB << " -> " << rss_full / kMiB << " -> " << rss1 / kMiB << " MiB";
}

}  // namespace
