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
#include <cmath>
#include <cstdio>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <malloc.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "vopt/client/client.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/crc32c.h"
#include "vopt/server/server.h"

namespace {

using vopt::client::Client;
using vopt::engine::DataType;
using vopt::engine::Pose;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

// shift moves the blob along x by that fraction of the volume.
std::vector<float> Field(int n, float shift = 0.0f) {
  std::vector<float> f(static_cast<size_t>(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const float x = (i - (0.5f + shift) * n) / n, y = (j - 0.5f * n) / n, z = (k - 0.5f * n) / n;
        f[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] = std::exp(-12.0f * (x * x + 2 * y * y + 0.7f * z * z)) + 0.05f * x;
      }
  return f;
}

[[noreturn]] void Die(const std::string& m) {
  std::fprintf(stderr, "service_bench: %s\n", m.c_str());
  std::exit(1);
}

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// Nearest-rank percentile (p in [0, 100]).
double Pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t k = static_cast<size_t>(std::ceil(p / 100.0 * v.size()));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

struct RemoteArgs {
  std::string engine = "cuda", server_bin, transport = "both";
  int size = 256, image = 512, pushes = 7, calls = 25, maps = 2, evals = 200;
  std::vector<int> push_sizes;  // empty: {size}
  int watch_pushes = 30, watch_interval_ms = 100;
  bool inproc = true;
  bool client_mallopt = false;
};

// A vopt-server child process; killed (SIGTERM, then SIGKILL) on destruction.
class ServerProcess {
 public:
  ServerProcess(const RemoteArgs& a, const std::string& listen) {
    port_file_ = "/tmp/vopt-service-bench-" + std::to_string(getpid()) + ".port";
    std::remove(port_file_.c_str());
    std::vector<std::string> args = {a.server_bin, "--engine", a.engine, "--listen", listen, "--port-file", port_file_,
                                     "--max-volume-bytes", "2G", "--log-level", "warn"};
    pid_ = fork();
    if (pid_ < 0) Die("fork failed");
    if (pid_ == 0) {
      std::vector<char*> av;
      for (auto& x : args) av.push_back(x.data());
      av.push_back(nullptr);
      execv(av[0], av.data());
      std::fprintf(stderr, "service_bench: exec %s failed\n", av[0]);
      _exit(127);
    }
    const auto t0 = Clock::now();
    for (;;) {
      std::ifstream in(port_file_);
      if (in && std::getline(in, address_) && !address_.empty()) break;
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) Die("vopt-server exited before serving (status " + std::to_string(st) + ")");
      if (MsSince(t0) > 120000) Die("vopt-server did not serve within 120 s");
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    start_ms_ = MsSince(t0);
  }
  ~ServerProcess() {
    kill(pid_, SIGTERM);
    for (int i = 0; i < 200; ++i) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        std::remove(port_file_.c_str());
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    std::remove(port_file_.c_str());
  }
  const std::string& address() const { return address_; }
  double start_ms() const { return start_ms_; }

 private:
  pid_t pid_ = -1;
  std::string port_file_, address_;
  double start_ms_ = 0;
};

struct Dist {
  std::vector<double> e2e, engine, server;
};
void PrintDist(const char* what, const std::string& transport, const Dist& d, const char* extra = "") {
  std::vector<double> over;
  for (size_t i = 0; i < d.e2e.size(); ++i) over.push_back(d.e2e[i] - d.engine[i]);
  std::printf("| %s | %s | %zu | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f |%s\n", what, transport.c_str(), d.e2e.size(),
              Median(d.e2e), Pct(d.e2e, 99), Median(d.engine), Pct(d.engine, 99), Median(d.server), Median(over), extra);
}

// WatchBestView push-to-pose: pushes started every watch_interval_ms (the
// next one late when a push takes longer) on a scene searched after every
// push, alternating two fields so that none is identical to the current one;
// latency = a push's start here to its step's pose arriving on the watch.
void RunWatch(const RemoteArgs& a, Client& client, const std::string& transport, vopt::client::SceneSettings s,
              const std::vector<float>& field, const std::vector<float>& other) {
  const int n = a.size;
  s.auto_search = vopt::core::AutoSearch::kAlways;
  if (!client.CreateScene("w", s).ok()) Die("create scene w");
  std::mutex mu;
  std::condition_variable cv;
  std::map<int64_t, std::pair<Clock::time_point, double>> got;  // step -> arrival, search ms
  auto watch = client.StartWatch("w", [&](const vopt::client::SteeringPose& p) {
    const auto now = Clock::now();
    std::lock_guard<std::mutex> lock(mu);
    got.emplace(p.step, std::make_pair(now, p.elapsed_ms));
    cv.notify_all();
  });
  int64_t step = 0;
  const auto push = [&](int64_t st) {
    const std::vector<float>& f = st % 2 ? other : field;
    auto p = client.PushTimestep("w", st, f.data(), DataType::kF32, {n, n, n});
    if (!p.ok()) Die(p.status().ToString());
    return p->elapsed_ms;
  };
  // Warm-up: until a pose arrives (the watch is open and the search warm).
  bool live = false;
  for (int i = 0; i < 10 && !live; ++i) {
    const int64_t st = step++;
    push(st);
    std::unique_lock<std::mutex> lock(mu);
    live = cv.wait_for(lock, std::chrono::seconds(30), [&] { return got.count(st) > 0; });
  }
  if (!live) Die("WatchBestView: no steering pose after 10 warm-up pushes");
  const int64_t first = step;
  std::map<int64_t, Clock::time_point> started;
  std::vector<double> push_ms;
  int late = 0;
  const auto interval = std::chrono::milliseconds(a.watch_interval_ms);
  const auto t0 = Clock::now();
  for (int i = 0; i < a.watch_pushes; ++i) {
    const auto due = t0 + i * interval;
    std::this_thread::sleep_until(due);
    const auto start = Clock::now();
    if (start - due > std::chrono::milliseconds(5)) ++late;
    const int64_t st = step++;
    started[st] = start;
    push_ms.push_back(push(st));
  }
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait_for(lock, std::max<Clock::duration>(std::chrono::seconds(10), 20 * interval),
                [&] { return got.count(step - 1) > 0; });
  }
  watch->Stop();
  std::vector<double> lat, search;
  {
    std::lock_guard<std::mutex> lock(mu);
    for (const auto& [st, t] : started) {
      auto it = got.find(st);
      if (it == got.end()) continue;
      lat.push_back(std::chrono::duration<double, std::milli>(it->second.first - t).count());
      search.push_back(it->second.second);
    }
  }
  (void)client.DeleteScene("w");
  const size_t skipped = started.size() - lat.size();
  std::printf("\n| WatchBestView push-to-pose (%d^3, %dx%d, a push every %d ms) | transport | pushes | poses | skipped "
              "| p50 ms | p99 | max | p50 push ms | p50 search ms | late starts |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n",
              n, a.image, a.image, a.watch_interval_ms);
  std::printf("| steps %lld..%lld | %s | %zu | %zu | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %d |\n",
              static_cast<long long>(first), static_cast<long long>(step - 1), transport.c_str(), started.size(),
              lat.size(), skipped, Median(lat), Pct(lat, 99), lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end()),
              Median(push_ms), Median(search), late);
}

void RunTransport(const RemoteArgs& a, const std::string& transport, const std::vector<float>& field) {
  const std::string listen = transport == "unix" ? "unix:/tmp/vopt-service-bench-" + std::to_string(getpid()) + ".sock"
                                                 : "127.0.0.1:0";
  ServerProcess server(a, listen);
  vopt::client::ClientOptions co;
  co.address = server.address();
  auto connected = Client::Connect(co);
  if (!connected.ok()) Die(connected.status().ToString());
  auto client = std::move(connected).value();
  auto stats = client->GetStats();
  std::printf("\n## %s (%s), server %s up in %.0f ms\n", transport.c_str(), server.address().c_str(),
              stats.ok() ? stats->engine.c_str() : "?", server.start_ms());
  const int n = a.size;
  vopt::client::SceneSettings s;
  s.camera.width = s.camera.height = a.image;
  s.auto_search = vopt::core::AutoSearch::kNever;  // the push alone
  if (!client->CreateScene("b", s).ok()) Die("create scene");
  // Push, per size: the first is a warm-up (allocations, the engine's first upload).
  std::printf("\n| push f32 | transport | reps | p50 end-to-end ms | p99 | p50 server ms | p50 receive "
              "(transport+copy with CRC) ms | p50 land (engine upload+swap) ms | GB/s end-to-end |\n"
              "|---|---|---|---|---|---|---|---|---|\n");
  const std::vector<int> sizes = a.push_sizes.empty() ? std::vector<int>{n} : a.push_sizes;
  for (int pn : sizes) {
    std::vector<float> own;
    if (pn != n) own = Field(pn);
    const std::vector<float>& f = pn == n ? field : own;
    const int reps = pn > 256 ? std::min(a.pushes, 3) : a.pushes;
    if (!client->CreateScene("p", s).ok()) Die("create scene");
    std::vector<double> pe, ps, pr, pl;
    for (int r = 0; r < reps + 1; ++r) {
      auto p = client->PushTimestep("p", r, f.data(), DataType::kF32, {pn, pn, pn});
      if (!p.ok()) Die(p.status().ToString());
      if (r == 0) {
        std::printf("| (warm-up %d^3: %.1f ms end-to-end, land %.1f ms) | | | | | | | | |\n", pn, p->elapsed_ms,
                    p->land_ms);
        continue;
      }
      pe.push_back(p->elapsed_ms), ps.push_back(p->server_ms), pr.push_back(p->receive_ms), pl.push_back(p->land_ms);
    }
    (void)client->DeleteScene("p");  // the timestep goes before the next size
    std::printf("| %d^3 (%.0f MiB) | %s | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.2f |\n", pn,
                f.size() * 4.0 / (1 << 20), transport.c_str(), pe.size(), Median(pe), Pct(pe, 99), Median(ps),
                Median(pr), Median(pl), f.size() * 4.0 / (Median(pe) * 1e6));
  }
  // The scene caches evaluated views per timestep, so a repeated query would
  // cost no engine time: EvaluateView takes a new pose every call, and every
  // BestView and MapViews call gets a new timestep first (the two fields in
  // turn, never identical to the current one; not timed).
  const std::vector<float> shifted = Field(n, 0.02f);
  int64_t b_step = -1;
  const auto fresh = [&] {
    ++b_step;
    auto p = client->PushTimestep("b", b_step, (b_step % 2 ? shifted : field).data(), DataType::kF32, {n, n, n});
    if (!p.ok()) Die(p.status().ToString());
  };
  fresh();

  std::printf("\n| call (%d^3, %dx%d) | transport | calls | p50 end-to-end ms | p99 | p50 engine ms | p99 engine | p50 server ms | "
              "p50 end-to-end - engine ms |\n|---|---|---|---|---|---|---|---|---|\n", n, a.image, a.image);
  // EvaluateView, one pose.
  {
    Dist d;
    for (int i = 0; i < a.evals + 5; ++i) {
      vopt::client::CallInfo info;
      auto r = client->EvaluateView("b", Pose{-3.0 + 0.0011 * i, 0.3}, &info);
      if (!r.ok()) Die(r.status().ToString());
      if (i < 5) continue;
      d.e2e.push_back(info.elapsed_ms), d.engine.push_back(info.engine_ms), d.server.push_back(info.server_ms);
    }
    PrintDist("EvaluateView (1 pose)", transport, d);
  }
  // BestView, cold (no warm start) then warm-started from the previous best.
  for (bool warm : {false, true}) {
    Dist d;
    int evals = 0;
    for (int i = 0; i < a.calls + 1; ++i) {
      vopt::client::BestViewRequest req;
      req.warm_start = warm;
      req.include_views = false;
      fresh();
      auto b = client->BestView("b", req);
      if (!b.ok()) Die(b.status().ToString());
      if (i == 0) continue;
      evals = b->evaluations;
      d.e2e.push_back(b->info.elapsed_ms), d.engine.push_back(b->info.engine_ms), d.server.push_back(b->info.server_ms);
    }
    char extra[64];
    std::snprintf(extra, sizeof extra, " %d evaluations", evals);
    PrintDist(warm ? "BestView warm-started" : "BestView cold", transport, d, extra);
  }
  // MapViews 36x36.
  {
    Dist d;
    for (int i = 0; i < a.maps; ++i) {
      fresh();
      auto m = client->MapViews("b", vopt::client::ViewSet{});
      if (!m.ok()) Die(m.status().ToString());
      d.e2e.push_back(m->info.elapsed_ms), d.engine.push_back(m->info.engine_ms), d.server.push_back(m->info.server_ms);
    }
    PrintDist("MapViews 36x36", transport, d);
  }
  (void)client->DeleteScene("b");
  if (a.watch_pushes > 0) RunWatch(a, *client, transport, s, field, shifted);
  std::fflush(stdout);
}

// The engine alone, in this process, on the same volume and settings.
void RunInProcess(const RemoteArgs& a, std::vector<float> field) {
  using namespace vopt::engine;
  auto made = CreateEngine(a.engine == "cuda" ? EngineKind::kCuda : EngineKind::kCpu);
  if (!made.ok()) {
    std::printf("\nin-process engine: %s\n", made.status().ToString().c_str());
    return;
  }
  Engine& e = *made.value();
  // Host-side pieces of a push, on this machine: the CRC-32C (the client
  // computes it once before sending, the server once while receiving) and a
  // plain copy of the timestep (the staging buffer's write).
  std::vector<double> crc, cpy;
  {
    std::vector<float> dst(field.size());
    for (int r = 0; r < 6; ++r) {
      auto t = Clock::now();
      volatile uint32_t c = vopt::Crc32cExtend(0, field.data(), field.size() * 4);
      (void)c;
      if (r) crc.push_back(MsSince(t));
      t = Clock::now();
      std::memcpy(dst.data(), field.data(), field.size() * 4);
      if (r) cpy.push_back(MsSince(t));
    }
  }
  Volume v;
  v.nx = v.ny = v.nz = a.size;
  v.data = std::move(field);
  std::vector<double> up;
  std::shared_ptr<const ResidentVolume> res;
  for (int r = 0; r < a.pushes + 1; ++r) {
    res.reset();
    const auto t = Clock::now();
    auto u = e.Upload(v, NanPolicy::kReject);
    const double ms = MsSince(t);
    if (!u.ok()) Die(u.status().ToString());
    res = std::move(u).value();
    if (r) up.push_back(ms);
  }
  ViewConfig c;
  c.camera.width = c.camera.height = a.image;
  c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
  BatchEvaluator eval = [&](std::span<const Pose> ps) { return e.EvaluateViews(*res, c, ps); };
  std::vector<double> bv, one;
  int evals = 0;
  for (int r = 0; r < a.calls + 1; ++r) {
    const auto t = Clock::now();
    auto b = FindBestView(eval, OptimiserOptions{});
    const double ms = MsSince(t);
    if (!b.ok()) Die(b.status().ToString());
    evals = b->evaluations;
    if (r) bv.push_back(ms);
  }
  for (int r = 0; r < a.evals + 5; ++r) {
    const Pose p{0.01 * (r % 50), 0.3};
    const auto t = Clock::now();
    auto x = e.EvaluateViews(*res, c, std::span<const Pose>(&p, 1));
    const double ms = MsSince(t);
    if (!x.ok()) Die(x.status().ToString());
    if (r >= 5) one.push_back(ms);
  }
  std::printf("\n## in-process engine (no gRPC): %s\n\n| what | reps | p50 ms | p99 ms |\n|---|---|---|---|\n",
              e.description().c_str());
  std::printf("| Upload %d^3 f32 (validate, describe, copy to device) | %zu | %.1f | %.1f |\n", a.size, up.size(),
              Median(up), Pct(up, 99));
  std::printf("| CRC-32C of the %.0f MiB timestep (host) | %zu | %.1f | %.1f |\n", v.data.size() * 4.0 / (1 << 20),
              crc.size(), Median(crc), Pct(crc, 99));
  std::printf("| memcpy of the timestep (host) | %zu | %.1f | %.1f |\n", cpy.size(), Median(cpy), Pct(cpy, 99));
  std::printf("| best-view search (FindBestView, default options, %dx%d, %d evaluations) | %zu | %.3f | %.3f |\n",
              a.image, a.image, evals, bv.size(), Median(bv), Pct(bv, 99));
  std::printf("| EvaluateViews, 1 pose | %zu | %.3f | %.3f |\n", one.size(), Median(one), Pct(one, 99));
}

int RunRemote(const RemoteArgs& a) {
  if (a.engine != "cuda" && a.engine != "cpu") Die("--engine takes cuda or cpu");
  if (access(a.server_bin.c_str(), X_OK) != 0) Die("no executable vopt-server at " + a.server_bin + " (--server-bin)");
  if (a.client_mallopt) {  // as the server does (ServerOptions::tune_malloc), here for the client's buffers
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  }
  std::printf("client mallopt: %s\n", a.client_mallopt ? "on (M_MMAP_THRESHOLD 32 MiB, M_TRIM_THRESHOLD 1 GiB)" : "off (glibc defaults)");
  std::printf("service_bench --engine %s: server %s in another process, %d^3 f32, %dx%d image\n", a.engine.c_str(),
              a.server_bin.c_str(), a.size, a.image, a.image);
  const std::vector<float> field = Field(a.size);
  std::vector<std::string> ts;
  if (a.transport == "both") ts = {"unix", "tcp"};
  else if (a.transport == "unix" || a.transport == "tcp") ts = {a.transport};
  else Die("--transport takes unix, tcp or both");
  for (const auto& t : ts) RunTransport(a, t, field);
  if (a.inproc) RunInProcess(a, field);
  return 0;
}

}  // namespace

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
    return RunRemote(remote);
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
