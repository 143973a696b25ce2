#include "options_doc.h"

#include "flags.h"
#include "vopt/engine/optimiser_table.h"
#include "vopt/model/steering_table.h"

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

// A table's row as markdown: name, CLI flag, default, domain (and note), doc.
std::string MarkdownRow(const engine::OptionSpec& s, double def) {
  std::string domain = engine::DomainText(s);
  if (*s.note) domain += std::string(" (") + s.note + ")";
  const std::string flag = FlagOf(s);
  return "| `" + std::string(s.name) + "` | " + (flag.empty() ? std::string("—") : "`" + flag + "`") + " | " +
         engine::ValueText(s, def) + " | " + domain + " | " + s.doc + " |\n";
}

nlohmann::json JsonRow(const engine::OptionSpec& s, double v) {
  nlohmann::json j = {{"name", s.name}, {"type", TypeName(s.type)}, {"flag", FlagOf(s)},
                      {"domain", engine::DomainText(s)}, {"note", s.note}, {"doc", s.doc}};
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
  return j;
}

constexpr const char* kHeader =
    "| option | CLI | default | domain | |\n"
    "| --- | --- | --- | --- | --- |\n";

}  // namespace

std::string OptimiserOptionsMarkdown() {
  const engine::OptimiserOptions d;
  std::string out = kHeader;
  for (const auto& row : engine::OptimiserOptionTable()) out += MarkdownRow(row.spec, row.get(d));
  return out;
}

std::string SteeringOptionsMarkdown() {
  const model::SteeringOptions d = model::SceneSettings{}.steering;
  std::string out = kHeader;
  for (const auto& row : model::SteeringOptionTable()) out += MarkdownRow(row.spec, row.get(d));
  return out;
}

nlohmann::json OptionsJson() {
  const engine::OptimiserOptions d;
  nlohmann::json optimiser = nlohmann::json::array();
  for (const auto& row : engine::OptimiserOptionTable()) optimiser.push_back(JsonRow(row.spec, row.get(d)));
  const model::SteeringOptions sd = model::SceneSettings{}.steering;
  nlohmann::json steering = nlohmann::json::array();
  for (const auto& row : model::SteeringOptionTable()) steering.push_back(JsonRow(row.spec, row.get(sd)));
  return {{"optimiser", optimiser}, {"steering", steering}};
}

}  // namespace vopt::cli
