#include "vopt/engine/presets.h"

#include "vopt/engine/engine.h"  // EngineKind
#include "vopt/engine/number_text.h"

namespace vopt::engine {

namespace {

// A preset's search fields (OptimiserOptions): a Fibonacci scan of `coarse`
// views (at scan_side^2, 0: the query's image) plus `planes` views on each
// coordinate great circle, `starts` basins climbed in lock-step for
// `per_start` evaluations each, then a polish of `polish`.
void SetSearch(Preset* p, int coarse, int scan_side, int planes, int starts, int per_start, int polish, double tol,
               bool speculate) {
  p->coarse_views = coarse;
  p->scan_width = p->scan_height = scan_side;
  p->plane_views = planes;
  p->starts = starts;
  p->evals_per_start = per_start;
  p->prune_rounds = 3;
  p->polish_evals = polish;
  p->max_evals = starts * per_start + polish;
  p->tol_deg = tol;
  p->speculate = speculate;
}

// The one line a preset is listed with: its fields, in the order above.
std::string Summary(const Preset& p) {
  std::string s = std::to_string(p.width) + "^2, " + std::to_string(p.value_bins) + " bins, step " +
                  NumberText(p.step_factor, 6) + "; scan F(" + std::to_string(p.coarse_views) + ") + " +
                  std::to_string(p.plane_views) + " per plane";
  if (p.scan_width > 0) s += " at " + std::to_string(p.scan_width) + "^2";
  s += ", " + std::to_string(p.starts) + " basins x " + std::to_string(p.evals_per_start) + ", polish " +
       std::to_string(p.polish_evals) + ", tol " + NumberText(p.tol_deg, 6);
  if (p.speculate) s += ", speculative";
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

// The CPU engine's search fields: issue 12's strategy comparison on the CPU
// (docs/accuracy/README.md); the balanced one is OptimiserOptions' defaults.
std::vector<Preset> MakeCpuPresets() {
  std::vector<Preset> p = ViewFields();
  SetSearch(&p[0], 64, 0, 48, 4, 20, 10, 0.5, false);
  SetSearch(&p[1], 128, 0, 96, 6, 25, 20, 0.25, false);
  SetSearch(&p[2], 256, 0, 96, 8, 30, 20, 0.25, false);
  for (Preset& x : p) x.summary = Summary(x);
  return p;
}

// The CUDA engine's: fewer, larger launches. The scan at 128^2 or 64^2 (a
// view there costs a sixteenth of one at 512^2, and one launch carries the
// whole scan), lock-step Nelder-Mead with speculation (one launch a round
// for every start), fewer basins and rounds than the CPU's. Chosen for
// issue 12's targets (default <= 30 ms at 256^3, 512^2 on an H100) and
// measured by accuracy_study --cases issue12 --engine cuda (docs/accuracy).
std::vector<Preset> MakeCudaPresets() {
  std::vector<Preset> p = ViewFields();
  SetSearch(&p[0], 256, 64, 48, 3, 12, 8, 0.25, true);
  SetSearch(&p[1], 128, 128, 96, 4, 15, 10, 0.25, true);
  SetSearch(&p[2], 128, 128, 96, 6, 25, 20, 0.25, true);
  for (Preset& x : p) x.summary = Summary(x);
  return p;
}

}  // namespace

OptimiserOptions DefaultSearch(EngineKind kind) {
  OptimiserOptions o;
  ApplyPreset(Presets(kind)[1], &o);
  return o;
}

const std::vector<Preset>& Presets(EngineKind kind) {
  static const std::vector<Preset> cpu = MakeCpuPresets();
  static const std::vector<Preset> cuda = MakeCudaPresets();
  return kind == EngineKind::kCuda ? cuda : cpu;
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
  OptimiserOverrides o;
  o.coarse_views = p.coarse_views;
  o.scan_width = p.scan_width;
  o.scan_height = p.scan_height;
  o.plane_views = p.plane_views;
  o.starts = p.starts;
  o.max_evals = p.max_evals;
  o.evals_per_start = p.evals_per_start;
  o.prune_rounds = p.prune_rounds;
  o.polish_evals = p.polish_evals;
  o.tol_deg = p.tol_deg;
  o.speculate = p.speculate;
  return o;
}

void ApplyPreset(const Preset& p, OptimiserOptions* o) { *o = ApplyOverrides(*o, SearchOverrides(p)); }

}  // namespace vopt::engine
