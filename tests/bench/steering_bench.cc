// Steering benchmark: the two-blob field orbiting the vertical axis (36 deg
// a step, 10 steps; tests/synthetic.h MakeOrbitingBlobs), pushed to one
// scene per switch_margin of the same core; after each push the steering
// pose (BestView, warm start) is asked for. Per step: how far the pose
// turned, and its loss as a fraction of the step's range (worst of a 36x18
// map to the best below) in two measures: "robust", the pose's robust score
// (core::RobustScore) against the best robust score among the map's 80
// highest views and every answer of the step; "raw", its MI against the
// highest MI of the map and of every view the step's searches saw (spikes
// and ridges of the estimator included). The global best without warm start
// is measured too (the pose that flips).
//
//   steering_bench [--engine cpu|cuda] [--sizes 64,128] [--images 64,128] [--margins 0,0.003,0.01,0.03]
//                  [--bins B] [--levels L] (the metric's; default the scene's)
//                  [--verbose 1]  (per step, on stderr)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "synthetic.h"
#include "vopt/core/scene_core.h"
#include "vopt/core/steering.h"
#include "vopt/engine/view_sets.h"

using namespace vopt;

namespace {

constexpr int kSteps = 10;
constexpr double kRad = 180.0 / 3.14159265358979323846;

std::vector<double> List(const std::string& s) {
  std::vector<double> out;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');) out.push_back(std::atof(x.c_str()));
  return out;
}

struct Series {
  std::string label;
  std::vector<double> turn, loss, raw_loss;
  int switches = 0;
  double ms = 0;
};

void Report(int n, int img, const Series& s) {
  double max_turn = 0, max_loss = 0, mean_loss = 0, max_raw = 0;
  // The first step has no previous pose: turns from step 1 on.
  for (size_t i = 1; i < s.turn.size(); ++i) max_turn = std::max(max_turn, s.turn[i]);
  for (double l : s.loss) {
    max_loss = std::max(max_loss, l);
    mean_loss += l / s.loss.size();
  }
  for (double l : s.raw_loss) max_raw = std::max(max_raw, l);
  std::string turns, losses;
  char b[32];
  for (size_t i = 1; i < s.turn.size(); ++i) {
    std::snprintf(b, sizeof b, "%s%.0f", i > 1 ? " " : "", s.turn[i]);
    turns += b;
  }
  for (size_t i = 0; i < s.loss.size(); ++i) {
    std::snprintf(b, sizeof b, "%s%.1f", i ? " " : "", 100 * s.loss[i]);
    losses += b;
  }
  std::printf("| %d^3 | %d^2 | %s | %.0f | %.2f%% | %.2f%% | %.2f%% | %d | %.0f | %s | %s |\n", n, img, s.label.c_str(),
              max_turn, 100 * mean_loss, 100 * max_loss, 100 * max_raw, s.switches, s.ms / s.turn.size(), turns.c_str(),
              losses.c_str());
  std::fflush(stdout);
}

// Ends the run with the status's message (exit 1) when it is not OK.
void Check(const engine::Status& st, const std::string& what) {
  if (st.ok()) return;
  std::fprintf(stderr, "steering_bench: %s: %s\n", what.c_str(), st.ToString().c_str());
  std::exit(1);
}

}  // namespace

int main(int argc, char** argv) {
  std::string engine_name = "cpu";
  bool verbose = false;
  int bins = 0, levels = 0;  // 0: the defaults
  std::vector<double> sizes = {64, 128}, images = {64, 128}, margins = {0, 0.003, 0.01, 0.03};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--engine") engine_name = v;
    else if (a == "--sizes") sizes = List(v);
    else if (a == "--images") images = List(v);
    else if (a == "--margins") margins = List(v);
    else if (a == "--verbose") verbose = v == "1";
    else if (a == "--bins") bins = std::atoi(v.c_str());
    else if (a == "--levels") levels = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  auto kind = engine_name == "cuda" ? engine::EngineKind::kCuda : engine::EngineKind::kCpu;
  auto e = engine::CreateEngine(kind);
  if (!e.ok()) {
    std::fprintf(stderr, "engine: %s\n", e.status().message().c_str());
    return 1;
  }
  const std::string desc = (*e)->description();
  core::SceneCore core(std::move(e).value(), core::CoreOptions{});
  std::printf("engine: %s; %d steps of 36 deg; loss: of the step's 36x18 map range\n\n", desc.c_str(), kSteps);
  std::printf("| volume | image | steering | max turn (deg) | mean loss (robust) | max loss (robust) | max loss (raw) | basin switches | ms/step | turn per step | robust loss per step (%%) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  const auto map_poses = engine::GridViews(36, 18);
  for (double nd : sizes) {
    for (double imgd : images) {
      const int n = static_cast<int>(nd), img = static_cast<int>(imgd);
      // One scene per margin, one for the cold global best, one for the map.
      std::vector<Series> series;
      std::vector<std::string> names;
      auto make = [&](const std::string& name, double margin, double max_turn = 0) {
        core::SceneSettings s = core::DefaultSceneSettings();
        s.view.camera.width = s.view.camera.height = img;
        if (bins > 0) s.view.metric.value_bins = bins;
        if (levels > 0) s.view.metric.colour_levels = levels;
        s.auto_search = core::AutoSearch::kNever;
        s.steering.switch_margin = margin;
        s.steering.max_turn_deg = max_turn;
        (void)core.DeleteScene(name);
        Check(core.CreateScene(name, s).status(), "scene " + name);
        names.push_back(name);
      };
      for (double m : margins) {
        make("m" + std::to_string(m), m);
        char b[48];
        std::snprintf(b, sizeof b, "margin %.3g", m);
        series.push_back({b});
      }
      make("held", 0.01, 60);
      series.push_back({"margin 0.01, max turn 60"});
      make("cold", 0.01);
      series.push_back({"none (global best)"});
      std::vector<engine::Pose> previous(series.size());
      for (int step = 0; step < kSteps; ++step) {
        const engine::Volume v = testing::MakeOrbitingBlobs(n, step);
        for (const auto& name : names) {
          core::TimestepMeta meta;
          meta.step = step;
          Check(core::LandNow(core, name, v, meta).status(), "push to " + name);
        }
        auto map = core::MapNow(core, names.back(), map_poses);
        Check(map.status(), "map");
        double lo = 1e300, raw_best = -1e300;
        for (const auto& x : map->map.views) {
          lo = std::min(lo, x.mi.mi_bits);
          raw_best = std::max(raw_best, x.mi.mi_bits);
        }
        std::vector<core::BestViewReply> answers;
        for (size_t k = 0; k < series.size(); ++k) {
          core::BestViewQuery q;
          q.warm_start = k + 1 < series.size();
          auto r = core::BestViewNow(core, names[k], q);
          if (!r.ok()) {
            std::fprintf(stderr, "%s\n", r.status().message().c_str());
            return 1;
          }
          raw_best = std::max({raw_best, r->best.mi.mi_bits, r->move.global_bits, r->answer.search.best.mi.mi_bits});
          answers.push_back(std::move(r).value());
        }
        // Robust scores: the map's 80 highest views and every answer.
        std::vector<engine::ViewResult> centres = map->map.views;
        std::sort(centres.begin(), centres.end(), [](const auto& a, const auto& b) { return a.mi.mi_bits > b.mi.mi_bits; });
        centres.resize(std::min<size_t>(centres.size(), 80));
        for (const auto& r : answers) centres.push_back(r.best);
        std::vector<engine::Pose> stencils;
        for (const auto& c : centres) {
          const auto st = core::RobustStencil(c.pose);
          stencils.insert(stencils.end(), st.begin(), st.end());
        }
        auto around = core::EvaluateNow(core, names.back(), stencils);
        Check(around.status(), "stencils");
        std::vector<double> score(centres.size());
        double robust_best = -1e300;
        for (size_t i = 0; i < centres.size(); ++i) {
          score[i] = core::RobustScore(centres[i].mi.mi_bits, std::span<const engine::ViewResult>(around->views).subspan(4 * i, 4));
          robust_best = std::max(robust_best, score[i]);
        }
        const double range = std::max(1e-12, robust_best - lo), raw_range = std::max(1e-12, raw_best - lo);
        for (size_t k = 0; k < series.size(); ++k) {
          const auto& r = answers[k];
          Series& s = series[k];
          const double own = score[centres.size() - series.size() + k];
          s.turn.push_back(step == 0 ? 0 : engine::GreatCircleAngle(previous[k], r.pose) * kRad);
          s.loss.push_back(std::max(0.0, robust_best - own) / range);
          s.raw_loss.push_back((raw_best - r.best.mi.mi_bits) / raw_range);
          s.switches += r.move.switched_basin ? 1 : 0;
          s.ms += r.engine_ms;
          previous[k] = r.pose;
          if (verbose) {
            std::fprintf(stderr, "%s step %d: theta %.1f phi %.1f mi %.4f score %.4f (best score %.4f, best raw %.4f, lo %.4f) %s\n",
                         s.label.c_str(), step, r.pose.theta * kRad, r.pose.phi * kRad, r.best.mi.mi_bits, own,
                         robust_best, raw_best, lo, r.move.reason.c_str());
          }
        }
      }
      for (const auto& s : series) Report(n, img, s);
    }
  }
  return 0;
}
