// Named accuracy/speed settings (`--preset fast|balanced|accurate`), chosen
// from the accuracy study's Pareto front (docs/accuracy/README.md has the
// measured time and error of each). A preset sets only the fields below;
// everything else keeps docs/spec.md's defaults, and options given explicitly
// after a preset override it.
#pragma once

#include <string>
#include <vector>

#include "vopt/engine/optimiser.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

struct Preset {
  std::string name;
  // ViewConfig fields.
  int width = 256, height = 256;
  int value_bins = 512;
  int colour_levels = 8;
  double step_factor = 0.5;
  Estimator estimator = Estimator::kAuto;  // the binning's (docs/spec.md §5)
  double ert = 0.0;
  // The search: the scan (coarse_views, scan_width/height, plane_views),
  // basins and budgets (starts, evals_per_start, max_evals, prune_rounds,
  // polish_evals), tol_deg and speculate are the preset's (SearchOverrides);
  // its other fields are OptimiserOptions' defaults and are not applied.
  OptimiserOptions search;
  // One line: what the study measured for it.
  std::string summary;
};

enum class EngineKind;  // vopt/engine/engine.h

// The default search of an engine, chosen from its accuracy study
// (docs/accuracy/README.md): the balanced preset's search fields
// (Presets(kind)[1]) on OptimiserOptions' other defaults. The CPU engine's
// (and kAuto's) are OptimiserOptions' initialisers; the CUDA engine's are
// the same with the scan at 128^2. Every layer that fills
// unset search options takes them from here.
OptimiserOptions DefaultSearch(EngineKind kind);

// The automatic search's latency budget of an engine's scenes that set none
// (SceneSettings::auto_budget_ms unset on the wire): kDefaultCudaAutoBudgetMs
// for CUDA, else kDefaultAutoBudgetMs (vopt/engine/limits.h).
double DefaultAutoBudgetMs(EngineKind kind);

// fast, balanced, accurate (in that order) for engine `kind` (kAuto: the
// CPU's). The image, metric and step fields are every engine's; the search
// fields come from each engine's own study (docs/accuracy/README.md for the
// CPU, docs/accuracy/gpu.md for CUDA: a view in a batch costs differently
// there, a launch on the GPU, a worker pool on the CPU). Thread-safe: the
// tables are built once and never change.
const std::vector<Preset>& Presets(EngineKind kind);
const std::vector<Preset>& Presets();  // the CPU engine's

// "fast|balanced|accurate" of engine `kind` (default the CPU's); anything
// else is INVALID_ARGUMENT naming the choices.
StatusOr<Preset> FindPreset(const std::string& name, EngineKind kind);
StatusOr<Preset> FindPreset(const std::string& name);

void ApplyPreset(const Preset& preset, ViewConfig* config);
// The search fields a preset sets (the scan, basins, budgets, tolerance,
// speculation), as overrides: the objective, seeds and the rest are left.
OptimiserOverrides SearchOverrides(const Preset& preset);
// *options with SearchOverrides(preset) applied.
void ApplyPreset(const Preset& preset, OptimiserOptions* options);

}  // namespace vopt::engine
