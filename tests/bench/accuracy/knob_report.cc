// The knob sweep's report (knob_report.h): aggregates the rows over the
// volumes, writes results.csv, the time-against-error plots and README.md.
#include "knob_report.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "study_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/presets.h"
#include "vopt/plot/plot.h"

namespace vopt::study {

using namespace engine;

void WriteKnobReport(const KnobResults& k) {
  const Scale& s = k.scale;
  const std::vector<Point>& points = k.points;
  const std::vector<Row>& rows = k.rows;
  const std::vector<RefInfo>& refs = k.refs;
  const std::string& args = k.args;
  const double total_s = k.total_s;
  const bool cuda = k.cuda;
  // Aggregate over volumes: mean of each figure, and the worst regret.
  struct Agg { std::string knob, value; double best_ms = 0, view_ms = 0, mi_err_frac = 0, rho = 0, regret_frac = 0, regret_max = -INFINITY; int n = 0; bool metric = false; int evals = 0; };
  std::vector<Agg> aggs;
  for (const Point& p : points) {
    Agg a{p.knob, p.value};
    a.metric = p.metric;
    for (const Row& r : rows) {
      if (r.knob != p.knob || r.value != p.value) continue;
      a.best_ms += r.best_ms;
      a.view_ms += r.view_ms;
      a.mi_err_frac += r.mi_err_frac;
      a.rho += r.rho;
      a.regret_frac += r.regret_frac;
      a.regret_max = std::max(a.regret_max, r.regret_frac);
      a.evals += r.evaluations;
      ++a.n;
    }
    a.best_ms /= a.n; a.view_ms /= a.n; a.mi_err_frac /= a.n; a.rho /= a.n; a.regret_frac /= a.n; a.evals /= a.n;
    if (!p.metric) { a.mi_err_frac = NAN; a.rho = NAN; }
    aggs.push_back(a);
  }

  // Output.
  std::filesystem::create_directories(k.out_dir);
  const std::filesystem::path dir(k.out_dir);
  {
    std::ofstream csv(dir / "results.csv");
    csv << "volume,knob,value,view_ms,best_ms,evaluations,mi_err_bits,mi_err_frac,rho,regret_bits,regret_frac,angle_deg\n";
    for (const Row& r : rows) {
      csv << '"' << r.volume << "\"," << r.knob << ',' << r.value << ',' << Format(r.view_ms, "%.3f") << ','
          << Format(r.best_ms, "%.1f") << ',' << r.evaluations << ',' << Format(r.mi_err_bits, "%.6f") << ','
          << Format(r.mi_err_frac, "%.6f") << ',' << Format(r.rho, "%.4f") << ',' << Format(r.regret_bits, "%.6f") << ','
          << Format(r.regret_frac, "%.6f") << ',' << Format(r.angle_deg, "%.2f") << "\n";
    }
  }
  // Plots: one curve per knob (its values in order, the defaults point
  // included where the knob passes through it), presets as a curve too.
  auto plot = [&](const char* file, const char* title, const char* ylabel, std::function<double(const Agg&)> y, bool logy, bool metric_only) {
    std::vector<plot::PlotSeries> series;
    std::map<std::string, int> index;
    std::vector<std::string> knobs;  // every knob in order: one colour each, the same in every plot
    for (const Agg& a : aggs) {
      if (a.knob != "defaults" && std::find(knobs.begin(), knobs.end(), a.knob) == knobs.end()) knobs.push_back(a.knob);
    }
    for (const Agg& a : aggs) {
      if (a.knob == "defaults") continue;
      if (metric_only && !a.metric) continue;
      if (!index.count(a.knob)) {
        index[a.knob] = static_cast<int>(series.size());
        const auto k = std::find(knobs.begin(), knobs.end(), a.knob) - knobs.begin();
        series.push_back({a.knob, {}, {}, plot::PlotColour(static_cast<int>(k))});
      }
      auto& sr = series[index[a.knob]];
      sr.x.push_back(a.best_ms);
      sr.y.push_back(y(a));
    }
    const Agg& d = aggs[0];
    series.push_back({"defaults", {d.best_ms}, {y(d)}, {0, 0, 0}});
    plot::PlotStyle st;
    st.log_x = true;
    st.log_y = logy;
    st.title = std::string(title) + " \u00b7 " + std::to_string(k.volumes.size()) +
               (k.volumes.size() == 1 ? " volume \u00b7 " : " volumes \u00b7 ") + std::to_string(s.base_size) +
               "\u00d7" + std::to_string(s.base_size) + " images at the defaults";
    st.x_label = "best-view query time (ms, mean over volumes)";
    st.y_label = ylabel;
    Check(WritePng((dir / file).string(), plot::DrawLinePlot(series, st)), file);
  };
  plot("regret_vs_time.png", "Best-view regret against time", "regret (fraction of MI range)",
       [](const Agg& a) { return a.regret_frac; }, false, false);
  plot("mi_error_vs_time.png", "MI error against time", "MI error (fraction of range)",
       [](const Agg& a) { return a.mi_err_frac; }, true, true);
  plot("rank_error_vs_time.png", "Map rank error against time", "1 \u2212 Spearman \u03c1",
       [](const Agg& a) { return 1.0 - a.rho; }, true, true);

  // The cheapest setting whose regret stays under 1% on every volume.
  const Agg* cheapest = nullptr;
  for (const Agg& a : aggs) {
    if (a.regret_max < 0.01 && (!cheapest || a.best_ms < cheapest->best_ms)) cheapest = &a;
  }
  std::ofstream md(dir / "README.md");
  md << "# Accuracy study: run time against error\n\n"
     << "Generated by `tests/bench/accuracy/accuracy_study" << args << "` from commit `"
     << GitCommit() << "` on engine `" << k.engine << "` in " << Format(total_s / 60, "%.1f")
     << " minutes. Do not edit by hand: rerun the study (`ninja accuracy_study && build/tests/bench/accuracy/accuracy_study`).\n\n";
  md << "## Setup\n\n"
     << "- Volumes: ";
  for (size_t i = 0; i < k.volumes.size(); ++i) md << (i ? ", " : "") << k.volumes[i];
  md << ". Default TF, docs/spec.md's defaults (" << s.base_size << "^2 image, 512 value bins, 8 colour levels, step 0.5, "
     << ToString(MetricOptions{}.binning) << " binning, " << ToString(MetricOptions{}.sample_offset)
     << " sample offsets, the " << ToString(EffectiveEstimator(MetricOptions{})) << " estimator, no early termination; optimiser: F(" << OptimiserOptions{}.coarse_views << ") scan plus "
     << OptimiserOptions{}.plane_views << " views per coordinate circle, " << OptimiserOptions{}.starts
     << " basins of at most " << OptimiserOptions{}.evals_per_start << " evaluations, pruned after "
     << OptimiserOptions{}.prune_rounds << " rounds, a polish of " << OptimiserOptions{}.polish_evals
     << ", max_evals " << OptimiserOptions{}.max_evals << " after the scan, tol " << OptimiserOptions{}.tol_deg
     << " deg; the max_evals knob sets that budget).\n"
     << "- Each knob swept with every other at its default. Reference configuration R: the defaults with a "
     << s.ref_size << "^2 image and step " << s.ref_step << ".\n"
     << "- MI error: mean |MI(setting) − MI(R)| over F(" << s.error_poses << ") poses, as a fraction of the reference sphere's MI range.\n"
     << "- Map rank correlation: Spearman ρ of the G(" << s.map_nt << "," << s.map_np << ") map at the setting against the same map under R "
     << "(scaled down from 36×18 to fit the machine: 2 shared cores, ~25 minutes for the whole study).\n"
     << "- Best-view regret: the reference best minus MI(R) at the returned pose, as a fraction of the reference range. "
     << "Reference best: F(" << s.ref_scan_views << ") scanned at " << s.ref_scan_size << "^2, its best " << s.ref_refine_starts
     << " distinct views and the reference map's best refined by Nelder–Mead under R (tol 0.2°, " << s.ref_refine_evals
     << " evaluations each); the best of every R evaluation made (including the returned poses). Range: max − min over every R evaluation.\n"
     << "- Time: sum of the engine's per-view times over the views one best-view query evaluates (mean over volumes); "
     << "`view ms` is the mean time of one view at the setting. The estimator knob `paper` is docs/spec.md's nearest binning and centred samples (with Miller-Madow).\n"
     << "- Fast vs exact sampling: " << (cuda ? "measured (CUDA engine)." : "**not measured** — a CUDA-only knob and this run used the CPU engine.")
     << "\n\n";
  md << "## Reference per volume\n\n| volume | best MI (bits) | min | max | range | reference time (s) |\n|---|---|---|---|---|---|\n";
  for (const auto& r : refs) {
    md << "| " << r.volume << " | " << Format(r.best, "%.5f") << " | " << Format(r.min, "%.5f") << " | " << Format(r.max, "%.5f")
       << " | " << Format(r.max - r.min, "%.5f") << " | " << Format(r.seconds, "%.0f") << " |\n";
  }
  md << "\n## Every knob (mean over volumes)\n\n"
     << "| knob | value | view ms | best-view ms | evals | MI error (frac. of range) | map ρ | regret mean | regret worst |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (const Agg& a : aggs) {
    md << "| " << a.knob << " | " << a.value << " | " << Format(a.view_ms, "%.2f") << " | " << Format(a.best_ms, "%.0f") << " | "
       << a.evals << " | " << Format(a.mi_err_frac, "%.4f") << " | " << Format(a.rho, "%.3f") << " | "
       << Format(100 * a.regret_frac, "%.2f%%") << " | " << Format(100 * a.regret_max, "%.2f%%") << " |\n";
  }
  md << "\n(regret: a fraction of the sphere's MI range under R; negative regret cannot occur since the reference "
        "best includes every returned pose.)\n\n";
  const Agg& def = aggs[0];
  md << "## Headline figures\n\n"
     << "- Error of the default setting: MI error " << Format(def.mi_err_frac * 100, "%.2f%%") << " of the range, map ρ "
     << Format(def.rho, "%.3f") << ", best-view regret " << Format(def.regret_frac * 100, "%.2f%%") << " mean / "
     << Format(def.regret_max * 100, "%.2f%%") << " worst, in " << Format(def.best_ms, "%.0f") << " ms per best-view query.\n";
  if (cheapest) {
    md << "- Cheapest setting whose best-view regret stays under 1% of the range on every volume: **" << cheapest->knob
       << " = " << cheapest->value << "**, " << Format(cheapest->best_ms, "%.0f") << " ms per query, regret "
       << Format(cheapest->regret_frac * 100, "%.2f%%") << " mean / " << Format(cheapest->regret_max * 100, "%.2f%%") << " worst.\n";
  } else {
    md << "- No setting kept the best-view regret under 1% of the range on every volume.\n";
  }
  md << "\n## Presets\n\n| preset | image | bins | levels | step | estimator | ert | starts | evaluations (scan F + planes + max_evals) | tol | best-view ms | MI error | map ρ | regret mean | regret worst |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Preset& pr : Presets()) {
    for (const Agg& a : aggs) {
      if (a.knob != "preset" || a.value != pr.name) continue;
      md << "| " << pr.name << " | " << pr.width << "^2 | " << pr.value_bins << " | " << pr.colour_levels << " | "
         << pr.step_factor << " | " << ToString(pr.estimator) << " | " << pr.ert << " | " << pr.search.starts << " | "
         << pr.search.coarse_views << "+" << (pr.search.plane_views ? 3 * pr.search.plane_views - 6 : 0) << " + " << pr.search.max_evals << " | " << pr.search.tol_deg << " | " << Format(a.best_ms, "%.0f") << " | " << Format(a.mi_err_frac, "%.4f")
         << " | " << Format(a.rho, "%.3f") << " | " << Format(100 * a.regret_frac, "%.2f%%") << " | "
         << Format(100 * a.regret_max, "%.2f%%") << " |\n";
    }
  }
  if (k.with_strategies) {
    md << StrategySection(k.strategies, k.strategy_rows, k.dense_infos, k.dense,
                                 std::to_string(s.ref_size) + "^2, step " + Format(s.ref_step, "%g") +
                                     ", the default TF only: no R reference for tf_rainbow");
    std::ofstream(dir / "strategies.csv") << StrategyCsv(k.strategy_rows);
  }
  md << "\n## Plots\n\n![regret against time](regret_vs_time.png)\n\n![MI error against time](mi_error_vs_time.png)\n\n"
        "![map rank error against time](rank_error_vs_time.png)\n\n"
        "Per-volume figures: [results.csv](results.csv).\n";
  if (std::filesystem::exists(dir / "gpu.md")) {
    md << "\n## The GPU study\n\nIssue 12's case set on the CUDA engine (`accuracy_study --cases issue12 --engine cuda`, "
          "run on a device and merged with `--merge`): [gpu.md](gpu.md), rows in [gpu.csv](gpu.csv).\n";
  }
  md.close();
}

}  // namespace vopt::study
