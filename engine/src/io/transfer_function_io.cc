// Transfer function files: the project's JSON and ParaView colour-map
// presets. Every error names the source and the JSON path of the bad value.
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

#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

using nlohmann::json;

constexpr int kMinTableSize = 2;
constexpr int kMaxTableSize = 65536;

std::string FormatNumber(double v) {
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

std::string TypeOf(const json& j) { return j.type_name(); }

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

// {"table_size": 256, "density": 1.0, "points": [{"x": 0, "rgba": [..]}]}
StatusOr<TransferFunctionSpec> ParseProjectFormat(const json& root, const std::string& source) {
  TransferFunctionSpec spec;
  spec.points.clear();
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string& key = it.key();
    if (key != "table_size" && key != "density" && key != "points" && key != "name" &&
        key != "description" && key != "comment") {
      return InvalidArgument(source + ": unknown key '" + key +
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
        return InvalidArgument(source + ": " + where + " has unknown key '" + it.key() +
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

struct Knot {
  double x;
  double v[3];
};

// Piecewise linear through knots sorted by x; constant beyond the ends.
// channels: how many of v[] are used.
void Interpolate(const std::vector<Knot>& knots, double x, int channels, double* out) {
  if (x <= knots.front().x) {
    std::copy(knots.front().v, knots.front().v + channels, out);
    return;
  }
  if (x >= knots.back().x) {
    std::copy(knots.back().v, knots.back().v + channels, out);
    return;
  }
  for (size_t i = 0; i + 1 < knots.size(); ++i) {
    const Knot& a = knots[i];
    const Knot& b = knots[i + 1];
    if (x >= a.x && x <= b.x) {
      const double span = b.x - a.x;
      const double t = span > 0.0 ? (x - a.x) / span : 0.0;
      for (int c = 0; c < channels; ++c) out[c] = a.v[c] + t * (b.v[c] - a.v[c]);
      return;
    }
  }
  std::copy(knots.back().v, knots.back().v + channels, out);
}

// Reads a flat array of groups of `stride` numbers; the first of each group
// is x, the next `channels` are values in [0, 1]; further ones are ignored.
Status ReadKnots(const json& array, const std::string& source, const std::string& name,
                 size_t stride, int channels, std::vector<Knot>* knots) {
  if (!array.is_array()) {
    return InvalidArgument(source + ": " + name + " is " + TypeOf(array) +
                           ": expected a flat array of numbers");
  }
  if (array.empty() || array.size() % stride != 0) {
    return InvalidArgument(source + ": " + name + " has " + std::to_string(array.size()) +
                           " numbers: expected a non-empty multiple of " + std::to_string(stride));
  }
  for (size_t i = 0; i < array.size(); i += stride) {
    Knot k{};
    for (size_t j = 0; j < stride; ++j) {
      const std::string where = name + "[" + std::to_string(i + j) + "]";
      VOPT_ASSIGN_OR_RETURN(const double v, Number(array[i + j], source, where));
      if (j == 0) {
        k.x = v;
      } else if (static_cast<int>(j) <= channels) {
        VOPT_RETURN_IF_ERROR(CheckUnit(v, source, where, j == 1 && channels == 1 ? "opacity"
                                                                                 : "component"));
        k.v[j - 1] = v;
      }
    }
    knots->push_back(k);
  }
  std::stable_sort(knots->begin(), knots->end(),
                   [](const Knot& a, const Knot& b) { return a.x < b.x; });
  return Status::Ok();
}

// A ParaView colour-map preset: {"RGBPoints": [x, r, g, b, ...],
// "Points": [x, opacity, midpoint, sharpness, ...]} over data values.
//
// Both lists' x are rescaled from the preset's own span (min..max over
// RGBPoints and Points together) to [0, 1]. Control points are emitted at
// the union of the x positions; colour and opacity are each interpolated
// linearly from their own points (midpoint and sharpness are ignored, which
// is exact for ParaView's defaults 0.5 and 0). A repeated x (a step) is kept
// as two control points. Without "Points" the opacity is a linear ramp from
// 0 at x = 0 to 1 at x = 1 (after rescaling).
StatusOr<TransferFunctionSpec> ParseParaViewPreset(const json& preset, const std::string& source,
                                                   const std::string& prefix) {
  std::vector<Knot> colour, opacity;
  VOPT_RETURN_IF_ERROR(ReadKnots(preset["RGBPoints"], source, prefix + "RGBPoints", 4, 3, &colour));
  const bool have_opacity = preset.contains("Points");
  if (have_opacity) {
    VOPT_RETURN_IF_ERROR(ReadKnots(preset["Points"], source, prefix + "Points", 4, 1, &opacity));
  }
  double lo = colour.front().x, hi = colour.back().x;
  for (const Knot& k : opacity) {
    lo = std::min(lo, k.x);
    hi = std::max(hi, k.x);
  }
  if (!(hi > lo)) {
    return InvalidArgument(source + ": " + prefix + "RGBPoints x span " + FormatNumber(lo) +
                           ".." + FormatNumber(hi) +
                           " is empty: a preset needs at least two distinct x positions");
  }
  const double span = hi - lo;
  auto rescale = [&](std::vector<Knot>* knots) {
    for (Knot& k : *knots) k.x = std::clamp((k.x - lo) / span, 0.0, 1.0);
  };
  rescale(&colour);
  rescale(&opacity);
  if (!have_opacity) {
    opacity = {Knot{0.0, {0.0, 0.0, 0.0}}, Knot{1.0, {1.0, 0.0, 0.0}}};
  }

  std::vector<double> xs;
  for (const Knot& k : colour) xs.push_back(k.x);
  for (const Knot& k : opacity) xs.push_back(k.x);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());

  TransferFunctionSpec spec;
  for (double x : xs) {
    std::vector<const Knot*> at_c, at_o;
    for (const Knot& k : colour) {
      if (k.x == x) at_c.push_back(&k);
    }
    for (const Knot& k : opacity) {
      if (k.x == x) at_o.push_back(&k);
    }
    const size_t copies = std::max<size_t>({1, at_c.size(), at_o.size()});
    for (size_t i = 0; i < copies; ++i) {
      TfControlPoint cp;
      cp.x = x;
      double rgb[3] = {0.0, 0.0, 0.0};
      double a = 0.0;
      if (at_c.empty()) {
        Interpolate(colour, x, 3, rgb);
      } else {
        std::copy(at_c[std::min(i, at_c.size() - 1)]->v, at_c[std::min(i, at_c.size() - 1)]->v + 3,
                  rgb);
      }
      if (at_o.empty()) {
        Interpolate(opacity, x, 1, &a);
      } else {
        a = at_o[std::min(i, at_o.size() - 1)]->v[0];
      }
      cp.rgba = {std::clamp(rgb[0], 0.0, 1.0), std::clamp(rgb[1], 0.0, 1.0),
                 std::clamp(rgb[2], 0.0, 1.0), std::clamp(a, 0.0, 1.0)};
      spec.points.push_back(cp);
    }
  }
  VOPT_RETURN_IF_ERROR(Finish(source, &spec));
  return spec;
}

}  // namespace

StatusOr<TransferFunctionSpec> ParseTransferFunctionJson(const std::string& text,
                                                         const std::string& source_name) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    return InvalidArgument(source_name + ": malformed json: " + e.what());
  }
  if (root.is_array()) {
    // ParaView exports a list of presets; the first is used.
    if (root.empty()) {
      return InvalidArgument(source_name +
                             ": empty array: expected a list of ParaView colour-map presets");
    }
    const json& first = root[0];
    if (!first.is_object() || !first.contains("RGBPoints")) {
      return InvalidArgument(source_name +
                             ": [0] is not a ParaView colour-map preset: expected an object "
                             "with RGBPoints");
    }
    return ParseParaViewPreset(first, source_name, "[0].");
  }
  if (!root.is_object()) {
    return InvalidArgument(source_name + ": top level is " + TypeOf(root) +
                           ": expected an object with points, or a ParaView preset");
  }
  if (root.contains("RGBPoints") && !root.contains("points")) {
    return ParseParaViewPreset(root, source_name, "");
  }
  return ParseProjectFormat(root, source_name);
}

StatusOr<TransferFunctionSpec> ReadTransferFunction(const std::string& path) {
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
  return ParseTransferFunctionJson(text, path);
}

}  // namespace vopt::engine
