#include "vopt/core/scene_settings.h"

#include <cmath>

#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"

namespace vopt::core {

engine::Status ValidateSteeringOptions(const SteeringOptions& s, const std::string& field) {
  if (!std::isfinite(s.switch_margin) || s.switch_margin < 0 || s.switch_margin > 1) {
    return engine::InvalidArgument(field + ".switch_margin " + engine::NumberText(s.switch_margin) +
                                   " invalid: must be in [0, 1] (a fraction of the MI range)");
  }
  if (!std::isfinite(s.max_turn_deg) || s.max_turn_deg < 0 || s.max_turn_deg > 180) {
    return engine::InvalidArgument(field + ".max_turn_deg " + engine::NumberText(s.max_turn_deg) +
                                   " invalid: must be in [0, 180] (0: no limit)");
  }
  if (s.path_points < 0 || s.path_points > 64) {
    return engine::InvalidArgument(field + ".path_points " + std::to_string(s.path_points) +
                                   " invalid: must be in [0, 64]");
  }
  if (!std::isfinite(s.min_change) || s.min_change < 0 || s.min_change > 1) {
    return engine::InvalidArgument(field + ".min_change " + engine::NumberText(s.min_change) +
                                   " invalid: must be in [0, 1] (a total-variation distance; 0: always search)");
  }
  return engine::Status::Ok();
}

engine::Status ValidateSceneSettings(const SceneSettings& s, const std::string& field) {
  VOPT_RETURN_IF_ERROR(engine::ValidateViewConfig(s.view).WithContext(field));
  VOPT_RETURN_IF_ERROR(engine::ValidateOptimiserOptions(s.optimiser).WithContext(field + ".optimiser"));
  if (s.history_size < 1 || s.history_size > engine::kMaxHistorySize) {
    return engine::InvalidArgument(field + ".history_size " + std::to_string(s.history_size) +
                                   " invalid: must be in [1, " + std::to_string(engine::kMaxHistorySize) + "]");
  }
  if (!std::isfinite(s.auto_budget_ms) || s.auto_budget_ms < 0 || s.auto_budget_ms > engine::kMaxPoseBudgetMs) {
    return engine::InvalidArgument(field + ".auto_budget_ms " + engine::NumberText(s.auto_budget_ms) +
                                   " invalid: must be in [0, " + engine::NumberText(engine::kMaxPoseBudgetMs) +
                                   "] ms (0: none)");
  }
  return ValidateSteeringOptions(s.steering, field + ".steering");
}

}  // namespace vopt::core
