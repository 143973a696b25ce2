// Fixtures the in-process service tests share: a test volume whose MI
// depends on the view, a small scene, a loopback server on the CPU engine,
// a client connected to it, and a push that must land.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>

#include "vopt/client/client.h"
#include "vopt/engine/types.h"
#include "vopt/server/server.h"

namespace vopt::testing {

// Resident set size of this process (an in-process server runs in it), bytes.
inline uint64_t RssBytes() {
  std::ifstream f("/proc/self/statm");
  uint64_t pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * static_cast<uint64_t>(sysconf(_SC_PAGESIZE));
}

// A blob with a ring around it: MI depends on the view.
inline vopt::engine::Volume TestVolume(int n, float shift = 0.0f) {
  vopt::engine::Volume v;
  v.nx = n;
  v.ny = n - 2;
  v.nz = n + 2;
  v.data.resize(v.voxel_count());
  for (int k = 0; k < v.nz; ++k) {
    for (int j = 0; j < v.ny; ++j) {
      for (int i = 0; i < v.nx; ++i) {
        const float x = (i - 0.5f * v.nx) / v.nx - shift, y = (j - 0.5f * v.ny) / v.ny, z = (k - 0.5f * v.nz) / v.nz;
        const float blob = std::exp(-20.0f * (x * x + 2 * y * y + 0.5f * z * z));
        const float ring = std::exp(-200.0f * std::pow(std::sqrt(x * x + z * z) - 0.35f, 2.0f) - 30.0f * y * y);
        v.data[i + v.nx * (j + v.ny * static_cast<size_t>(k))] = blob + 0.6f * ring + 0.1f * x;
      }
    }
  }
  return v;
}

inline vopt::client::SceneSettings SmallScene() {
  vopt::client::SceneSettings s;
  s.camera.width = 32;
  s.camera.height = 32;
  s.metric.value_bins = 64;
  s.optimiser.max_evals = 16;  // after the 8-view scan: 24 in all
  s.optimiser.coarse_views = 8;
  s.optimiser.plane_views = 0;  // a small search: none of issue 12's additions
  s.optimiser.starts = 1;
  s.optimiser.evals_per_start = 0;
  s.optimiser.prune_rounds = 0;
  s.optimiser.polish_evals = 0;
  return s;
}

inline vopt::server::ServerOptions LoopbackOptions() {
  vopt::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.engine = vopt::engine::EngineKind::kCpu;
  o.engine_options.threads = 2;
  return o;
}

inline std::unique_ptr<vopt::server::Server> StartServer(const vopt::server::ServerOptions& o = LoopbackOptions()) {
  auto s = vopt::server::Server::Start(o);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? std::move(s).value() : nullptr;
}

inline std::unique_ptr<vopt::client::Client> Connect(const vopt::server::Server& s, const std::string& token = "") {
  vopt::client::ClientOptions o;
  o.address = s.address();
  o.token = token;
  o.deadline = std::chrono::seconds(30);
  auto c = vopt::client::Client::Connect(o);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return std::move(c).value();
}

inline vopt::client::Dims DimsOf(const vopt::engine::Volume& v) { return {v.nx, v.ny, v.nz}; }

inline void Push(vopt::client::Client& c, const std::string& scene, int64_t step, const vopt::engine::Volume& v) {
  auto r = c.PushTimestep(scene, step, v.data.data(), vopt::engine::DataType::kF32, DimsOf(v));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
}

}  // namespace vopt::testing
