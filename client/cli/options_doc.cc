#include "options_doc.h"

#include "flags.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt::cli {
namespace {

const char* TypeName(engine::OptionType t) {
  switch (t) {
    case engine::OptionType::kInt:
      return "int";
    case engine::OptionType::kDouble:
      return "double";
    case engine::OptionType::kBool:
      return "bool";
    case engine::OptionType::kChoice:
      return "choice";
  }
  return "?";
}

// The CLI's spelling of a row: its flag, or the composite flag that sets it.
std::string FlagOf(const engine::OptionSpec& s) {
  if (s.flag != nullptr) return std::string(s.flag) + (*s.flag_arg ? std::string(" ") + s.flag_arg : "");
  for (const auto& c : CompositeSearchFlags()) {
    for (const char* r : c.rows) {
      if (std::string(r) == s.name) return c.flag;
    }
  }
  return "";
}

}  // namespace

std::string OptimiserOptionsMarkdown() {
  const engine::OptimiserOptions d;
  std::string out =
      "| option | CLI | default | domain | |\n"
      "| --- | --- | --- | --- | --- |\n";
  for (const auto& row : engine::OptimiserOptionTable()) {
    const engine::OptionSpec& s = row.spec;
    std::string domain = engine::DomainText(s);
    if (*s.note) domain += std::string(" (") + s.note + ")";
    out += "| `" + std::string(s.name) + "` | `" + FlagOf(s) + "` | " + engine::ValueText(s, row.get(d)) + " | " +
           domain + " | " + s.doc + " |\n";
  }
  return out;
}

nlohmann::json OptimiserOptionsJson() {
  const engine::OptimiserOptions d;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : engine::OptimiserOptionTable()) {
    const engine::OptionSpec& s = row.spec;
    nlohmann::json j = {{"name", s.name},
                        {"type", TypeName(s.type)},
                        {"flag", FlagOf(s)},
                        {"domain", engine::DomainText(s)},
                        {"note", s.note},
                        {"doc", s.doc}};
    const double v = row.get(d);
    switch (s.type) {
      case engine::OptionType::kInt:
        j["default"] = static_cast<long long>(v);
        j["min"] = s.lo;
        j["max"] = s.hi;
        break;
      case engine::OptionType::kDouble:
        j["default"] = v;
        j["min"] = s.lo;
        j["max"] = s.hi;
        break;
      case engine::OptionType::kBool:
        j["default"] = v != 0.0;
        break;
      case engine::OptionType::kChoice:
        j["default"] = engine::ValueText(s, v);
        j["choices"] = nlohmann::json::array();
        for (const char* c : s.choices) j["choices"].push_back(c);
        break;
    }
    rows.push_back(std::move(j));
  }
  return {{"optimiser", rows}};
}

}  // namespace vopt::cli
