#include "vopt/core/scene_settings.h"

#include <cmath>

#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"
#include "vopt/model/steering_table.h"

namespace vopt::core {

engine::Status ValidateSteeringOptions(const SteeringOptions& s, const std::string& field) {
  for (const auto& row : model::SteeringOptionTable()) {
    VOPT_RETURN_IF_ERROR(engine::CheckValue(row.spec, row.get(s), field + "." + row.spec.name));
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
