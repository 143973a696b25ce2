// Transfer function files: the project's JSON, and the dispatch to ParaView
// colour-map presets (paraview_preset_io.cc). Every error names the source
// and the JSON path of the bad value.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "io/tf_json.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/io.h"

namespace vopt::engine {
namespace tf_json {

std::string FormatNumber(double v) { return NumberText(v, 9); }

namespace {
std::string TypeOf(const json& j) { return j.type_name(); }
}  // namespace

// A finite number at `where`, or an error.
StatusOr<double> Number(const json& j, const std::string& source, const std::string& where) {
  if (!j.is_number()) {
    return InvalidArgument(source + ": " + where + " is " + TypeOf(j) + ": expected a number");
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {
    return InvalidArgument(source + ": " + where + " = " + FormatNumber(v) +
                           " invalid: expected a finite number");
  }
  return v;
}

Status CheckUnit(double v, const std::string& source, const std::string& where,
                 const char* what) {
  if (v < 0.0 || v > 1.0) {
    return InvalidArgument(source + ": " + where + " = " + FormatNumber(v) +
                           " out of range: every " + what + " must be in [0, 1]");
  }
  return Status::Ok();
}

// Checks the fields shared by both formats and sorts the points by x.
Status Finish(const std::string& source, TransferFunctionSpec* spec) {
  if (spec->points.empty()) {
    return InvalidArgument(source + ": points empty: a transfer function needs at least one point");
  }
  std::stable_sort(spec->points.begin(), spec->points.end(),
                   [](const TfControlPoint& a, const TfControlPoint& b) { return a.x < b.x; });
  return Status::Ok();
}

std::string RelaxedJsonToStrict(const std::string& text) {
  std::string out = text;
  const size_t n = out.size();
  size_t i = 0;
  // Index of the last comma outside strings and comments whose following
  // token is not known yet; npos when none is pending. A comma right after
  // '[', '{' or another comma is left for the parser to refuse.
  size_t pending_comma = std::string::npos;
  char previous = '\0';  // the last character of the previous token
  while (i < n) {
    const char c = out[i];
    if (c == '"') {
      pending_comma = std::string::npos;
      previous = '"';
      for (++i; i < n && out[i] != '"'; ++i) {
        if (out[i] == '\\') ++i;
      }
      ++i;
      continue;
    }
    if (c == '/' && i + 1 < n && out[i + 1] == '/') {
      for (; i < n && out[i] != '\n'; ++i) out[i] = ' ';
      continue;
    }
    if (c == '/' && i + 1 < n && out[i + 1] == '*') {
      const size_t end = out.find("*/", i + 2);
      const size_t stop = end == std::string::npos ? n : end + 2;
      for (; i < stop; ++i) {
        if (out[i] != '\n' && out[i] != '\r') out[i] = ' ';
      }
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r') {
      ++i;
      continue;
    }
    if ((c == ']' || c == '}') && pending_comma != std::string::npos) out[pending_comma] = ' ';
    pending_comma = c == ',' && previous != '[' && previous != '{' && previous != ','
                        ? i
                        : std::string::npos;
    previous = c;
    ++i;
  }
  return out;
}

}  // namespace tf_json

namespace {

using nlohmann::json;
using tf_json::CheckUnit;
using tf_json::FormatNumber;
using tf_json::Finish;
using tf_json::Number;

constexpr int kMinTableSize = 2;
constexpr int kMaxTableSize = 65536;

// The relaxed JSON of a transfer-function file parsed, or INVALID_ARGUMENT
// quoting the parser's message (which quotes the input: escaped).
StatusOr<json> ParseTfJson(const std::string& text, const std::string& name) {
  try {
    return json::parse(tf_json::RelaxedJsonToStrict(text));
  } catch (const json::exception& e) {
    return InvalidArgument(name + ": malformed json: " + Printable(e.what(), 400));
  }
}

std::string TypeOf(const json& j) { return j.type_name(); }

// {"table_size": 256, "density": 1.0, "points": [{"x": 0, "rgba": [..]}]}
StatusOr<TransferFunctionSpec> ParseProjectFormat(const json& root, const std::string& source) {
  TransferFunctionSpec spec;
  spec.points.clear();
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string& key = it.key();
    if (key != "table_size" && key != "density" && key != "points" && key != "name" &&
        key != "description" && key != "comment") {
      return InvalidArgument(source + ": unknown key '" + Printable(key) +
                             "': expected table_size, density, points (and optionally name, "
                             "description, comment)");
    }
  }
  if (auto it = root.find("table_size"); it != root.end()) {
    const json& t = *it;
    bool integral = t.is_number_integer() || t.is_number_unsigned();
    double v = 0.0;
    if (t.is_number()) {
      v = t.get<double>();
      if (t.is_number_float() && std::isfinite(v) && v == std::floor(v)) integral = true;
    }
    if (!integral) {
      return InvalidArgument(source + ": table_size is " +
                             (t.is_number() ? FormatNumber(v) : TypeOf(t)) +
                             ": expected an integer in [2, 65536]");
    }
    if (v < kMinTableSize || v > kMaxTableSize) {
      return InvalidArgument(source + ": table_size = " + FormatNumber(v) +
                             " out of range: must be in [2, 65536]");
    }
    spec.table_size = static_cast<int>(v);
  }
  if (auto it = root.find("density"); it != root.end()) {
    VOPT_ASSIGN_OR_RETURN(const double d, Number(*it, source, "density"));
    if (d <= 0.0) {
      return InvalidArgument(source + ": density = " + FormatNumber(d) +
                             " out of range: must be > 0");
    }
    spec.density = d;
  }
  auto points = root.find("points");
  if (points == root.end()) return InvalidArgument(source + ": required key 'points' missing");
  if (!points->is_array()) {
    return InvalidArgument(source + ": points is " + TypeOf(*points) + ": expected an array");
  }
  for (size_t i = 0; i < points->size(); ++i) {
    const json& p = (*points)[i];
    const std::string where = "points[" + std::to_string(i) + "]";
    if (!p.is_object()) {
      return InvalidArgument(source + ": " + where + " is " + TypeOf(p) +
                             ": expected an object {\"x\": ..., \"rgba\": [r, g, b, a]}");
    }
    for (auto it = p.begin(); it != p.end(); ++it) {
      if (it.key() != "x" && it.key() != "rgba") {
        return InvalidArgument(source + ": " + where + " has unknown key '" + Printable(it.key()) +
                               "': expected x and rgba");
      }
    }
    auto x = p.find("x");
    if (x == p.end()) return InvalidArgument(source + ": " + where + ".x missing");
    auto rgba = p.find("rgba");
    if (rgba == p.end()) return InvalidArgument(source + ": " + where + ".rgba missing");
    TfControlPoint cp;
    VOPT_ASSIGN_OR_RETURN(cp.x, Number(*x, source, where + ".x"));
    VOPT_RETURN_IF_ERROR(CheckUnit(cp.x, source, where + ".x", "x"));
    if (!rgba->is_array() || rgba->size() != 4) {
      return InvalidArgument(source + ": " + where + ".rgba is " +
                             (rgba->is_array() ? "an array of " + std::to_string(rgba->size())
                                               : TypeOf(*rgba)) +
                             ": expected an array of 4 numbers [r, g, b, a]");
    }
    for (size_t c = 0; c < 4; ++c) {
      const std::string w = where + ".rgba[" + std::to_string(c) + "]";
      VOPT_ASSIGN_OR_RETURN(cp.rgba[c], Number((*rgba)[c], source, w));
      VOPT_RETURN_IF_ERROR(CheckUnit(cp.rgba[c], source, w, "component"));
    }
    spec.points.push_back(cp);
  }
  VOPT_RETURN_IF_ERROR(Finish(source, &spec));
  return spec;
}

}  // namespace

StatusOr<LoadedTransferFunction> LoadTransferFunctionJson(const std::string& text,
                                                          const std::string& source_name,
                                                          const std::string& preset_name) {
  VOPT_ASSIGN_OR_RETURN(const json root, ParseTfJson(text, source_name));
  if (root.is_array()) return paraview::LoadPreset(root, source_name, preset_name);
  if (!root.is_object()) {
    return InvalidArgument(source_name + ": top level is " + TypeOf(root) +
                           ": expected an object with points, or a ParaView preset");
  }
  if (paraview::LooksLikePreset(root)) return paraview::LoadPreset(root, source_name, preset_name);
  if (!preset_name.empty()) {
    return InvalidArgument(source_name + ": preset \"" + Printable(preset_name) +
                           "\" asked for, but the file is in the project's format (points), "
                           "which holds one transfer function and no named presets");
  }
  LoadedTransferFunction loaded;
  VOPT_ASSIGN_OR_RETURN(loaded.spec, ParseProjectFormat(root, source_name));
  loaded.colour_space = "RGB";
  return loaded;
}

StatusOr<TransferFunctionSpec> ParseTransferFunctionJson(const std::string& text,
                                                         const std::string& source_name,
                                                         const std::string& preset_name) {
  VOPT_ASSIGN_OR_RETURN(LoadedTransferFunction loaded,
                        LoadTransferFunctionJson(text, source_name, preset_name));
  return std::move(loaded.spec);
}

namespace {

StatusOr<std::string> ReadTfFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) {
    return InvalidArgument(path + ": is a directory, not a transfer function file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) {
    return NotFound(path + ": cannot open for reading: " + std::strerror(errno));
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > (uintmax_t{64} << 20)) {
    return InvalidArgument(path + ": " + std::to_string(size) +
                           " bytes is too large for a transfer function file (limit 64 MiB)");
  }
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return DataLoss(path + ": read failed: " + std::strerror(errno));
  return text;
}

}  // namespace

StatusOr<LoadedTransferFunction> LoadTransferFunction(const std::string& path,
                                                      const std::string& preset_name) {
  VOPT_ASSIGN_OR_RETURN(const std::string text, ReadTfFile(path));
  return LoadTransferFunctionJson(text, path, preset_name);
}

StatusOr<TransferFunctionSpec> ReadTransferFunction(const std::string& path,
                                                    const std::string& preset_name) {
  VOPT_ASSIGN_OR_RETURN(LoadedTransferFunction loaded, LoadTransferFunction(path, preset_name));
  return std::move(loaded.spec);
}

StatusOr<std::vector<std::string>> ListTransferFunctionPresets(const std::string& path) {
  VOPT_ASSIGN_OR_RETURN(const std::string text, ReadTfFile(path));
  VOPT_ASSIGN_OR_RETURN(const json root, ParseTfJson(text, path));
  if (root.is_array() || (root.is_object() && paraview::LooksLikePreset(root))) {
    return paraview::PresetNames(root);
  }
  if (!root.is_object()) {
    return InvalidArgument(path + ": top level is " + TypeOf(root) +
                           ": expected an object with points, or a ParaView preset");
  }
  return std::vector<std::string>{};
}

}  // namespace vopt::engine
