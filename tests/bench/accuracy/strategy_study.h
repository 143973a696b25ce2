// The accuracy study's search strategies side by side (issue 12): per case
// (volume, transfer function, image size) the dense reference under the
// query's own settings (engine::ReferenceScan: F(2000) refined), then every
// strategy; search regret against that reference, setting error against the
// study's high-resolution reference configuration R (filled in by the
// caller, which owns R).
#pragma once

#include <string>
#include <vector>

#include "study_util.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/reference.h"

namespace vopt::study {

struct Strategy {
  std::string name;
  OptimiserOptions options;
  // The scan's image as a fraction of the query's side (0: the query's).
  double scan_scale = 0;
};

// The strategies compared: the old default first.
std::vector<Strategy> Strategies(bool quick);

struct StrategyRow {
  std::string case_name, strategy;
  int size = 0;
  double search_regret = 0;   // fraction of the dense reference's range
  double search_regret_bits = 0;
  double ms = 0;              // summed engine time of the views evaluated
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

// One case: the dense reference under `query`, then each strategy.
std::vector<StrategyRow> RunStrategies(Evaluator& ev, const ViewConfig& query, const std::vector<Strategy>& strategies,
                                       const ReferenceOptions& dense, const std::string& case_name,
                                       DenseInfo* info);

// The README section (markdown) and the CSV of every row.
std::string StrategySection(const std::vector<Strategy>& strategies, const std::vector<StrategyRow>& rows,
                            const std::vector<DenseInfo>& dense, const ReferenceOptions& dense_options,
                            const std::string& r_label);
std::string StrategyCsv(const std::vector<StrategyRow>& rows);

}  // namespace vopt::study
