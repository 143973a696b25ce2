#include "vopt/engine/presets.h"

namespace vopt::engine {

namespace {

// The study measured each preset's budget as a total that counted the coarse
// scan; max_evals now counts the Nelder-Mead evaluations after the scan only,
// so each preset keeps its measured search with its old total minus its
// scan (at least 12: a start's simplex and a few steps).
constexpr int NelderMeadBudget(int old_total, int coarse_views) {
  return old_total - coarse_views > 12 ? old_total - coarse_views : 12;
}

std::vector<Preset> MakePresets() {
  std::vector<Preset> p(3);
  // Chosen from the accuracy study's single-knob fronts (docs/accuracy):
  // one Nelder-Mead start beat three on both time and regret; 128 value bins
  // ranked views better than 512 at small images; 384^2 was the image knob's
  // most accurate point that stays affordable.
  p[0].name = "fast";
  p[0].width = p[0].height = 128;
  p[0].value_bins = 128;
  p[0].step_factor = 1.0;
  p[0].starts = 1;
  p[0].max_evals = NelderMeadBudget(60, p[0].coarse_views);  // 28
  p[0].tol_deg = 1.0;
  p[0].summary = "128^2, 128 bins, step 1, 1 start, 60 evaluations (32 scan + 28)";
  p[1].name = "balanced";
  p[1].starts = 1;
  p[1].max_evals = NelderMeadBudget(100, p[1].coarse_views);  // 68, the default
  p[1].summary = "256^2, 512 bins, step 0.5, 1 start, 100 evaluations (32 scan + 68)";
  p[2].name = "accurate";
  p[2].width = p[2].height = 384;
  p[2].starts = 2;
  p[2].max_evals = NelderMeadBudget(150, p[2].coarse_views);  // 118
  p[2].tol_deg = 0.25;
  p[2].summary = "384^2, 512 bins, step 0.5, 2 starts, 150 evaluations (32 scan + 118)";
  return p;
}

}  // namespace

const std::vector<Preset>& Presets() {
  static const std::vector<Preset> presets = MakePresets();
  return presets;
}

StatusOr<Preset> FindPreset(const std::string& name) {
  std::string names;
  for (const Preset& p : Presets()) {
    if (p.name == name) return p;
    names += (names.empty() ? "" : ", ") + p.name;
  }
  return InvalidArgument("preset '" + name + "' unknown: expected " + names);
}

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
}

}  // namespace vopt::engine
