// `vopt options`: the option tables (engine/include/vopt/engine/
// optimiser_table.h, model/steering_table.h) as docs/interface.md prints them and as JSON (for the
// Python package's test and other tools). docs/interface.md's table between
// its "options:optimiser" (and "options:steering") markers is this output; tests/cli_options_doc_test.sh
// fails when they differ.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace vopt::cli {

// The markdown table: one line per row (name, CLI flag, default, domain,
// meaning), the composite flags' rows under their flag.
std::string OptimiserOptionsMarkdown();

// The steering options' table (model/steering_table.h; no CLI flags: they
// are a scene's, set through the service's clients).
std::string SteeringOptionsMarkdown();

// {"optimiser": rows, "steering": rows}, each row {"name", "type"
// (int|double|bool|choice), "default", "flag", "domain", "note", "doc",
// ["min", "max" | "choices"]}, in the tables' order.
nlohmann::json OptionsJson();

}  // namespace vopt::cli
