// What service_bench's two modes share: the options of the --engine mode
// (remote_bench.cc), the synthetic field, medians and percentiles.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "sample_stats.h"

namespace vopt::service_bench {

using testing::Median;

// shift moves the blob along x by that fraction of the volume.
inline std::vector<float> Field(int n, float shift = 0.0f) {
  std::vector<float> f(static_cast<size_t>(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const float x = (i - (0.5f + shift) * n) / n, y = (j - 0.5f * n) / n, z = (k - 0.5f * n) / n;
        f[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] = std::exp(-12.0f * (x * x + 2 * y * y + 0.7f * z * z)) + 0.05f * x;
      }
  return f;
}

[[noreturn]] inline void Die(const std::string& m) {
  std::fprintf(stderr, "service_bench: %s\n", m.c_str());
  std::exit(1);
}

using Clock = std::chrono::steady_clock;
inline double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

using testing::NearestRank;

struct RemoteArgs {
  std::string engine = "cuda", server_bin, transport = "both";
  int size = 256, image = 512, pushes = 7, calls = 25, maps = 2, evals = 200;
  std::vector<int> push_sizes;  // empty: {size}
  int watch_pushes = 30, watch_interval_ms = 100;
  bool inproc = true;
  bool client_mallopt = false;
};

// service_bench --engine: the vopt-server binary in another process, over
// gRPC on each transport, then the same engine in this process (remote_bench.cc).
int RunRemote(const RemoteArgs& a);

}  // namespace vopt::service_bench
