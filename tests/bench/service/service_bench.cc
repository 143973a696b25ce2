// Service benchmark (not a timed test): loopback push throughput for 64 MiB
// and 512 MiB timesteps, and the end-to-end latency of EvaluateView and
// BestView against the engine's own time. Medians. Results go to
// docs/benchmarks.md "## Service" and docs/service.md.
//
//   service_bench [--quick] [--no-512] [--json] [--metrics-listen HOST:PORT [--hold-s N]]
//   service_bench --engine cuda|cpu [--server-bin PATH] [--transport unix|tcp|both]
//                 [--size N] [--push-sizes N,N...] [--image N] [--pushes N] [--calls N]
//                 [--maps N] [--evals N] [--watch-pushes N] [--watch-interval-ms N]
//                 [--no-inproc] [--client-mallopt]
//
// --engine starts the vopt-server binary (--server-bin, default the one this
// build made) in another process with that engine, once per transport (unix
// socket, TCP loopback), and measures over gRPC: the push of an N^3 f32
// timestep until resident and swapped in (p50/p99) for each of --push-sizes
// (default --size; e.g. 256,512 for 64 and 512 MiB; --pushes of each, at
// most 3 above 256^3), BestView cold and warm-started (p50/p99), MapViews
// 36x36, EvaluateView of one pose (p50; a new pose every call, a new
// timestep before every BestView and MapViews call, since the scene's view
// cache answers a repeat with no engine time), and WatchBestView push-to-pose:
// --watch-pushes (0: none) pushes of the --size timestep started every
// --watch-interval-ms on a scene searched after every push, the time from a
// push's start to its step's steering pose arriving on a watch stream
// (p50/p99; steps whose pose never came are counted as skipped). Then,
// unless --no-inproc, the same engine in this process (no gRPC) on the same
// volume and settings: Upload p50 and the best-view search p50 (docs/gpu.md,
// "The service on the device machine"). --client-mallopt tunes this client
// process's malloc as the server tunes its own (large freed blocks stay in
// the heap), to show what the client side's page faults cost a push.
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
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/engine/engine.h"
#include "vopt/server/server.h"

#include "service_bench.h"

using vopt::client::Client;
using vopt::engine::DataType;
using vopt::engine::Pose;
using vopt::service_bench::Die;
using vopt::service_bench::Field;
using vopt::service_bench::Median;
using vopt::service_bench::RemoteArgs;

int main(int argc, char** argv) {
  bool quick = false, with_512 = true, json = false;
  size_t chunk = size_t{4} << 20;
  std::string metrics_listen;
  int hold_s = 0;
  RemoteArgs remote;
  remote.server_bin = VOPT_SERVER_BIN;
  bool remote_mode = false;
  for (int i = 1; i < argc; ++i) {
    const bool has = i + 1 < argc;
    if (!std::strcmp(argv[i], "--engine") && has) remote_mode = true, remote.engine = argv[++i];
    else if (!std::strcmp(argv[i], "--server-bin") && has) remote.server_bin = argv[++i];
    else if (!std::strcmp(argv[i], "--transport") && has) remote.transport = argv[++i];
    else if (!std::strcmp(argv[i], "--size") && has) remote.size = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--push-sizes") && has) {
      std::stringstream list(argv[++i]);
      for (std::string item; std::getline(list, item, ',');) {
        const int v = std::atoi(item.c_str());
        if (v < 2) Die("--push-sizes takes sizes >= 2, comma-separated (e.g. 256,512)");
        remote.push_sizes.push_back(v);
      }
    }
    else if (!std::strcmp(argv[i], "--watch-pushes") && has) remote.watch_pushes = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--watch-interval-ms") && has) remote.watch_interval_ms = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--image") && has) remote.image = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--pushes") && has) remote.pushes = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--calls") && has) remote.calls = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--maps") && has) remote.maps = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--evals") && has) remote.evals = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--no-inproc")) remote.inproc = false;
    else if (!std::strcmp(argv[i], "--client-mallopt")) remote.client_mallopt = true;
    else if (!std::strcmp(argv[i], "--quick")) quick = true;
    else if (!std::strcmp(argv[i], "--no-512")) with_512 = false;
    else if (!std::strcmp(argv[i], "--json")) json = true;
    else if (!std::strcmp(argv[i], "--chunk-kib") && i + 1 < argc) chunk = size_t(std::atoi(argv[++i])) << 10;
    else if (!std::strcmp(argv[i], "--metrics-listen") && i + 1 < argc) metrics_listen = argv[++i];
    else if (!std::strcmp(argv[i], "--hold-s") && i + 1 < argc) hold_s = std::atoi(argv[++i]);
    else Die(std::string("unknown option ") + argv[i]);
  }
  if (remote_mode) {
    std::setvbuf(stdout, nullptr, _IOLBF, 0);
    return vopt::service_bench::RunRemote(remote);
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
  push_scene.auto_search = vopt::core::AutoSearch::kNever;  // measure the push alone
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
    (void)client->DeleteScene("push");
    (void)client->CreateScene("push", push_scene);
  }
  (void)client->DeleteScene("push");

  // Latency: a 64^3 scene at 64x64 (engine time ~1 ms) and at 128x128.
  struct LatRow {
    std::string what;
    int image;
    double e2e_ms, engine_ms, overhead_ms;
    int calls;
  };
  std::vector<LatRow> lat;
  // As in --engine mode: a new pose every EvaluateView and a new timestep
  // (two fields in turn, untimed) before every BestView, or the scene's view
  // cache answers with no engine time.
  const std::vector<float> small = Field(64), small_shifted = Field(64, 0.02f);
  for (int image : {64, 128}) {
    vopt::client::SceneSettings s;
    s.camera.width = s.camera.height = image;
    s.auto_search = vopt::core::AutoSearch::kNever;
    s.optimiser.max_evals = 8;  // after the scan
    const std::string name = "lat" + std::to_string(image);
    if (!client->CreateScene(name, s).ok()) Die("create scene");
    int64_t step = 0;
    if (!client->PushTimestep(name, step, small.data(), DataType::kF32, {64, 64, 64}).ok()) Die("push");
    const int calls = quick ? 20 : 200;
    std::vector<double> e2e, eng, over;
    for (int i = 0; i < calls + 5; ++i) {
      vopt::client::CallInfo info;
      auto r = client->EvaluateView(name, Pose{-3.0 + 0.0011 * i, 0.3}, &info);
      if (!r.ok()) Die(r.status().ToString());
      if (i < 5) continue;
      e2e.push_back(info.elapsed_ms);
      eng.push_back(info.engine_ms);
      over.push_back(info.elapsed_ms - info.engine_ms);
    }
    lat.push_back({"EvaluateView", image, Median(e2e), Median(eng), Median(over), calls});
    const int bcalls = quick ? 3 : 15;
    e2e.clear(), eng.clear(), over.clear();
    int evals = 0;
    for (int i = 0; i < bcalls + 1; ++i) {
      ++step;
      if (!client->PushTimestep(name, step, (step % 2 ? small_shifted : small).data(), DataType::kF32, {64, 64, 64}).ok()) {
        Die("push");
      }
      vopt::client::BestViewRequest req;
      req.warm_start = false;
      req.include_views = false;
      auto b = client->BestView(name, req);
      if (!b.ok()) Die(b.status().ToString());
      if (i == 0) continue;
      evals = b->evaluations;
      e2e.push_back(b->info.elapsed_ms);
      eng.push_back(b->info.engine_ms);
      over.push_back(b->info.elapsed_ms - b->info.engine_ms);
    }
    lat.push_back({"BestView (" + std::to_string(evals) + " evals)", image, Median(e2e), Median(eng), Median(over), bcalls});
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
