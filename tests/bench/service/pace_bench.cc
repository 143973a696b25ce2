// The steering at the simulation's pace (issue 35; docs/design.md
// "Scheduling"): a simulation pushes a moving field (MakeOrbitingBlobs,
// turning 10 deg a push) through client::AsyncPusher (drop-oldest, queue 2)
// at each rate for a while, to an in-process vopt-server, with W watchers
// on the scene (auto_search watched, the scene's default search and
// steering). Per rate and watcher count: poses received per second per
// watcher (the median over watchers), push-to-pose latency p50/p99 (from a
// push's acknowledgement to the first pose for that or a later timestep),
// the age of a pose's timestep when received (p50, max), pushes the
// pusher dropped, the steering pose's largest turn, the longest gap
// between two poses a watcher received while the pushes came, and the share
// of poses their latency budget cut (budget_limited). Each row under each
// of the scene auto_budget_ms values given (--auto-budgets; -1: unset, the
// engine's default, engine::DefaultAutoBudgetMs; by default that alone).
//
//   pace_bench [--engine cpu|cuda] [--size 64] [--image 64] [--rates 2,5,10,30] [--watchers 1,4] [--seconds 10]
//              [--auto-budgets 0,500]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "synthetic.h"
#include "vopt/client/client.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/limits.h"
#include "vopt/server/server.h"

namespace {

using Clock = std::chrono::steady_clock;
using vopt::client::Client;

double Ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

std::vector<double> Numbers(const std::string& s) {
  std::vector<double> out;
  size_t i = 0;
  while (i < s.size()) {
    size_t j = s.find(',', i);
    if (j == std::string::npos) j = s.size();
    out.push_back(std::atof(s.substr(i, j - i).c_str()));
    i = j + 1;
  }
  return out;
}

struct Arrival {
  int64_t step;
  Clock::time_point at;
  vopt::engine::Pose pose;
  bool budget_limited;
};

struct Row {
  double rate;
  int watchers;
  double budget_ms;
  double max_gap_ms = 0, limited_share = 0;
  double poses_per_s = 0, latency_p50 = 0, latency_p99 = 0, age_p50 = 0, age_max = 0, max_turn = 0;
  uint64_t pushed = 0, dropped = 0;
};

// One orbit of the field, 10 deg a push, made once: a 256^3 field takes
// longer to make than a 30 Hz push period.
using Orbit = std::vector<vopt::engine::Volume>;

Row RunOne(const std::string& address, double rate, int watchers, double budget_ms, double seconds, const Orbit& orbit,
           int image) {
  vopt::client::ClientOptions co;
  co.address = address;
  auto client = std::move(Client::Connect(co)).value();
  const std::string scene = "pace-" + std::to_string(static_cast<int>(rate)) + "-" + std::to_string(watchers) + "-" +
                            std::to_string(static_cast<int>(budget_ms));
  vopt::client::SceneSettings s;
  s.camera.width = s.camera.height = image;
  if (budget_ms >= 0) s.auto_budget_ms = budget_ms;  // else the server engine's default
  s.auto_search = vopt::model::AutoSearch::kWhenWatched;
  if (auto r = client->CreateScene(scene, s); !r.ok()) {
    std::fprintf(stderr, "create: %s\n", r.status().ToString().c_str());
    std::exit(1);
  }
  std::mutex mu;
  std::map<int64_t, Clock::time_point> acked;  // step -> acknowledgement
  std::vector<std::vector<Arrival>> got(watchers);
  std::vector<std::unique_ptr<vopt::client::Watch>> ws;
  for (int w = 0; w < watchers; ++w) {
    ws.push_back(client->StartWatch(scene, [&, w](const vopt::client::SteeringPose& p) {
      std::lock_guard<std::mutex> lock(mu);
      got[w].push_back({p.step, Clock::now(), p.pose, p.budget_limited});
    }));
  }
  vopt::client::AsyncPusher pusher(client.get(), scene, 2, vopt::client::AsyncPusher::Policy::kDropOldest,
                                   [&](const vopt::client::AsyncPusher::Result& r) {
                                     if (!r.status.ok()) return;
                                     std::lock_guard<std::mutex> lock(mu);
                                     acked[r.step] = Clock::now();
                                   });
  const auto t0 = Clock::now();
  const auto period = std::chrono::duration<double>(1.0 / rate);
  int64_t step = 0;
  while (Clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    const vopt::engine::Volume& v = orbit[static_cast<size_t>(step) % orbit.size()];
    (void)pusher.Push(step, v.data.data(), vopt::engine::DataType::kF32, {v.nx, v.ny, v.nz});
    ++step;
    std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(step)));
  }
  const auto t1 = Clock::now();
  pusher.Flush();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  for (auto& w : ws) w->Stop();
  Row row{rate, watchers, budget_ms};
  row.pushed = pusher.counters().pushed;
  row.dropped = pusher.counters().dropped;
  std::lock_guard<std::mutex> lock(mu);
  std::vector<double> per_s, latency, age, turns;
  size_t poses = 0, limited = 0;
  for (const auto& list : got) {
    int in_window = 0;
    Clock::time_point last = t0;
    for (size_t i = 0; i < list.size(); ++i) {
      const Arrival& a = list[i];
      ++poses;
      limited += a.budget_limited ? 1 : 0;
      if (a.at <= t1) {
        ++in_window;
        row.max_gap_ms = std::max(row.max_gap_ms, Ms(last, a.at));
        last = a.at;
      }
      if (acked.count(a.step)) age.push_back(Ms(acked[a.step], a.at));
      if (i > 0) turns.push_back(vopt::engine::GreatCircleAngle(list[i - 1].pose, a.pose) * 180.0 / 3.141592653589793);
    }
    per_s.push_back(in_window / seconds);
    // Latency: each acknowledged push to the first pose for it or a later step.
    for (const auto& [st, at] : acked) {
      auto it = std::find_if(list.begin(), list.end(), [&](const Arrival& a) { return a.step >= st && a.at >= at; });
      if (it != list.end()) latency.push_back(Ms(at, it->at));
    }
  }
  row.limited_share = poses > 0 ? static_cast<double>(limited) / static_cast<double>(poses) : 0.0;
  row.poses_per_s = Quantile(per_s, 0.5);
  row.latency_p50 = Quantile(latency, 0.5);
  row.latency_p99 = Quantile(latency, 0.99);
  row.age_p50 = Quantile(age, 0.5);
  row.age_max = age.empty() ? 0 : *std::max_element(age.begin(), age.end());
  row.max_turn = turns.empty() ? 0 : *std::max_element(turns.begin(), turns.end());
  (void)client->DeleteScene(scene);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  std::string engine = "cpu", rates = "2,5,10,30", watchers = "1,4", budgets;
  int size = 64, image = 64;
  double seconds = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--engine") engine = v;
    else if (k == "--size") size = std::atoi(v.c_str());
    else if (k == "--image") image = std::atoi(v.c_str());
    else if (k == "--rates") rates = v;
    else if (k == "--watchers") watchers = v;
    else if (k == "--seconds") seconds = std::atof(v.c_str());
    else if (k == "--auto-budgets") budgets = v;
    else {
      std::fprintf(stderr, "pace_bench: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  vopt::server::ServerOptions o;
  o.listen = "127.0.0.1:0";
  o.engine = engine == "cuda" ? vopt::engine::EngineKind::kCuda : vopt::engine::EngineKind::kCpu;
  auto server = vopt::server::Server::Start(o);
  if (!server.ok()) {
    std::fprintf(stderr, "server: %s\n", server.status().ToString().c_str());
    return 1;
  }
  std::printf("engine %s, %d^3 orbiting blobs (10 deg a push), image %d^2, %g s a row, AsyncPusher drop-oldest (2)\n\n",
              engine.c_str(), size, image, seconds);
  std::printf("| push rate (Hz) | watchers | auto_budget_ms | pushed | dropped | poses/s per watcher | longest gap (ms) "
              "| push-to-pose p50 / p99 (ms) | pose age p50 / max (ms) | max turn (deg) | budget-limited |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n");
  Orbit orbit;
  for (int k = 0; k < 36; ++k) orbit.push_back(vopt::testing::MakeOrbitingBlobs(size, k, 10.0));
  const std::vector<double> budget_list =
      budgets.empty() ? std::vector<double>{-1.0} : Numbers(budgets);
  for (double r : Numbers(rates)) {
    for (double w : Numbers(watchers)) {
      for (double b : budget_list) {
        const Row row = RunOne((*server)->address(), r, static_cast<int>(w), b, seconds, orbit, image);
        const std::string budget = row.budget_ms < 0 ? "default" : std::to_string(static_cast<int>(row.budget_ms));
        std::printf("| %g | %d | %s | %llu | %llu | %.2f | %.0f | %.0f / %.0f | %.0f / %.0f | %.1f | %.0f %% |\n",
                    row.rate, row.watchers, budget.c_str(), static_cast<unsigned long long>(row.pushed),
                    static_cast<unsigned long long>(row.dropped), row.poses_per_s, row.max_gap_ms, row.latency_p50,
                    row.latency_p99, row.age_p50, row.age_max, row.max_turn, 100.0 * row.limited_share);
        std::fflush(stdout);
      }
    }
  }
  return 0;
}
