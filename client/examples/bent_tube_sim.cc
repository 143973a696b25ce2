// A small time-varying simulation that steers its own camera through
// vopt-server: a reaction-diffusion front (Fisher-KPP, u_t = D lap u +
// k u (1 - u)) travelling along a bent tube, with NaN outside the tube (the
// scene's NaN policy is EMPTY, so the solid is empty space).
//
// Every --every steps it pushes the field through the asynchronous client
// (a bounded queue: the simulation never waits for the network), and a watch
// stream prints the steering pose the server computes for each timestep
// that lands. With --out DIR it also writes, every --render-every frames,
// the best view of that timestep (RenderView -> PNG) and at the end a line
// plot of the best MI over time (vopt_plot + WritePng).
//
//   bent_tube_sim --server unix:/tmp/vopt.sock --frames 8 --out demo-out
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bent_tube.h"
#include "vopt/client/client.h"
#include "vopt/engine/io.h"
#include "vopt/plot/plot.h"

namespace {

using vopt::client::AsyncPusher;
using vopt::client::Client;
using vopt::engine::DataType;
using vopt::engine::Image;
using vopt::examples::Simulation;

struct Options {
  std::string server, scene = "bent-tube", out;
  int n = 56;              // grid: n x 0.7n x 0.85n
  int frames = 8;          // timesteps pushed
  int every = 40;          // simulation steps between pushes
  int render_every = 3;    // frames between pictures (with --out)
  int width = 128, height = 128;
  int max_evals = 36;      // Nelder-Mead, after the 12-view scan: 48 in all
  double timeout_s = 60;   // waiting for a steering pose
};

[[noreturn]] void Die(const std::string& m) {
  std::fprintf(stderr, "bent_tube_sim: %s\n", m.c_str());
  std::exit(1);
}

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) Die("option " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--server") o.server = next();
    else if (a == "--scene") o.scene = next();
    else if (a == "--out") o.out = next();
    else if (a == "--size") o.n = std::atoi(next().c_str());
    else if (a == "--frames") o.frames = std::atoi(next().c_str());
    else if (a == "--every") o.every = std::atoi(next().c_str());
    else if (a == "--render-every") o.render_every = std::atoi(next().c_str());
    else if (a == "--width") o.width = std::atoi(next().c_str());
    else if (a == "--height") o.height = std::atoi(next().c_str());
    else if (a == "--max-evals") o.max_evals = std::atoi(next().c_str());
    else if (a == "--timeout") o.timeout_s = std::atof(next().c_str());
    else if (a == "--help") {
      std::printf("usage: bent_tube_sim [--server ADDR] [--scene NAME] [--size N] [--frames F] [--every K]\n"
                  "                     [--render-every R] [--width W] [--height H] [--max-evals E] [--out DIR]\n");
      std::exit(0);
    } else {
      Die("unknown option " + a);
    }
  }
  if (o.n < 16 || o.n > 256) Die("--size must be in [16, 256]");
  if (o.frames < 1 || o.every < 1) Die("--frames and --every must be >= 1");
  return o;
}

// The best MI over time: one series over the timesteps that landed.
Image PlotMi(const std::vector<std::pair<int64_t, double>>& pts, const Options& o, const std::string& estimator) {
  vopt::plot::PlotSeries series;
  series.label = "best-view MI";
  for (const auto& [step, mi] : pts) {
    series.x.push_back(static_cast<double>(step));
    series.y.push_back(mi);
  }
  vopt::plot::PlotStyle style;
  style.title = "bent tube (" + o.scene + ") \u00b7 best-view MI over time \u00b7 " + std::to_string(o.width) +
                "\u00d7" + std::to_string(o.height) + " \u00b7 " + estimator;
  style.x_label = "timestep (simulation step)";
  style.y_label = "MI (bits)";
  return vopt::plot::DrawLinePlot({series}, style);
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = Parse(argc, argv);
  vopt::client::ClientOptions co;
  co.address = o.server;  // empty: $VOPT_SERVER
  auto connected = Client::Connect(co);
  if (!connected.ok()) Die(connected.status().message());
  auto client = std::move(connected).value();

  Simulation sim(o.n);
  std::printf("simulation: Fisher-KPP front in a bent tube, %dx%dx%d, pushing every %d steps to %s scene %s\n",
              sim.nx(), sim.ny(), sim.nz(), o.every, client->address().c_str(), o.scene.c_str());

  vopt::client::SceneSettings s;
  s.camera.width = o.width;
  s.camera.height = o.height;
  s.camera.distance = 2.8;  // the tube fills more of the frame
  s.metric.nan_policy = vopt::engine::NanPolicy::kEmpty;  // NaN: outside the tube
  s.metric.fixed_range = true;                             // comparable across timesteps
  s.metric.range_lo = 0.0;
  s.metric.range_hi = 1.0;
  s.metric.value_bins = 128;
  s.optimiser.max_evals = o.max_evals;
  s.optimiser.coarse_views = 12;
  s.optimiser.starts = 2;
  s.auto_search = vopt::model::AutoSearch::kAlways;
  auto created = client->CreateScene(o.scene, s);
  if (!created.ok() && created.status().code() != vopt::engine::StatusCode::kAlreadyExists) {
    Die(created.status().message());
  }

  // Steering poses, as the server finds them.
  std::mutex mu;
  std::condition_variable cv;
  std::map<int64_t, vopt::client::SteeringPose> poses;
  auto watch = client->StartWatch(o.scene, [&](const vopt::client::SteeringPose& p) {
    std::printf("  steering pose for step %4lld: theta %+.4f phi %+.4f  MI %.4f bits (%d evals, %.0f ms)\n",
                static_cast<long long>(p.step), p.pose.theta, p.pose.phi, p.mi_bits, p.evaluations, p.elapsed_ms);
    std::fflush(stdout);
    std::lock_guard<std::mutex> lock(mu);
    poses[p.step] = p;
    cv.notify_all();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the watch is registered

  if (!o.out.empty()) std::filesystem::create_directories(o.out);
  AsyncPusher pusher(client.get(), o.scene, 2, AsyncPusher::Policy::kDropOldest,
                     [](const AsyncPusher::Result& r) {
                       if (!r.status.ok()) std::fprintf(stderr, "  push of step %lld failed: %s\n", static_cast<long long>(r.step), r.status.message().c_str());
                     });
  auto wait_for = [&](int64_t step) -> std::optional<vopt::client::SteeringPose> {
    std::unique_lock<std::mutex> lock(mu);
    const bool ok = cv.wait_for(lock, std::chrono::milliseconds(static_cast<int64_t>(o.timeout_s * 1000)),
                                [&] { return poses.count(step) > 0; });
    if (!ok) return std::nullopt;
    return poses[step];
  };

  const auto t0 = std::chrono::steady_clock::now();
  int64_t step = 0;
  int pictures = 0;
  for (int frame = 0; frame < o.frames; ++frame) {
    for (int k = 0; k < o.every; ++k, ++step) sim.Step(0.12);
    const std::vector<float> field = sim.Field();
    auto st = pusher.Push(step, field.data(), DataType::kF32, {sim.nx(), sim.ny(), sim.nz()});
    if (!st.ok()) Die(st.message());
    std::printf("step %4lld (t = %.1f): pushed frame %d\n", static_cast<long long>(step), sim.time(), frame);
    std::fflush(stdout);
    const bool picture = !o.out.empty() && (frame % std::max(1, o.render_every) == 0 || frame == o.frames - 1);
    if (picture) {
      // A checkpoint frame: wait for this step's pose, then render it while
      // it is still the current timestep.
      pusher.Flush();
      auto p = wait_for(step);
      if (!p) Die("no steering pose for step " + std::to_string(step) + " within the timeout");
      auto img = client->RenderView(o.scene, p->pose, 256, 256);
      if (!img.ok()) Die(img.status().message());
      char name[64];
      std::snprintf(name, sizeof name, "best_view_step%04lld.png", static_cast<long long>(step));
      std::ofstream(std::filesystem::path(o.out) / name, std::ios::binary)
          .write(reinterpret_cast<const char*>(img->png.data()), static_cast<std::streamsize>(img->png.size()));
      ++pictures;
    }
  }
  pusher.Flush();
  const auto last = wait_for(step);
  watch->Stop();
  const auto k = pusher.counters();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("done: %lld simulation steps, %llu frames pushed, %llu dropped, %llu failed, %.1f s\n",
              static_cast<long long>(step), static_cast<unsigned long long>(k.pushed),
              static_cast<unsigned long long>(k.dropped), static_cast<unsigned long long>(k.failed), secs);
  if (!last) Die("no steering pose for the last step " + std::to_string(step));
  if (k.failed > 0) Die("some pushes failed: " + pusher.last_error().message());

  if (!o.out.empty()) {
    auto scene = client->GetScene(o.scene);
    if (!scene.ok()) Die(scene.status().message());
    std::vector<std::pair<int64_t, double>> pts;
    std::ofstream csv(std::filesystem::path(o.out) / "mi_over_time.csv");
    csv << "step,theta,phi,mi_bits,evaluations\n";
    for (const auto& h : scene->history) {
      pts.emplace_back(h.step, h.mi_bits);
      csv << h.step << "," << h.pose.theta << "," << h.pose.phi << "," << h.mi_bits << "," << h.evaluations << "\n";
    }
    auto w = vopt::engine::WritePng((std::filesystem::path(o.out) / "mi_over_time.png").string(),
                                       PlotMi(pts, o, vopt::engine::ToString(vopt::engine::EffectiveEstimator(s.metric))));
    if (!w.ok()) Die(w.message());
    std::printf("wrote %d best-view pictures, mi_over_time.png and mi_over_time.csv (%zu timesteps) to %s\n",
                pictures, pts.size(), o.out.c_str());
  }
  return 0;
}
