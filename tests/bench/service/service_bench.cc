// Service benchmark (not a timed test): loopback push throughput for 64 MiB
// and 512 MiB timesteps, and the end-to-end latency of EvaluateView and
// BestView against the engine's own time. Medians. Results go to
// docs/benchmarks.md "## Service" and docs/service.md.
//
//   service_bench [--quick] [--no-512] [--json] [--metrics-listen HOST:PORT [--hold-s N]]
//
// --metrics-listen serves the in-process server's Prometheus /metrics there
// (docs/service.md "Metrics"); --hold-s N waits N seconds before the run and
// N after it, so that a scraper (curl HOST:PORT/metrics) sees the counters
// before and after.
//
// The server runs in-process (CPU engine) on 127.0.0.1; the client is the
// C++ client library with 4 MiB chunks. The 512 MiB run holds about 2.5 GiB
// at its peak (the client's copy, the staging buffer, the engine's resident
// copy and the previous timestep until the swap).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "vopt/client/client.h"
#include "vopt/server/server.h"

namespace {

using vopt::client::Client;
using vopt::engine::DataType;
using vopt::engine::Pose;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

std::vector<float> Field(int n) {
  std::vector<float> f(static_cast<size_t>(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const float x = (i - 0.5f * n) / n, y = (j - 0.5f * n) / n, z = (k - 0.5f * n) / n;
        f[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] = std::exp(-12.0f * (x * x + 2 * y * y + 0.7f * z * z)) + 0.05f * x;
      }
  return f;
}

[[noreturn]] void Die(const std::string& m) {
  std::fprintf(stderr, "service_bench: %s\n", m.c_str());
  std::exit(1);
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, with_512 = true, json = false;
  size_t chunk = size_t{4} << 20;
  std::string metrics_listen;
  int hold_s = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) quick = true;
    else if (!std::strcmp(argv[i], "--no-512")) with_512 = false;
    else if (!std::strcmp(argv[i], "--json")) json = true;
    else if (!std::strcmp(argv[i], "--chunk-kib") && i + 1 < argc) chunk = size_t(std::atoi(argv[++i])) << 10;
    else if (!std::strcmp(argv[i], "--metrics-listen") && i + 1 < argc) metrics_listen = argv[++i];
    else if (!std::strcmp(argv[i], "--hold-s") && i + 1 < argc) hold_s = std::atoi(argv[++i]);
    else Die(std::string("unknown option ") + argv[i]);
  }
  vopt::server::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.engine = vopt::engine::EngineKind::kCpu;
  so.max_volume_bytes = uint64_t{1} << 30;
  so.metrics_listen = metrics_listen;
  auto server = vopt::server::Server::Start(so);
  if (!server.ok()) Die(server.status().ToString());
  if (!metrics_listen.empty()) {
    std::fprintf(stderr, "service_bench: /metrics on port %d\n", (*server)->metrics_port());
  }
  const auto hold = [&](const char* when) {
    if (hold_s <= 0) return;
    std::fprintf(stderr, "service_bench: holding %d s %s the run\n", hold_s, when);
    std::this_thread::sleep_for(std::chrono::seconds(hold_s));
  };
  hold("before");
  vopt::client::ClientOptions co;
  co.address = (*server)->address();
  co.chunk_bytes = chunk;
  auto client = std::move(Client::Connect(co)).value();

  vopt::client::SceneSettings push_scene;
  push_scene.auto_best_view = false;  // measure the push alone
  if (!client->CreateScene("push", push_scene).ok()) Die("create scene");

  struct PushRow {
    int n;
    double mib, median_gbs, median_ms, server_ms, receive_gbs, receive_ms, land_ms;
    int reps;
  };
  std::vector<PushRow> rows;
  std::vector<int> sizes = {256};  // 256^3 f32 = 64 MiB
  if (with_512) sizes.push_back(512);  // 512^3 f32 = 512 MiB
  for (int n : sizes) {
    const int reps = quick ? 2 : (n == 512 ? 3 : 7);
    std::vector<double> gbs, ms, sms, rgbs, rms, lms;
    {
      const std::vector<float> f = Field(n);
      const double bytes = f.size() * 4.0;
      for (int r = 0; r < reps + 1; ++r) {
        auto p = client->PushTimestep("push", r, f.data(), DataType::kF32, {n, n, n});
        if (!p.ok()) Die(p.status().ToString());
        if (r == 0) continue;  // warm-up
        gbs.push_back(bytes / (p->elapsed_ms * 1e6));
        ms.push_back(p->elapsed_ms);
        sms.push_back(p->server_ms);
        rgbs.push_back(bytes / (p->receive_ms * 1e6));
        rms.push_back(p->receive_ms);
        lms.push_back(p->land_ms);
      }
      rows.push_back({n, bytes / (1 << 20), Median(gbs), Median(ms), Median(sms), Median(rgbs), Median(rms), Median(lms), reps});
    }
    // Let the big timestep go before the next size.
    client->DeleteScene("push");
    client->CreateScene("push", push_scene);
  }
  client->DeleteScene("push");

  // Latency: a 64^3 scene at 64x64 (engine time ~1 ms) and at 128x128.
  struct LatRow {
    std::string what;
    int image;
    double e2e_ms, engine_ms, overhead_ms;
    int calls;
  };
  std::vector<LatRow> lat;
  const std::vector<float> small = Field(64);
  for (int image : {64, 128}) {
    vopt::client::SceneSettings s;
    s.camera.width = s.camera.height = image;
    s.auto_best_view = false;
    s.optimiser.max_evals = 8;  // after the 32-view scan: 40 in all, as before
    const std::string name = "lat" + std::to_string(image);
    if (!client->CreateScene(name, s).ok()) Die("create scene");
    if (!client->PushTimestep(name, 0, small.data(), DataType::kF32, {64, 64, 64}).ok()) Die("push");
    const int calls = quick ? 20 : 200;
    std::vector<double> e2e, eng, over;
    for (int i = 0; i < calls + 5; ++i) {
      vopt::client::CallInfo info;
      auto r = client->EvaluateView(name, Pose{0.01 * i, 0.3});
      (void)r;
      auto r2 = client->EvaluateView(name, Pose{0.01 * i, 0.3}, &info);
      if (!r2.ok()) Die(r2.status().ToString());
      if (i < 5) continue;
      e2e.push_back(info.elapsed_ms);
      eng.push_back(info.engine_ms);
      over.push_back(info.elapsed_ms - info.engine_ms);
    }
    lat.push_back({"EvaluateView", image, Median(e2e), Median(eng), Median(over), calls});
    const int bcalls = quick ? 3 : 15;
    e2e.clear(), eng.clear(), over.clear();
    for (int i = 0; i < bcalls + 1; ++i) {
      vopt::client::BestViewRequest req;
      req.warm_start = false;
      req.include_views = false;
      auto b = client->BestView(name, req);
      if (!b.ok()) Die(b.status().ToString());
      if (i == 0) continue;
      e2e.push_back(b->info.elapsed_ms);
      eng.push_back(b->info.engine_ms);
      over.push_back(b->info.elapsed_ms - b->info.engine_ms);
    }
    lat.push_back({"BestView (40 evals)", image, Median(e2e), Median(eng), Median(over), bcalls});
  }

  if (json) {
    std::printf("{\"engine\":\"%s\",\"push\":[", (*server)->engine_description().c_str());
    for (size_t i = 0; i < rows.size(); ++i) {
      std::printf("%s{\"mib\":%.0f,\"median_gb_per_s\":%.3f,\"median_ms\":%.1f,\"server_ms\":%.1f,\"receive_gb_per_s\":%.3f,\"receive_ms\":%.1f,\"land_ms\":%.1f,\"reps\":%d}",
                  i ? "," : "", rows[i].mib, rows[i].median_gbs, rows[i].median_ms, rows[i].server_ms, rows[i].receive_gbs,
                  rows[i].receive_ms, rows[i].land_ms, rows[i].reps);
    }
    std::printf("],\"latency\":[");
    for (size_t i = 0; i < lat.size(); ++i) {
      std::printf("%s{\"rpc\":\"%s\",\"image\":%d,\"e2e_ms\":%.3f,\"engine_ms\":%.3f,\"overhead_ms\":%.3f,\"calls\":%d}",
                  i ? "," : "", lat[i].what.c_str(), lat[i].image, lat[i].e2e_ms, lat[i].engine_ms, lat[i].overhead_ms,
                  lat[i].calls);
    }
    std::printf("]}\n");
  } else {
    std::printf("engine: %s, loopback TCP %s, %zu KiB chunks\n\n", (*server)->engine_description().c_str(),
                (*server)->address().c_str(), chunk >> 10);
    std::printf("| timestep | reps | push end-to-end | GB/s end-to-end | receive (transport+staging+CRC) | GB/s receive | land (engine upload+swap) |\n|---|---|---|---|---|---|---|\n");
    for (const auto& r : rows) {
      std::printf("| %d^3 f32, %.0f MiB | %d | %.1f ms | %.2f | %.1f ms | %.2f | %.1f ms |\n", r.n, r.mib, r.reps, r.median_ms,
                  r.median_gbs, r.receive_ms, r.receive_gbs, r.land_ms);
    }
    std::printf("\n| call | image | calls | median end-to-end | median engine | median overhead |\n|---|---|---|---|---|---|\n");
    for (const auto& l : lat) {
      std::printf("| %s | %dx%d | %d | %.3f ms | %.3f ms | %.3f ms |\n", l.what.c_str(), l.image, l.image, l.calls, l.e2e_ms,
                  l.engine_ms, l.overhead_ms);
    }
  }
  hold("after");
  (*server)->Drain();
  return 0;
}
