// The optimiser's options (docs/spec.md §6), one row each: the one
// definition of every knob's name, type, domain, unit and doc (defaults:
// OptimiserOptions{}). ValidateOptimiserOptions, ApplyOverrides,
// OverridesOf, the wire conversion, the state directory, the CLI's search
// flags, the C API's name=value text and docs/interface.md's table are made
// from it; tests/option_table_test.cc fails when a layer misses a row.
// A new knob: a member of OptimiserOptions and OptimiserOverrides, a wire
// field of the same name, and a row here.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "vopt/engine/optimiser.h"
#include "vopt/engine/option_spec.h"

namespace vopt::engine {

struct OptimiserOptionRow {
  OptionSpec spec;
  // The member of OptimiserOptions and of OptimiserOverrides, as a number
  // (ints, booleans and enums exactly).
  double (*get)(const OptimiserOptions&);
  void (*set)(OptimiserOptions&, double);
  std::optional<double> (*get_override)(const OptimiserOverrides&);
  void (*set_override)(OptimiserOverrides&, double);
};

// Every row, in docs/interface.md's order.
std::span<const OptimiserOptionRow> OptimiserOptionTable();
// The row named `name`, or null.
const OptimiserOptionRow* FindOptimiserOption(std::string_view name);

// "name=value" pairs separated by commas or whitespace ("coarse_views=64,
// starts=4, objective=minimize") set into *out, every name a row's and
// every value in its domain; the first bad pair's message names it and the
// context. Nothing is set when any pair is refused.
Status ParseOptimiserText(std::string_view text, OptimiserOverrides* out, const std::string& context);

}  // namespace vopt::engine
