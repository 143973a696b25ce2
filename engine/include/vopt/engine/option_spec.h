// One option of a table (engine/include/vopt/engine/optimiser_table.h):
// its name, type, domain, unit and one line of doc, and what every layer
// does with a value of it (check, parse, print). The rows are the only place
// an option's bounds are written; validation, the wire, the CLI, the C API's
// name=value text, the state directory and docs/interface.md read them.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <type_traits>

#include "vopt/engine/status.h"

namespace vopt::engine {

enum class OptionType { kInt, kDouble, kBool, kChoice };

struct OptionSpec {
  const char* name;  // the C++ member, wire field, JSON key, Python keyword and C API name
  OptionType type;
  // The domain: [lo, hi] ((lo, hi] when lo_open); a value other than 0
  // must be at least min_nonzero (0: no such rule) and a multiple of
  // multiple_of. Ignored for kBool and kChoice.
  double lo = 0, hi = 0;
  bool lo_open = false;
  double min_nonzero = 0;
  int multiple_of = 1;
  const char* unit = "";  // "degrees", or "" (a count or a fraction)
  const char* note = "";  // what special values mean, e.g. "0: no cap"
  const char* doc = "";   // one line
  // The CLI flag and its argument's name ("--coarse", "N"); nullptr where a
  // flag of several options spells it (the CLI's composite flags).
  const char* flag = nullptr;
  const char* flag_arg = "";
  // kChoice: the names of the values, index = the enum's value.
  std::span<const char* const> choices = {};
};

// The rule a value must meet, as messages and docs say it: "in [0, 1000000]",
// "a multiple of 4 in [0, 100000]", "0 or in [3, 1000000]", "in (0, 180]
// degrees", "true or false", "maximize or minimize".
std::string DomainText(const OptionSpec& spec);

// A value as the tables and messages print it: integers without a fraction,
// booleans true/false, choices by name, other numbers in 6 digits.
std::string ValueText(const OptionSpec& spec, double value);

// OK when value is in spec's domain (an integer for kInt, 0 or 1 for kBool,
// an index into choices for kChoice); else INVALID_ARGUMENT
// "<field> <value> invalid: must be <domain> (<note>)".
Status CheckValue(const OptionSpec& spec, double value, const std::string& field);

// A value from text ("128", "0.25", "true", "minimize"), checked; messages
// name `field` and quote the text.
StatusOr<double> ParseValue(const OptionSpec& spec, std::string_view text, const std::string& field);

// A member's value as a table row holds it (ints, booleans and enums
// exactly), and back.
template <class T>
double ToNumber(T v) {
  if constexpr (std::is_enum_v<T>) {
    return static_cast<double>(static_cast<int>(v));
  } else {
    return static_cast<double>(v);
  }
}

template <class T>
T FromNumber(double v) {
  if constexpr (std::is_enum_v<T>) {
    return static_cast<T>(static_cast<int>(v));
  } else if constexpr (std::is_same_v<T, bool>) {
    return v != 0.0;
  } else {
    return static_cast<T>(v);
  }
}

// The row of a table (rows with a `spec`) named `name`, or null.
template <class Row>
const Row* FindRow(std::span<const Row> rows, std::string_view name) {
  for (const Row& r : rows) {
    if (name == r.spec.name) return &r;
  }
  return nullptr;
}

}  // namespace vopt::engine
