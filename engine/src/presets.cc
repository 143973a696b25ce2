#include "vopt/engine/presets.h"

#include "vopt/engine/engine.h"  // EngineKind
#include "vopt/engine/number_text.h"

namespace vopt::engine {

namespace {

std::vector<Preset> MakePresets() {
  std::vector<Preset> p(3);
  // The ViewConfig fields from the accuracy study's single-knob fronts
  // (docs/accuracy): 128 value bins ranked views better than 512 at small
  // images; 384^2 was the image knob's most accurate affordable point. The
  // search fields from issue 12's strategy comparison (same section).
  p[0].name = "fast";
  p[0].width = p[0].height = 128;
  p[0].value_bins = 128;
  p[0].step_factor = 1.0;
  p[0].coarse_views = 64;
  p[0].plane_views = 48;
  p[0].starts = 4;
  p[0].evals_per_start = 20;
  p[0].prune_rounds = 3;
  p[0].polish_evals = 10;
  p[0].max_evals = 4 * 20 + 10;
  p[0].tol_deg = 0.5;
  p[0].summary = "128^2, 128 bins, step 1; scan F(64) + 48 per plane, 4 basins x 20, polish 10, tol 0.5";
  p[1].name = "balanced";  // the defaults
  p[1].coarse_views = 128;
  p[1].plane_views = 96;
  p[1].starts = 6;
  p[1].evals_per_start = 25;
  p[1].prune_rounds = 3;
  p[1].polish_evals = 20;
  p[1].max_evals = 6 * 25 + 20;
  p[1].tol_deg = 0.25;
  p[1].summary = "256^2, 512 bins, step 0.5; scan F(128) + 96 per plane, 6 basins x 25, polish 20, tol 0.25";
  p[2].name = "accurate";
  p[2].width = p[2].height = 384;
  p[2].coarse_views = 256;
  p[2].plane_views = 96;
  p[2].starts = 8;
  p[2].evals_per_start = 30;
  p[2].prune_rounds = 3;
  p[2].polish_evals = 20;
  p[2].max_evals = 8 * 30 + 20;
  p[2].tol_deg = 0.25;
  p[2].summary = "384^2, 512 bins, step 0.5; scan F(256) + 96 per plane, 8 basins x 30, polish 20, tol 0.25";
  return p;
}

}  // namespace

OptimiserOptions DefaultSearch(EngineKind kind) {
  OptimiserOptions o;
  ApplyPreset(Presets(kind)[1], &o);
  return o;
}

// One table for every engine until the CUDA engine's study (accuracy_study
// --cases issue12 --engine cuda) has run on a device and chosen its search
// fields; the callers already pass the engine.
const std::vector<Preset>& Presets(EngineKind) {
  static const std::vector<Preset> presets = MakePresets();
  return presets;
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

void ApplyPreset(const Preset& p, OptimiserOptions* o) {
  o->coarse_views = p.coarse_views;
  o->scan_width = p.scan_width;
  o->scan_height = p.scan_height;
  o->plane_views = p.plane_views;
  o->starts = p.starts;
  o->max_evals = p.max_evals;
  o->evals_per_start = p.evals_per_start;
  o->prune_rounds = p.prune_rounds;
  o->polish_evals = p.polish_evals;
  o->tol_deg = p.tol_deg;
  o->speculate = p.speculate;
}

}  // namespace vopt::engine
