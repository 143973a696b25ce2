// The accuracy study's search strategies side by side (issue 12): per case
// (volume, transfer function, image size) the dense reference under the
// query's own settings (engine::ReferenceScan: F(2000) refined), then every
// strategy; search regret against that reference, setting error against the
// study's high-resolution reference configuration R (filled in by the
// caller, which owns R).
#pragma once

#include <string>
#include <vector>

#include "sample_stats.h"
#include "study_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/reference.h"

namespace vopt::study {

// Issue 12's targets for a preset's search, read on each image size's
// rows: search regret's 95th percentile and worst (fractions of the dense
// reference's range; a worst of 1: no bound) and the query's time in ms
// (the median wall time where measured, else the engine's).
struct SearchTarget {
  const char* name;
  double regret_p95, regret_worst, ms;
};
inline constexpr SearchTarget kSearchTargets[] = {
    {"default", 0.01, 0.03, 30},
    {"accurate", 0.005, 1.0, 150},
};

struct Strategy {
  std::string name;
  OptimiserOptions options;
  // The scan's image as a fraction of the query's side (0: the query's).
  double scan_scale = 0;
};

// The strategies compared: the old default first; gpu_candidates adds those
// of tests/bench/search_sweep_gpu.sh (a scan at 128^2 or 64^2 absolute).
std::vector<Strategy> Strategies(bool quick, bool gpu_candidates = false,
                                 engine::EngineKind kind = engine::EngineKind::kCpu);

using testing::Percentile;  // tests/sample_stats.h
// printf formatting ("–" for a non-finite value).
std::string Format(double v, const char* f);

struct StrategyRow {
  std::string case_name, strategy;
  int size = 0;
  double search_regret = 0;   // fraction of the dense reference's range
  double search_regret_bits = 0;
  double ms = 0;              // summed engine time of the views evaluated
  double wall_ms = -1;        // median wall time of the query over the engine API (< 0: not measured)
  int evaluations = 0, batches = 0, rounds = 0, pruned = 0;
  Pose pose;
  double at_r_bits = 0;       // MI under R at the returned pose (caller)
  double setting_error = 0;   // fraction of R's range (caller)
};

struct DenseInfo {
  std::string case_name;
  int size = 0;
  double best = 0, range = 0, ms = 0;
  int evaluations = 0;
};

// Wall timing of each strategy: `reps` runs with evaluators straight to the
// engine (no memo), the median kept; the first run's answer is the row's.
struct WallTiming {
  Engine* engine = nullptr;
  const ResidentVolume* volume = nullptr;
  int reps = 3;
};

// One case: the dense reference under `query`, then each strategy (through
// `ev`, its memo shared with the reference, unless `timing` is given).
std::vector<StrategyRow> RunStrategies(Evaluator& ev, const ViewConfig& query, const std::vector<Strategy>& strategies,
                                       const ReferenceOptions& dense, const std::string& case_name,
                                       DenseInfo* info, const WallTiming* timing = nullptr);

// The README section (markdown) and the CSV of every row.
std::string StrategySection(const std::vector<Strategy>& strategies, const std::vector<StrategyRow>& rows,
                            const std::vector<DenseInfo>& dense, const ReferenceOptions& dense_options,
                            const std::string& r_label, const std::string& cases_label = "");
std::string StrategyCsv(const std::vector<StrategyRow>& rows);

}  // namespace vopt::study
