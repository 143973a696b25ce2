// service_bench --engine cuda|cpu: a vopt-server child process measured over
// gRPC on a unix socket and TCP loopback (pushes, BestView, MapViews,
// EvaluateView, WatchBestView push-to-pose), then the same engine in this
// process without gRPC. The options are described in service_bench.cc.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <malloc.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "vopt/core/scene_settings.h"
#include "vopt/client/client.h"
#include "vopt/engine/crc32c.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/presets.h"

#include "service_bench.h"

namespace vopt::service_bench {
namespace {

using vopt::client::Client;
using vopt::engine::DataType;
using vopt::engine::Pose;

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
              Median(d.e2e), NearestRank(d.e2e, 99), Median(d.engine), NearestRank(d.engine, 99), Median(d.server), Median(over), extra);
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
              lat.size(), skipped, Median(lat), NearestRank(lat, 99), lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end()),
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
                f.size() * 4.0 / (1 << 20), transport.c_str(), pe.size(), Median(pe), NearestRank(pe, 99), Median(ps),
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
  // The engine's default search, as the server's BestView runs it (its scan
  // at the scan's resolution where the default sets one).
  const OptimiserOptions search = DefaultSearch(e.kind());
  const ViewConfig scan_c = ScanConfig(c, search);
  BatchEvaluator scan_eval = [&](std::span<const Pose> ps) { return e.EvaluateViews(*res, scan_c, ps); };
  std::vector<double> bv, one;
  int evals = 0;
  for (int r = 0; r < a.calls + 1; ++r) {
    const auto t = Clock::now();
    auto b = FindBestView(eval, search, scan_eval);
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
              Median(up), NearestRank(up, 99));
  std::printf("| CRC-32C of the %.0f MiB timestep (host) | %zu | %.1f | %.1f |\n", v.data.size() * 4.0 / (1 << 20),
              crc.size(), Median(crc), NearestRank(crc, 99));
  std::printf("| memcpy of the timestep (host) | %zu | %.1f | %.1f |\n", cpy.size(), Median(cpy), NearestRank(cpy, 99));
  std::printf("| best-view search (FindBestView, the engine's default search, %dx%d, %d evaluations) | %zu | %.3f | %.3f |\n",
              a.image, a.image, evals, bv.size(), Median(bv), NearestRank(bv, 99));
  std::printf("| EvaluateViews, 1 pose | %zu | %.3f | %.3f |\n", one.size(), Median(one), NearestRank(one, 99));
}

}  // namespace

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

}  // namespace vopt::service_bench
