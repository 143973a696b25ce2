#include "vopt/engine/option_spec.h"

#include <charconv>
#include <cmath>

#include "vopt/engine/number_text.h"

namespace vopt::engine {
namespace {

std::string Bound(double v) { return NumberText(v, 7); }

std::string ChoicesText(const OptionSpec& s) {
  std::string out;
  for (size_t i = 0; i < s.choices.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == s.choices.size() ? " or " : ", ") + std::string(s.choices[i]);
  }
  return out;
}

bool InDomain(const OptionSpec& s, double v) {
  switch (s.type) {
    case OptionType::kBool:
      return v == 0.0 || v == 1.0;
    case OptionType::kChoice:
      return v >= 0 && v < static_cast<double>(s.choices.size()) && v == std::floor(v);
    case OptionType::kInt:
      if (v != std::floor(v)) return false;
      break;
    case OptionType::kDouble:
      break;
  }
  if (!std::isfinite(v)) return false;
  if (v == 0.0 && s.min_nonzero > 0 && s.lo <= 0.0) return true;
  const double lo = v != 0.0 && s.min_nonzero > 0 ? s.min_nonzero : s.lo;
  if (s.lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (!(v <= s.hi)) return false;
  return s.multiple_of <= 1 || std::fmod(v, s.multiple_of) == 0.0;
}

}  // namespace

std::string DomainText(const OptionSpec& s) {
  if (s.type == OptionType::kBool) return "true or false";
  if (s.type == OptionType::kChoice) return ChoicesText(s);
  std::string out = s.multiple_of > 1 ? "a multiple of " + std::to_string(s.multiple_of) + " " : "";
  if (s.min_nonzero > 0) {
    out += "0 or in [" + Bound(s.min_nonzero) + ", " + Bound(s.hi) + "]";
  } else {
    out += "in " + std::string(s.lo_open ? "(" : "[") + Bound(s.lo) + ", " + Bound(s.hi) + "]";
  }
  if (*s.unit != '\0') out += std::string(" ") + s.unit;
  return out;
}

std::string ValueText(const OptionSpec& s, double v) {
  switch (s.type) {
    case OptionType::kBool:
      return v != 0.0 ? "true" : "false";
    case OptionType::kChoice:
      if (v >= 0 && v < static_cast<double>(s.choices.size())) return s.choices[static_cast<size_t>(v)];
      return NumberText(v);
    case OptionType::kInt:
      if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e15) {
        return std::to_string(static_cast<long long>(v));
      }
      return NumberText(v);
    case OptionType::kDouble:
      break;
  }
  return NumberText(v, 6);
}

Status CheckValue(const OptionSpec& s, double v, const std::string& field) {
  if (InDomain(s, v)) return Status::Ok();
  const std::string shown = s.type == OptionType::kDouble ? NumberText(v) : ValueText(s, v);
  const bool fraction = s.type == OptionType::kInt && std::isfinite(v) && v != std::floor(v);
  std::string msg = field + " " + (fraction ? NumberText(v) : shown) + " invalid: must be " +
                    (fraction ? "an integer " : "") + DomainText(s);
  if (*s.note != '\0') msg += std::string(" (") + s.note + ")";
  return InvalidArgument(msg);
}

StatusOr<double> ParseValue(const OptionSpec& s, std::string_view text, const std::string& field) {
  const std::string quoted = "'" + Printable(text) + "'";
  if (s.type == OptionType::kBool) {
    if (text == "true" || text == "1") return 1.0;
    if (text == "false" || text == "0") return 0.0;
    return InvalidArgument(field + " " + quoted + " invalid: must be true or false");
  }
  if (s.type == OptionType::kChoice) {
    for (size_t i = 0; i < s.choices.size(); ++i) {
      if (text == s.choices[i]) return static_cast<double>(i);
    }
    return InvalidArgument(field + " " + quoted + " invalid: must be " + ChoicesText(s));
  }
  double v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || ec != std::errc() || p != end) {
    return InvalidArgument(field + " " + quoted + " invalid: expected " +
                           (s.type == OptionType::kInt ? "an integer" : "a number") + " " + DomainText(s));
  }
  VOPT_RETURN_IF_ERROR(CheckValue(s, v, field));
  return v;
}

}  // namespace vopt::engine
