#include "strategy_study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "vopt/engine/presets.h"

namespace vopt::study {
namespace {

std::string F(double v, const char* f) {
  if (!std::isfinite(v)) return "–";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// scan views, scan scale (negative: an absolute scan side), basins, evaluations per start, polish, prune rounds.
Strategy Make(int scan, double scale, int basins, int per_start, int polish, int prune, bool spec = false,
              double tol = 0.5, int planes = 0) {
  Strategy s;
  OptimiserOptions& o = s.options;
  o = OptimiserOptions{};
  o.coarse_views = scan;
  o.plane_views = planes;
  o.starts = basins;
  o.evals_per_start = per_start;
  o.polish_evals = polish;
  o.prune_rounds = prune;
  o.max_evals = basins * per_start + polish;
  o.speculate = spec;
  o.tol_deg = tol;
  s.scan_scale = scale;
  s.name = "F" + std::to_string(scan) + (planes ? "+P" + std::to_string(planes) : "") +
           (scale > 0 ? "@" + F(scale, "%g") + "x" : scale < 0 ? "@" + F(-scale, "%g") + "^2" : "") + " b" +
           std::to_string(basins) + " " + std::to_string(per_start) + "/start" +
           (polish ? " +polish " + std::to_string(polish) : "") + (prune ? " prune@" + std::to_string(prune) : "") +
           (tol != 0.5 ? " tol " + F(tol, "%g") : "") + (spec ? " spec" : "");
  return s;
}

// tests/bench/search_sweep_gpu.sh's candidates (the CLI's defaults: 96 plane
// views, prune after 3 rounds, tol 0.25 deg), the scan at an absolute side.
void AddGpuCandidates(std::vector<Strategy>* s, bool quick) {
  if (!quick) {
    s->push_back(Make(128, -128, 6, 25, 20, 3, false, 0.25, 96));
    s->push_back(Make(128, -128, 4, 15, 10, 3, false, 0.25, 96));
  }
  s->push_back(Make(128, -64, 4, 15, 10, 3, false, 0.25, 96));
  if (!quick) {
    s->push_back(Make(128, -128, 4, 15, 10, 3, false, 0.25, 48));
    s->push_back(Make(128, -128, 3, 20, 10, 3, true, 0.25, 96));
    s->push_back(Make(128, -128, 6, 25, 20, 3, true, 0.25, 96));
    s->push_back(Make(128, -128, 4, 15, 10, 3, true, 0.25, 96));
  }
  s->push_back(Make(256, -64, 3, 12, 8, 3, true, 0.25, 48));
  if (!quick) s->push_back(Make(256, -128, 4, 15, 10, 3, true, 0.25, 96));
}

// One strategy's figures over the rows of one image size.
struct Summary {
  std::string strategy;
  int cases = 0, over_1pct = 0;
  double regret_mean = 0, regret_p95 = NAN, regret_worst = NAN, setting_mean = 0, setting_worst = NAN;
  double ms_mean = 0, evals_mean = 0, batches_mean = 0, pruned_mean = 0, wall_median = NAN;
  // The query's time the targets are read against: the median wall time
  // where measured, else the engine's summed view time.
  double Ms() const { return std::isfinite(wall_median) ? wall_median : ms_mean; }
};

Summary Summarise(const std::vector<StrategyRow>& rows, const std::string& strategy, int size) {
  Summary x;
  x.strategy = strategy;
  std::vector<double> reg, set, wall;
  for (const auto& r : rows) {
    if (r.size != size || r.strategy != strategy) continue;
    reg.push_back(r.search_regret);
    set.push_back(r.setting_error);
    if (r.wall_ms >= 0) wall.push_back(r.wall_ms);
    x.ms_mean += r.ms;
    x.evals_mean += r.evaluations;
    x.batches_mean += r.batches;
    x.pruned_mean += r.pruned;
    x.over_1pct += r.search_regret > 0.01;
  }
  x.cases = static_cast<int>(reg.size());
  if (x.cases == 0) return x;
  const double n = x.cases;
  for (double v : reg) x.regret_mean += v / n;
  for (double v : set) x.setting_mean += v / n;
  x.regret_p95 = Percentile(reg, 0.95);
  x.regret_worst = *std::max_element(reg.begin(), reg.end());
  x.setting_worst = *std::max_element(set.begin(), set.end());
  x.ms_mean /= n;
  x.evals_mean /= n;
  x.batches_mean /= n;
  x.pruned_mean /= n;
  x.wall_median = Percentile(wall, 0.5);
  return x;
}

bool Meets(const Summary& x, const SearchTarget& t) {
  return x.regret_p95 <= t.regret_p95 && x.regret_worst <= t.regret_worst && x.Ms() <= t.ms;
}

// For each of issue 12's targets, the cheapest strategy that meets it, or
// where none does, the most accurate (by p95) within its time.
std::string ChoiceLines(const std::vector<Summary>& summaries) {
  std::ostringstream md;
  for (const SearchTarget& t : kSearchTargets) {
    const Summary* best = nullptr;
    for (const Summary& x : summaries) {
      if (Meets(x, t) && (!best || x.Ms() < best->Ms())) best = &x;
    }
    md << "- Target *" << t.name << "* (search regret p95 <= " << F(100 * t.regret_p95, "%g") << "%";
    if (t.regret_worst < 1) md << ", worst <= " << F(100 * t.regret_worst, "%g") << "%";
    md << ", <= " << F(t.ms, "%g") << " ms): ";
    if (best) {
      md << "cheapest that meets it **" << best->strategy << "** (p95 " << F(100 * best->regret_p95, "%.2f")
         << "%, worst " << F(100 * best->regret_worst, "%.2f") << "%, " << F(best->Ms(), "%.1f") << " ms).\n";
      continue;
    }
    const Summary* nearest = nullptr;  // the most accurate within the time
    for (const Summary& x : summaries) {
      if (x.Ms() <= t.ms && (!nearest || x.regret_p95 < nearest->regret_p95)) nearest = &x;
    }
    md << "**none meets it**";
    if (nearest) {
      md << "; the most accurate within " << F(t.ms, "%g") << " ms is " << nearest->strategy << " (p95 "
         << F(100 * nearest->regret_p95, "%.2f") << "%, worst " << F(100 * nearest->regret_worst, "%.2f") << "%, "
         << F(nearest->Ms(), "%.1f") << " ms)";
    }
    md << ".\n";
  }
  return md.str() + "\n";
}

}  // namespace

std::string Format(double v, const char* f) { return F(v, f); }

std::vector<Strategy> Strategies(bool quick, bool gpu_candidates, engine::EngineKind kind) {
  std::vector<Strategy> s;
  Strategy legacy;
  legacy.name = "old default: F32 b1, 68 NM evals";
  legacy.options.coarse_views = 32;
  legacy.options.plane_views = 0;
  legacy.options.starts = 1;
  legacy.options.max_evals = 68;
  legacy.options.evals_per_start = 0;
  legacy.options.prune_rounds = 0;
  legacy.options.polish_evals = 0;
  legacy.options.tol_deg = 0.5;
  s.push_back(legacy);
  Strategy now;
  now.name = "default (this commit)";
  now.options = engine::DefaultSearch(kind);  // the engine's
  s.push_back(now);
  // Whether the plane views still pay for themselves (issue 34: they were
  // added to find the nearest estimate's voxel-plane ridges).
  Strategy no_planes = now;
  no_planes.name = "default without plane views";
  no_planes.options.plane_views = 0;
  s.push_back(no_planes);
  for (const Preset& p : Presets(kind)) {
    if (p.name == "balanced") continue;  // the default's search
    Strategy pr;
    pr.name = "preset " + p.name + " (search only)";
    ApplyPreset(p, &pr.options);
    pr.scan_scale = p.search.scan_width > 0 ? -p.search.scan_width : 0;  // negative: an absolute scan side
    s.push_back(pr);
  }
  if (quick) {
    s.push_back(Make(64, 0.5, 3, 20, 10, 3));
    if (gpu_candidates) AddGpuCandidates(&s, quick);
    return s;
  }
  s.push_back(Make(32, 0, 3, 25, 0, 0));
  s.push_back(Make(256, 0, 8, 20, 10, 3));
  s.push_back(Make(128, 0, 6, 25, 10, 3, false, 0.5, 96));
  s.push_back(Make(128, 0, 6, 25, 20, 3, false, 0.25, 24));
  s.push_back(Make(128, 0.5, 6, 25, 20, 3, false, 0.25, 96));
  s.push_back(Make(128, 0, 6, 25, 20, 3, true, 0.25, 96));
  if (gpu_candidates) AddGpuCandidates(&s, quick);
  return s;
}

std::vector<StrategyRow> RunStrategies(Evaluator& ev, const ViewConfig& query, const std::vector<Strategy>& strategies,
                                       const ReferenceOptions& dense, const std::string& case_name,
                                       DenseInfo* info, const WallTiming* timing) {
  const int size = query.camera.width;
  double dense_ms = 0;
  const ReferenceResult ref = Take(ReferenceScan(ev.Batch(query, &dense_ms), dense), "dense reference " + case_name);
  *info = {case_name, size, ref.best_bits, ref.range_bits(), dense_ms, ref.evaluations};
  std::vector<StrategyRow> rows;
  for (const Strategy& s : strategies) {
    OptimiserOptions o = s.options;
    if (s.scan_scale != 0) {
      const int side = s.scan_scale < 0 ? static_cast<int>(-s.scan_scale)
                                        : std::max(8, static_cast<int>(std::lround(size * s.scan_scale)));
      o.scan_width = o.scan_height = side;
    }
    const ViewConfig scan = ScanConfig(query, o);
    double ms = 0, wall_ms = -1;
    BestViewResult r;
    if (timing) {
      std::vector<double> walls;
      for (int rep = 0; rep < std::max(1, timing->reps); ++rep) {
        double rep_ms = 0;
        auto direct = [&](const ViewConfig& c) -> BatchEvaluator {
          return [&, c](std::span<const Pose> p) {
            auto views = timing->engine->EvaluateViews(*timing->volume, c, p);
            if (views.ok()) {
              for (const auto& v : *views) rep_ms += v.elapsed_ms;
            }
            return views;
          };
        };
        const auto t0 = std::chrono::steady_clock::now();
        auto found = Take(FindBestView(direct(query), o, direct(scan)), s.name + " " + case_name);
        walls.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (rep == 0) {
          r = std::move(found);
          ms = rep_ms;
        }
      }
      wall_ms = Percentile(walls, 0.5);
    } else {
      r = Take(FindBestView(ev.Batch(query, &ms), o, ev.Batch(scan, &ms)), s.name + " " + case_name);
    }
    const Regret g = ComputeRegret(ref, r.pose, r.best.mi.mi_bits);
    StrategyRow row;
    row.case_name = case_name;
    row.strategy = s.name;
    row.size = size;
    row.search_regret = g.fraction;
    row.search_regret_bits = g.bits;
    row.ms = ms;
    row.wall_ms = wall_ms;
    row.evaluations = r.evaluations;
    row.batches = r.batches;
    row.rounds = r.rounds;
    row.pruned = r.pruned;
    row.pose = r.pose;
    rows.push_back(row);
    std::fprintf(stderr, "  %-44s %4d^2 regret %6.2f%%  %7.1f ms  %3d evals  %3d batches%s\n", s.name.c_str(), size,
                 100 * g.fraction, ms, r.evaluations, r.batches,
                 wall_ms >= 0 ? ("  wall " + F(wall_ms, "%.1f") + " ms").c_str() : "");
  }
  return rows;
}

std::string StrategySection(const std::vector<Strategy>& strategies, const std::vector<StrategyRow>& rows,
                            const std::vector<DenseInfo>& dense, const ReferenceOptions& d, const std::string& r_label,
                            const std::string& cases_label) {
  std::ostringstream md;
  std::vector<int> sizes;
  for (const auto& r : rows) {
    if (std::find(sizes.begin(), sizes.end(), r.size) == sizes.end()) sizes.push_back(r.size);
  }
  std::map<int, int> cases;  // distinct case names per size
  std::map<int, std::vector<std::string>> names;
  for (const auto& r : rows) {
    auto& n = names[r.size];
    if (std::find(n.begin(), n.end(), r.case_name) == n.end()) n.push_back(r.case_name), ++cases[r.size];
  }
  md << "## Search strategies side by side (issue 12)\n\n"
     << "- Cases: " << (cases_label.empty() ? "every volume × transfer function above" : cases_label) << " at ";
  for (size_t i = 0; i < sizes.size(); ++i) md << (i ? ", " : "") << sizes[i] << "^2 (" << cases[sizes[i]] << " cases)";
  md << "; the other settings at the defaults.\n"
     << "- **Search regret**: the dense reference under the *same* settings (F(" << d.scan_views << ") + " << d.plane_views
     << " views on each coordinate circle, refined by "
     << "Nelder–Mead from its best " << d.refine_starts << " distinct views, " << d.refine_max_evals
     << " evaluations each, tol " << d.refine_tol_deg
     << "°) minus the MI at the returned pose, as a fraction of that scan's range (negative: the search beat it).\n"
     << "- **Setting error**: the same at the returned pose but under the reference configuration R (" << r_label
     << "), as a fraction of R's range: what the settings themselves cost.\n"
     << "- ms: the engine's per-view times summed over the views the query evaluated (its scan at the scan's "
     << "resolution), the mean over cases; evals: every evaluation, the scan's included; batches: evaluator calls "
     << "(launches on a GPU); wall ms: the median over cases of each case's median wall time of the query over the "
     << "engine API (FindBestView with an unmemoised evaluator; – where not measured).\n"
     << "- Strategy names: F*n*[@*s*x] = a Fibonacci scan of *n* views [at *s* times the query's side], b*k* = *k* "
     << "basins (distinct by 1.5 scan spacings), +P*q* = *q* views on each coordinate great circle added to the scan, "
     << "*m*/start = evaluations per start, +polish *p* = a final "
     << "Nelder–Mead run of at most *p* evaluations from the best, prune@*r* = a start behind the best by more than "
     << "5% of the scan's range after *r* rounds stops, spec = speculation.\n\n";
  for (int size : sizes) {
    md << "### " << size << "^2\n\n"
       << "| strategy | search regret mean | p95 | worst | cases > 1% | setting error mean | worst | ms mean | evals | "
          "batches | pruned | wall ms |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    std::vector<Summary> summaries;
    for (const Strategy& s : strategies) {
      const Summary x = Summarise(rows, s.name, size);
      if (x.cases == 0) continue;
      summaries.push_back(x);
      md << "| " << s.name << " | " << F(100 * x.regret_mean, "%.2f%%") << " | " << F(100 * x.regret_p95, "%.2f%%")
         << " | " << F(100 * x.regret_worst, "%.2f%%") << " | " << x.over_1pct << "/" << x.cases << " | "
         << F(100 * x.setting_mean, "%.2f%%") << " | " << F(100 * x.setting_worst, "%.2f%%") << " | "
         << F(x.ms_mean, "%.0f") << " | " << F(x.evals_mean, "%.0f") << " | " << F(x.batches_mean, "%.1f") << " | "
         << F(x.pruned_mean, "%.1f") << " | " << F(x.wall_median, "%.1f") << " |\n";
    }
    md << "\n" << ChoiceLines(summaries);
    double dms = 0, dev = 0;
    int dn = 0;
    for (const auto& x : dense) {
      if (x.size != size) continue;
      dms += x.ms;
      dev += x.evaluations;
      ++dn;
    }
    if (dn == 0) {
      md << "\n";  // merged from CSVs: the dense reference's cost is in each shard's own section
      continue;
    }
    md << "\nThe dense reference itself: " << F(dms / std::max(dn, 1), "%.0f") << " ms, "
       << F(dev / std::max(dn, 1), "%.0f") << " evaluations per case.\n\n";
  }
  return md.str();
}

std::string StrategyCsv(const std::vector<StrategyRow>& rows) {
  std::ostringstream csv;
  csv << "case,size,strategy,search_regret_frac,search_regret_bits,setting_error_frac,ms,wall_ms,evaluations,batches,"
         "rounds,pruned,theta,phi\n";
  for (const auto& r : rows) {
    csv << '"' << r.case_name << "\"," << r.size << ",\"" << r.strategy << "\"," << F(r.search_regret, "%.6f") << ','
        << F(r.search_regret_bits, "%.6f") << ',' << F(r.setting_error, "%.6f") << ',' << F(r.ms, "%.1f") << ','
        << (r.wall_ms >= 0 ? F(r.wall_ms, "%.2f") : "") << ','
        << r.evaluations << ',' << r.batches << ',' << r.rounds << ',' << r.pruned << ',' << F(r.pose.theta, "%.6f")
        << ',' << F(r.pose.phi, "%.6f") << "\n";
  }
  return csv.str();
}

}  // namespace vopt::study
