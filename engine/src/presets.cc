#include "vopt/engine/presets.h"

#include <array>

#include "vopt/engine/engine.h"  // EngineKind
#include "vopt/engine/limits.h"
#include "vopt/engine/number_text.h"

namespace vopt::engine {

namespace {

// A preset's search fields (OptimiserOptions): a Fibonacci scan of `coarse`
// views (at scan_side^2, 0: the query's image) plus `planes` views on each
// coordinate great circle, `starts` basins climbed in lock-step for
// `per_start` evaluations each (pruned after 3 rounds), then a polish of
// `polish` evaluations.
struct Search {
  int coarse, scan_side, planes, starts, per_start, polish;
  double tol;
  bool speculate;
};

// The one line a preset is listed with: its fields, in the order above.
std::string Summary(const Preset& p) {
  const OptimiserOptions& o = p.search;
  std::string s = std::to_string(p.width) + "^2, " + std::to_string(p.value_bins) + " bins, step " +
                  NumberText(p.step_factor, 6) + "; scan F(" + std::to_string(o.coarse_views) + ") + " +
                  std::to_string(o.plane_views) + " per plane";
  if (o.scan_width > 0) s += " at " + std::to_string(o.scan_width) + "^2";
  s += ", " + std::to_string(o.starts) + " basins x " + std::to_string(o.evals_per_start) + ", polish " +
       std::to_string(o.polish_evals) + ", tol " + NumberText(o.tol_deg, 6);
  if (o.speculate) s += ", speculative";
  return s;
}

// The ViewConfig fields, every engine's, from the accuracy study's
// single-knob fronts (docs/accuracy): 128 value bins ranked views better
// than 512 at small images; 384^2 was the image knob's most accurate
// affordable point.
std::vector<Preset> ViewFields() {
  std::vector<Preset> p(3);
  p[0].name = "fast";
  p[0].width = p[0].height = 128;
  p[0].value_bins = 128;
  p[0].step_factor = 1.0;
  p[1].name = "balanced";  // the defaults
  p[2].name = "accurate";
  p[2].width = p[2].height = 384;
  return p;
}

// fast, balanced, accurate: ViewFields() with these searches.
std::vector<Preset> MakePresets(const std::array<Search, 3>& searches) {
  std::vector<Preset> p = ViewFields();
  for (size_t i = 0; i < p.size(); ++i) {
    const Search& x = searches[i];
    OptimiserOptions& o = p[i].search;
    o.coarse_views = x.coarse;
    o.scan_width = o.scan_height = x.scan_side;
    o.plane_views = x.planes;
    o.starts = x.starts;
    o.evals_per_start = x.per_start;
    o.prune_rounds = 3;
    o.polish_evals = x.polish;
    o.max_evals = x.starts * x.per_start + x.polish;
    o.tol_deg = x.tol;
    o.speculate = x.speculate;
    p[i].summary = Summary(p[i]);
  }
  return p;
}

// The search OptimiserOptions' defaults make (their one definition).
Search DefaultsSearch() {
  const OptimiserOptions o;
  return {o.coarse_views, o.scan_width, o.plane_views, o.starts, o.evals_per_start, o.polish_evals, o.tol_deg, o.speculate};
}

// The searches: issue 12's strategy comparison on the CPU
// (docs/accuracy/README.md); the balanced one is OptimiserOptions' defaults.
std::array<Search, 3> CpuSearches() {
  return {{
      {64, 0, 48, 4, 20, 10, 0.5, false},
      DefaultsSearch(),
      {256, 0, 96, 8, 30, 20, 0.25, false},
  }};
}

// The CUDA engine's searches: issue 12's study on the GPU (accuracy_study
// --cases issue12 --engine cuda, an H100, docs/accuracy/gpu.md). At 512^2
// the CPU's default search (a scan at the query's image) meets the accurate
// target (search regret p95 <= 0.5 %) in 42 ms; the same search with its
// scan at 128^2 meets the default's (p95 <= 1 %, worst <= 3 %, <= 30 ms) in
// 22 ms; four basins of 15 with a polish of 10, speculative, is the fast one
// (13 ms, worst 2.5 %).
std::array<Search, 3> CudaSearches() {
  const Search cpu_default = DefaultsSearch();
  Search balanced = cpu_default;
  balanced.scan_side = 128;
  return {{
      {128, 128, 96, 4, 15, 10, 0.25, true},
      balanced,
      cpu_default,
  }};
}

}  // namespace

const std::vector<Preset>& Presets(EngineKind kind) {
  static const std::vector<Preset> cpu = MakePresets(CpuSearches());
  static const std::vector<Preset> cuda = MakePresets(CudaSearches());
  return kind == EngineKind::kCuda ? cuda : cpu;
}

OptimiserOptions DefaultSearch(EngineKind kind) {
  OptimiserOptions o;
  ApplyPreset(Presets(kind)[1], &o);
  return o;
}

double DefaultAutoBudgetMs(EngineKind kind) {
  return kind == EngineKind::kCuda ? kDefaultCudaAutoBudgetMs : kDefaultAutoBudgetMs;
}

const std::vector<Preset>& Presets() { return Presets(EngineKind::kCpu); }

StatusOr<Preset> FindPreset(const std::string& name, EngineKind kind) {
  std::string names;
  for (const Preset& p : Presets(kind)) {
    if (p.name == name) return p;
    names += (names.empty() ? "" : ", ") + p.name;
  }
  return InvalidArgument("preset '" + Printable(name) + "' unknown: expected " + names);
}

StatusOr<Preset> FindPreset(const std::string& name) { return FindPreset(name, EngineKind::kCpu); }

void ApplyPreset(const Preset& p, ViewConfig* c) {
  c->camera.width = p.width;
  c->camera.height = p.height;
  c->metric.value_bins = p.value_bins;
  c->metric.colour_levels = p.colour_levels;
  c->metric.step_factor = p.step_factor;
  c->metric.estimator = p.estimator;
  c->metric.ert = p.ert;
}

OptimiserOverrides SearchOverrides(const Preset& p) {
  OptimiserOverrides o = OverridesOf(p.search);
  // Not the preset's: the query's or the defaults' stay.
  o.objective.reset();
  o.initial_step_deg.reset();
  o.basin_sep_deg.reset();
  o.prune_margin.reset();
  return o;
}

void ApplyPreset(const Preset& p, OptimiserOptions* o) { *o = ApplyOverrides(*o, SearchOverrides(p)); }

}  // namespace vopt::engine
