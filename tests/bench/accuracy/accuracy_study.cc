// The accuracy study (issue 5): run time against error for every accuracy
// knob, one knob at a time with the others at docs/spec.md's defaults, on
// the three real volumes of data/ and two synthetic ones. Writes
// docs/accuracy/README.md (tables), results.csv and PNG plots (time against
// error, one curve per knob), stamped with the git commit.
//
//   accuracy_study [--quick] [--no-strategies|--strategies-only] [--out DIR] [--engine cpu|cuda|auto]
//   accuracy_study --cases issue12 [--quick] [--shard I/N] [--max-seconds S] [--reps R] [--strategies A,B]
//                  [--setting-scan N] [--volumes A,B] [--sizes 256,512] [--list] [--out DIR] [--engine cuda]
//   accuracy_study --merge A.csv,B.csv [--out DIR]   (the shards' CSVs as one section)
//   accuracy_study --cases metrics [--quick] [--volumes A,B] [--kit DIR] [--no-reference] [--out DIR] [--engine cuda]
//     (metric_study.h: each view metric's regret and the agreement between metrics)
//     (issue12_study.h: the study on the GPU's case set, gpu_cases.h)
//
// The search strategies (issue 12, strategy_study.cc) run per case after the
// knobs: --no-strategies skips them, --strategies-only skips the knobs (and R).
// --knobs, --volumes and --sizes (strategy image sizes) select a subset; the
// README's command line says which ran.
//
// Errors, all against a high-accuracy reference configuration R of the same
// volume (R = the defaults with a 384^2 image and step factor 0.25):
//  - MI error: mean |MI(setting) - MI(R)| over 4 Fibonacci poses, in bits and
//    as a fraction of the reference sphere's MI range;
//  - map rank correlation: Spearman rho of a G(10, 5) map at the setting
//    against the same map under R;
//  - best-view regret: reference best minus MI(R) at the pose the optimiser
//    returns under the setting, as a fraction of the reference range. The
//    reference best: F(400) scanned at 128^2 (defaults otherwise), the best 3
//    distinct views and the best view of the reference map refined by
//    Nelder-Mead under R (tol 0.2 deg, 25 evaluations each), best of all R
//    evaluations; the range is max - min over every R evaluation.
// Time: the engine's per-view times (ViewResult::elapsed_ms) summed over the
// views a best-view query evaluates. Evaluations are memoised per (metric
// configuration, pose); a repeated pose is charged its measured time again,
// so the figure is what the query would cost alone, and the estimators share
// one histogram (both MI values come from the same counts).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "issue12_study.h"
#include "knob_report.h"
#include "metric_study.h"
#include "strategy_study.h"
#include "study_util.h"
#include "synthetic.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;
using Clock = std::chrono::steady_clock;
using study::Check;
using study::Format;
using study::Point;
using study::RefInfo;
using study::Row;
using study::Scale;
using study::Evaluator;
using study::Take;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double Spearman(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<size_t> o(v.size());
    for (size_t i = 0; i < o.size(); ++i) o[i] = i;
    std::sort(o.begin(), o.end(), [&](size_t x, size_t y) { return v[x] < v[y]; });
    std::vector<double> r(v.size());
    for (size_t i = 0; i < o.size();) {
      size_t j = i;
      while (j + 1 < o.size() && v[o[j + 1]] == v[o[i]]) ++j;
      for (size_t k = i; k <= j; ++k) r[o[k]] = 0.5 * (i + j);
      i = j + 1;
    }
    return r;
  };
  const auto ra = ranks(a), rb = ranks(b);
  double ma = 0, mb = 0;
  for (size_t i = 0; i < ra.size(); ++i) { ma += ra[i]; mb += rb[i]; }
  ma /= ra.size();
  mb /= rb.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : (saa == sbb ? 1.0 : 0.0);
}

std::vector<Point> MakePoints(const ViewConfig& base, const Scale& s) {
  std::vector<Point> pts;
  const OptimiserOptions opt;
  auto add = [&](std::string knob, std::string value, std::function<void(ViewConfig&, OptimiserOptions&)> f,
                 bool metric) {
    Point p{std::move(knob), std::move(value), base, opt, metric};
    f(p.config, p.optimiser);
    pts.push_back(std::move(p));
  };
  add("defaults", "spec", [](ViewConfig&, OptimiserOptions&) {}, true);
  const std::vector<int> sizes = s.quick ? std::vector<int>{32, 48, 96} : std::vector<int>{64, 128, 192, 384};
  for (int w : sizes) add("image", std::to_string(w) + "^2", [w](ViewConfig& c, OptimiserOptions&) { c.camera.width = c.camera.height = w; }, true);
  for (int b : s.quick ? std::vector<int>{64} : std::vector<int>{32, 128, 1024})
    add("bins", std::to_string(b), [b](ViewConfig& c, OptimiserOptions&) { c.metric.value_bins = b; }, true);
  for (int l : s.quick ? std::vector<int>{4} : std::vector<int>{4, 16})
    add("levels", std::to_string(l), [l](ViewConfig& c, OptimiserOptions&) { c.metric.colour_levels = l; }, true);
  for (double st : s.quick ? std::vector<double>{1.0} : std::vector<double>{0.25, 1.0, 2.0})
    add("step", Format(st, "%g"), [st](ViewConfig& c, OptimiserOptions&) { c.metric.step_factor = st; }, true);
  // docs/spec.md §3-5's estimator options, one away from the defaults, and the paper's estimator.
  add("binning", "nearest", [](ViewConfig& c, OptimiserOptions&) { c.metric.binning = Binning::kNearest; }, true);
  add("sample offset", "centre", [](ViewConfig& c, OptimiserOptions&) { c.metric.sample_offset = SampleOffset::kCentre; }, true);
  add("estimator", "paper", [](ViewConfig& c, OptimiserOptions&) {
    c.metric.binning = Binning::kNearest;  // and AUTO: Miller-Madow
    c.metric.sample_offset = SampleOffset::kCentre;
  }, true);
  for (double e : s.quick ? std::vector<double>{0.95} : std::vector<double>{0.99, 0.95, 0.9})
    add("ert", Format(e, "%g"), [e](ViewConfig& c, OptimiserOptions&) { c.metric.ert = e; }, true);
  for (int k : s.quick ? std::vector<int>{1} : std::vector<int>{1, 3, 10})
    add("starts", std::to_string(k), [k](ViewConfig&, OptimiserOptions& o) { o.starts = k; o.max_evals = o.evals_per_start * k + o.polish_evals; }, false);
  for (double t : s.quick ? std::vector<double>{2.0} : std::vector<double>{0.1, 1.0, 5.0})
    add("tol", Format(t, "%g") + "deg", [t](ViewConfig&, OptimiserOptions& o) { o.tol_deg = t; }, false);
  // The Nelder-Mead budget after the scan (the scan's views not counted).
  for (int m : s.quick ? std::vector<int>{40} : std::vector<int>{60, 100, 300})
    add("max_evals", std::to_string(m), [m](ViewConfig&, OptimiserOptions& o) { o.max_evals = m; }, false);
  for (const Preset& pr : Presets()) {
    Point p{"preset", pr.name, base, opt, true};
    ApplyPreset(pr, &p.config);
    ApplyPreset(pr, &p.optimiser);
    if (s.quick) p.config.camera.width = p.config.camera.height = std::max(16, pr.width / 4);
    pts.push_back(std::move(p));
  }
  return pts;
}

}  // namespace
}  // namespace vopt

int main(int argc, char** argv) {
  using namespace vopt;
  using namespace vopt::engine;
  Scale s;
  std::string out_dir = VOPT_SOURCE_DIR "/docs/accuracy";
  EngineKind kind = EngineKind::kCpu;
  bool skip_strategies = false, strategies_only = false;
  std::string args;
  for (int i = 1; i < argc; ++i) {  // quoted where a shell would split it: the line reruns as written
    const std::string a = argv[i];
    args += a.find_first_of(" ()'") == std::string::npos ? " " + a : " '" + a + "'";
  }
  std::string only_volumes, only_sizes, only_knobs;  // comma-separated names (a substring each): a subset, for trying strategies
  std::string cases = "knobs";
  std::string kit_dir;        // --cases metrics --kit DIR
  bool no_reference = false;  // --cases metrics --no-reference
  study::Issue12Options i12;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      s.quick = true;
    } else if (a == "--no-strategies") {
      skip_strategies = true;
    } else if (a == "--strategies-only") {
      strategies_only = true;
    } else if (a == "--knobs" && i + 1 < argc) {
      only_knobs = argv[++i];
    } else if (a == "--sizes" && i + 1 < argc) {
      only_sizes = argv[++i];
    } else if (a == "--volumes" && i + 1 < argc) {
      only_volumes = argv[++i];
    } else if (a == "--cases" && i + 1 < argc && (std::string(argv[i + 1]) == "issue12" || std::string(argv[i + 1]) == "knobs" ||
                                                   std::string(argv[i + 1]) == "metrics")) {
      cases = argv[++i];
    } else if (study::ParseIssue12Flag(argc, argv, &i, &i12)) {
    } else if (a == "--kit" && i + 1 < argc) {
      kit_dir = argv[++i];
    } else if (a == "--no-reference") {
      no_reference = true;
    } else if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--engine" && i + 1 < argc) {
      kind = Take(ParseEngineKind(argv[++i]), "option --engine");
    } else {
      std::cerr << "usage: accuracy_study [--quick] [--no-strategies|--strategies-only] [--knobs K,..] [--volumes A,B] [--sizes 64,128] [--out DIR] [--engine cpu|cuda|auto]\n"
                   "       accuracy_study --cases issue12 [--quick] [--shard I/N] [--max-seconds S] [--reps R] [--strategies A,B] [--setting-scan N] [--volumes A,B] [--sizes 256,512] [--list] [--out DIR] [--engine cpu|cuda|auto]\n"
                   "       accuracy_study --cases metrics [--quick] [--volumes A,B] [--kit DIR] [--no-reference] [--out DIR] [--engine cpu|cuda|auto]\n"
                   "       accuracy_study --merge A.csv,B.csv [--out DIR]\n";
      return 2;
    }
  }
  if (s.quick) {
    s.ref_size = 96;
    s.base_size = 64;
    s.map_nt = 8;
    s.map_np = 4;
    s.error_poses = 3;
    s.ref_scan_views = 60;
    s.ref_scan_size = 32;
    s.ref_refine_starts = 2;
    s.ref_refine_evals = 10;
  }
  const auto t_start = Clock::now();
  if (!i12.merge.empty()) return i12.out_dir = out_dir, study::MergeIssue12(i12);
  auto engine = Take(CreateEngine(kind), "creating the engine");
  if (cases == "metrics") {
    study::MetricStudyOptions mo{s.quick, only_volumes, out_dir, args,
                                 std::filesystem::path(argv[0]).parent_path().string(), kit_dir, no_reference};
    return study::RunMetricStudy(engine.get(), mo);
  }
  if (cases == "issue12") {
    i12.quick = s.quick;
    i12.volumes = only_volumes;
    i12.sizes = only_sizes;
    i12.out_dir = out_dir;
    i12.args = args;
    i12.binary_dir = std::filesystem::path(argv[0]).parent_path().string();
    return study::RunIssue12(engine.get(), i12);
  }
  // Fast vs exact sampling is a CUDA knob: measured only on a CUDA engine.
  const bool cuda = engine->kind() == EngineKind::kCuda;

  struct Vol { std::string name; Volume v; };
  std::vector<Vol> volumes;
  if (s.quick) {
    volumes.push_back({"blobs 24^3", testing::MakeBlobs(24)});
  } else {
    for (const char* f : {"ironprot.nrrd", "neghip.nrrd", "hydrogen.nrrd"}) {
      volumes.push_back({f, Take(ReadVolume(testing::DataPath(f)), f)});
    }
    volumes.push_back({"blobs 64^3", testing::MakeBlobs(64)});
    volumes.push_back({"noisy 64^3", testing::MakeNoisy(64)});
  }
  if (!only_volumes.empty()) {
    std::erase_if(volumes, [&](const auto& v) {
      std::stringstream names(only_volumes);
      for (std::string n; std::getline(names, n, ',');) {
        if (v.name.find(n) != std::string::npos) return false;
      }
      return true;
    });
  }

  ViewConfig base;
  base.tf = Take(BuildTransferFunction(DefaultTransferFunctionSpec()), "default tf");
  base.camera.width = base.camera.height = s.base_size;
  std::vector<Point> points = MakePoints(base, s);
  if (strategies_only) points.resize(1);  // the defaults alone: for trying strategies, not for docs/
  if (!only_knobs.empty()) {
    std::erase_if(points, [&](const Point& p) {
      std::stringstream names(only_knobs);
      for (std::string n; std::getline(names, n, ',');) {
        if (p.knob == n) return false;
      }
      return p.knob != "defaults";  // always kept: the tables' first row
    });
  }
  if (cuda) {
    Point p{"sampling", "fast", base, {}, true};
    p.config.metric.sampling = Sampling::kFast;
    points.push_back(p);
  }
  ViewConfig ref = base;
  ref.camera.width = ref.camera.height = s.ref_size;
  ref.metric.step_factor = s.ref_step;
  ViewConfig scan = base;
  scan.camera.width = scan.camera.height = s.ref_scan_size;

  const auto map_poses = GridViews(s.map_nt, s.map_np);
  const auto err_poses = FibonacciViews(s.error_poses);
  std::vector<Row> rows;
  std::vector<RefInfo> refs;
  // Issue 12: the search strategies, per case (volume x TF x image size).
  const auto strategies = study::Strategies(s.quick);
  std::vector<study::StrategyRow> strategy_rows;
  std::vector<study::DenseInfo> dense_infos;
  ReferenceOptions dense;
  if (s.quick) {
    dense.scan_views = 200;
    dense.refine_max_evals = 15;
  }
  std::vector<int> strategy_sizes = s.quick ? std::vector<int>{32} : std::vector<int>{64, 128};
  if (!only_sizes.empty()) {
    strategy_sizes.clear();
    std::stringstream names(only_sizes);
    for (std::string n; std::getline(names, n, ',');) strategy_sizes.push_back(std::stoi(n));
  }
  // info: the volume's R reference (null: no setting error). The default TF
  // only (tf_rainbow is the default TF: the same cases again).
  auto run_strategies = [&](const std::string& vol_name, Evaluator& ev, const ResidentVolume*, RefInfo* info) {
    const size_t first_strategy_row = strategy_rows.size();
    // The noisy volume's dense references cost more than the rest together
    // on 2 shared cores: left out of the strategy cases.
    const bool skip = skip_strategies || (!s.quick && vol_name.find("noisy") != std::string::npos);
    for (int size : skip ? std::vector<int>{} : strategy_sizes) {
      ViewConfig q = base;
      q.camera.width = q.camera.height = size;
      const std::string name = vol_name + " default-tf " + std::to_string(size) + "^2";
      study::DenseInfo di;
      auto rs = study::RunStrategies(ev, q, strategies, dense, name, &di);
      std::fprintf(stderr, "%s: dense reference %.0f ms, %d evaluations\n", name.c_str(), di.ms, di.evaluations);
      dense_infos.push_back(di);
      for (auto& r : rs) {
        r.setting_error = NAN;
        if (info) {
          r.at_r_bits = ev.Mi(ref, r.pose);
          if (r.at_r_bits > info->best) { info->best = r.at_r_bits; info->pose = r.pose; }
          info->min = std::min(info->min, r.at_r_bits);
        }
        strategy_rows.push_back(r);
      }
    }
    for (size_t i = first_strategy_row; i < strategy_rows.size(); ++i) {
      auto& r = strategy_rows[i];
      if (!info || r.case_name.find("default-tf") == std::string::npos) continue;
      r.setting_error = (info->best - r.at_r_bits) / (std::max(info->max, info->best) - info->min);
    }
  };
  for (auto& vol : volumes) {
    const auto tv = Clock::now();
    auto resident = Take(engine->Upload(vol.v, NanPolicy::kReject), vol.name);
    Evaluator ev(engine.get(), resident.get());
    if (strategies_only) {
      run_strategies(vol.name, ev, resident.get(), nullptr);
      continue;
    }
    // The reference.
    const auto ref_map = ev.Eval(ref, map_poses, nullptr);
    std::vector<double> ref_map_mi;
    for (const auto& r : ref_map) ref_map_mi.push_back(r.mi.mi_bits);
    const auto ref_err = ev.Eval(ref, err_poses, nullptr);
    const auto scan_poses = FibonacciViews(s.ref_scan_views);
    const auto scanned = ev.Eval(scan, scan_poses, nullptr);
    std::vector<size_t> order(scanned.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scanned[a].mi.mi_bits > scanned[b].mi.mi_bits; });
    OptimiserOptions nm;
    nm.coarse_views = 0;
    nm.plane_views = 0;
    nm.starts = 0;
    nm.evals_per_start = 0;
    nm.prune_rounds = 0;
    nm.polish_evals = 0;
    nm.tol_deg = 0.2;
    const double spacing = std::sqrt(4.0 * std::numbers::pi / s.ref_scan_views);
    nm.initial_step_deg = 0.5 * spacing * 180.0 / std::numbers::pi;
    for (size_t idx : order) {
      if (static_cast<int>(nm.seeds.size()) == s.ref_refine_starts) break;
      bool near = false;
      for (const Pose& p : nm.seeds) near = near || GreatCircleAngle(p, scan_poses[idx]) < 1.5 * spacing;
      if (!near) nm.seeds.push_back(scan_poses[idx]);
    }
    const size_t ref_map_best = std::max_element(ref_map_mi.begin(), ref_map_mi.end()) - ref_map_mi.begin();
    nm.seeds.push_back(map_poses[ref_map_best]);
    nm.max_evals = static_cast<int>(nm.seeds.size()) * (s.ref_refine_evals + 1);
    const auto refined = Take(FindBestView(ev.Batch(ref, nullptr), nm), "reference refinement");
    RefInfo info{vol.name, -INFINITY, INFINITY, -INFINITY, {}, 0};
    auto see = [&](const ViewResult& r) {
      info.min = std::min(info.min, r.mi.mi_bits);
      info.max = std::max(info.max, r.mi.mi_bits);
      if (r.mi.mi_bits > info.best) { info.best = r.mi.mi_bits; info.pose = r.pose; }
    };
    for (const auto& r : ref_map) see(r);
    for (const auto& r : ref_err) see(r);
    for (const auto& r : refined.views) see(r);
    const double range = info.max - info.min;
    info.seconds = SecondsSince(tv);
    std::fprintf(stderr, "%s: reference best %.5f bits at (%.3f, %.3f), range %.5f bits, %.0f s\n", vol.name.c_str(),
                 info.best, info.pose.theta, info.pose.phi, range, info.seconds);

    for (const Point& p : points) {
      Row row{vol.name, p.knob, p.value};
      double best_ms = 0;
      const auto best = Take(FindBestView(ev.Batch(p.config, &best_ms), p.optimiser), p.knob + " " + p.value);
      row.best_ms = best_ms;
      row.evaluations = best.evaluations;
      // Regret under the reference metric.
      const double at_ref = ev.Mi(ref, best.pose);
      if (at_ref > info.best) { info.best = at_ref; info.pose = best.pose; }  // the reference improves
      row.regret_bits = info.best - at_ref;
      row.angle_deg = GreatCircleAngle(best.pose, info.pose) * 180.0 / std::numbers::pi;
      if (p.metric) {
        double map_ms = 0;
        const auto m = ev.Eval(p.config, map_poses, &map_ms);
        row.view_ms = map_ms / m.size();
        std::vector<double> mi;
        for (const auto& r : m) mi.push_back(r.mi.mi_bits);
        row.rho = Spearman(mi, ref_map_mi);
        const auto e = ev.Eval(p.config, err_poses, nullptr);
        double err = 0;
        for (size_t i = 0; i < e.size(); ++i) err += std::abs(e[i].mi.mi_bits - ref_err[i].mi.mi_bits);
        row.mi_err_bits = err / e.size();
        row.mi_err_frac = row.mi_err_bits / range;
      } else {
        row.view_ms = best_ms / best.evaluations;
      }
      rows.push_back(row);
      std::fprintf(stderr, "  %-10s %-9s best %8.1f ms (%3d evals)  mi err %.4f  rho %.3f  regret %.4f bits\n",
                   p.knob.c_str(), p.value.c_str(), row.best_ms, row.evaluations, row.mi_err_bits, row.rho,
                   row.regret_bits);
    }
    run_strategies(vol.name, ev, resident.get(), &info);
    // Regret fractions against the final range (each row's bits measured
    // against the best known at its time).
    info.max = std::max(info.max, info.best);
    for (Row& r : rows) {
      if (r.volume == vol.name) r.regret_frac = r.regret_bits / (info.max - info.min);
    }
    refs.push_back(info);
  }
  const double total_s = SecondsSince(t_start);
  if (strategies_only) {
    std::filesystem::create_directories(out_dir);
    std::ofstream(std::filesystem::path(out_dir) / "strategies.md")
        << study::StrategySection(strategies, strategy_rows, dense_infos, dense, "not measured (--strategies-only)");
    std::ofstream(std::filesystem::path(out_dir) / "strategies.csv") << study::StrategyCsv(strategy_rows);
    std::fprintf(stderr, "accuracy_study: wrote %s/strategies.md in %.0f s\n", out_dir.c_str(), total_s);
    return 0;
  }

  study::KnobResults k;
  k.scale = s;
  k.args = args;
  k.engine = engine->description();
  k.out_dir = out_dir;
  k.total_s = total_s;
  k.cuda = cuda;
  k.with_strategies = !skip_strategies;
  for (const auto& vol : volumes) k.volumes.push_back(vol.name);
  k.points = std::move(points);
  k.rows = std::move(rows);
  k.refs = std::move(refs);
  k.strategies = strategies;
  k.strategy_rows = std::move(strategy_rows);
  k.dense_infos = std::move(dense_infos);
  k.dense = dense;
  study::WriteKnobReport(k);
  const std::filesystem::path dir(out_dir);
  std::fprintf(stderr, "accuracy_study: wrote %s in %.0f s\n", (dir / "README.md").string().c_str(), total_s);
  return 0;
}
