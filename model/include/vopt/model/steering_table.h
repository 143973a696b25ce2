// The steering options (docs/design.md "Steering"), one row each: the one
// definition of each option's name, type, domain, unit and doc (defaults:
// SceneSettings{}.steering). core::ValidateSteeringOptions, the wire
// conversion, 'vopt options' (docs/interface.md's steering table, checked by
// a test) and the Python package's check iterate it. A new option: a member
// of SteeringOptions, a wire field of the same name in
// vopt.v1.SteeringOptions, and a row here.
#pragma once

#include <span>
#include <string_view>

#include "vopt/engine/option_spec.h"
#include "vopt/model/scene_settings.h"

namespace vopt::model {

struct SteeringOptionRow {
  engine::OptionSpec spec;
  double (*get)(const SteeringOptions&);
  void (*set)(SteeringOptions&, double);
};

// Every row, in docs/interface.md's order.
std::span<const SteeringOptionRow> SteeringOptionTable();
// The row named `name`, or null.
const SteeringOptionRow* FindSteeringOption(std::string_view name);

}  // namespace vopt::model
