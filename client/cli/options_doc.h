// `vopt options`: the option tables (engine/include/vopt/engine/
// optimiser_table.h) as docs/interface.md prints them and as JSON (for the
// Python package's test and other tools). docs/interface.md's table between
// its "options:optimiser" markers is this output; tests/cli_options_doc_test.sh
// fails when they differ.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace vopt::cli {

// The markdown table: one line per row (name, CLI flag, default, domain,
// meaning), the composite flags' rows under their flag.
std::string OptimiserOptionsMarkdown();

// [{"name", "type" (int|double|bool|choice), "default", "flag", "domain",
//   "doc", ["choices"]}], in the table's order.
nlohmann::json OptimiserOptionsJson();

}  // namespace vopt::cli
