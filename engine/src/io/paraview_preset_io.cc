// ParaView colour-map presets: ColorMaps.json as ParaView ships it, or one
// preset; the choice of a preset by Name; ColorSpace interpolation.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/colour_space.h"
#include "vopt/engine/number_text.h"
#include "io/tf_json.h"
#include "vopt/engine/io.h"

namespace vopt::engine::paraview {
namespace {

using tf_json::CheckUnit;
using tf_json::Finish;
using tf_json::FormatNumber;
using tf_json::Number;

constexpr size_t kMaxCloseMatches = 5;

std::string TypeOf(const json& j) { return j.type_name(); }

std::string Lower(const std::string& s) {
  std::string out = s;
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string Quoted(const std::string& s) { return "\"" + Printable(s) + "\""; }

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

// RGB: control points at the union of the colour and opacity knots, each
// interpolated linearly from its own knots. A repeated x (a step) is kept as
// two control points. Exact, since the table is linear between points too.
void EmitKnotUnion(const std::vector<Knot>& colour, const std::vector<Knot>& opacity,
                   TransferFunctionSpec* spec) {
  std::vector<double> xs;
  for (const Knot& k : colour) xs.push_back(k.x);
  for (const Knot& k : opacity) xs.push_back(k.x);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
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
        const Knot* k = at_c[std::min(i, at_c.size() - 1)];
        std::copy(k->v, k->v + 3, rgb);
      }
      if (at_o.empty()) {
        Interpolate(opacity, x, 1, &a);
      } else {
        a = at_o[std::min(i, at_o.size() - 1)]->v[0];
      }
      cp.rgba = {std::clamp(rgb[0], 0.0, 1.0), std::clamp(rgb[1], 0.0, 1.0),
                 std::clamp(rgb[2], 0.0, 1.0), std::clamp(a, 0.0, 1.0)};
      spec->points.push_back(cp);
    }
  }
}

// Other colour spaces: one control point at each table position x_m =
// m / (T - 1) (the expression BuildTransferFunction uses), coloured as
// vtkColorTransferFunction colours x_m, so the built table holds exactly
// those colours; opacity interpolated linearly from its knots at x_m, which
// is what the knot union would give the table there.
void EmitSampled(const std::vector<Knot>& colour, const std::vector<Knot>& opacity,
                 colour::Space space, bool hsv_wrap, TransferFunctionSpec* spec) {
  std::vector<colour::Node> nodes;
  nodes.reserve(colour.size());
  for (const Knot& k : colour) nodes.push_back({k.x, {k.v[0], k.v[1], k.v[2]}});
  const int t = spec->table_size;
  for (int m = 0; m < t; ++m) {
    const double x = static_cast<double>(m) / (t - 1);
    const colour::Rgb rgb = colour::ColourAt(nodes, space, hsv_wrap, x);
    double a = 0.0;
    Interpolate(opacity, x, 1, &a);
    spec->points.push_back({x, {rgb[0], rgb[1], rgb[2], std::clamp(a, 0.0, 1.0)}});
  }
}

// A preset with RGBPoints over data values. `source` names the file and the
// preset; `prefix` is the JSON path of the preset object ("[3]." or "").
//
// Both lists' x are rescaled from the preset's own span (min..max over
// RGBPoints and Points together) to [0, 1]. Without "Points" the opacity is
// a linear ramp from 0 at x = 0 to 1 at x = 1 (after rescaling).
StatusOr<LoadedTransferFunction> ParseOne(const json& preset, const std::string& source,
                                          const std::string& prefix) {
  if (preset.contains("IndexedColors") ||
      (preset.contains("Annotations") && !preset.contains("RGBPoints"))) {
    return InvalidArgument(source + ": " + prefix +
                           (preset.contains("IndexedColors") ? "IndexedColors" : "Annotations") +
                           ": categorical presets are not supported for volume rendering "
                           "(expected a continuous preset with RGBPoints)");
  }
  if (!preset.contains("RGBPoints")) {
    return InvalidArgument(source + ": " + prefix +
                           "RGBPoints missing: expected a ParaView colour-map preset, an object "
                           "with RGBPoints [x, r, g, b, ...]");
  }
  colour::Space space = colour::Space::kRgb;
  if (auto it = preset.find("ColorSpace"); it != preset.end()) {
    std::optional<colour::Space> parsed;
    if (it->is_string()) parsed = colour::ParseSpace(it->get<std::string>());
    if (!parsed) {
      return InvalidArgument(source + ": " + prefix + "ColorSpace " +
                             (it->is_string() ? Quoted(it->get<std::string>()) : TypeOf(*it)) +
                             " is not supported: expected \"RGB\", \"HSV\", \"Lab\", "
                             "\"Diverging\" or \"Step\"");
    }
    space = *parsed;
  }
  // ParaView applies a preset with HSVWrap off unless the preset says so.
  bool hsv_wrap = false;
  if (auto it = preset.find("HSVWrap"); it != preset.end()) {
    if (it->is_boolean()) {
      hsv_wrap = it->get<bool>();
    } else if (it->is_number() && (it->get<double>() == 0.0 || it->get<double>() == 1.0)) {
      hsv_wrap = it->get<double>() == 1.0;
    } else {
      return InvalidArgument(source + ": " + prefix + "HSVWrap " +
                             (it->is_number() ? "= " + FormatNumber(it->get<double>())
                                              : "is " + TypeOf(*it)) +
                             " invalid: expected true, false, 0 or 1");
    }
  }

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

  LoadedTransferFunction loaded;
  loaded.colour_space = colour::SpaceName(space);
  loaded.spec.points.clear();
  if (space == colour::Space::kRgb) {
    EmitKnotUnion(colour, opacity, &loaded.spec);
  } else {
    EmitSampled(colour, opacity, space, hsv_wrap, &loaded.spec);
  }
  VOPT_RETURN_IF_ERROR(Finish(source, &loaded.spec));
  return loaded;
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::vector<std::string> Words(const std::string& lower) {
  std::vector<std::string> words;
  std::string word;
  for (char c : lower) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      word += c;
    } else if (!word.empty()) {
      words.push_back(word);
      word.clear();
    }
  }
  if (!word.empty()) words.push_back(word);
  return words;
}

// Up to kMaxCloseMatches distinct names, nearest first (edit distance
// ignoring case, then file order): those that contain the query, or every
// word of it, or are within max(2, |query| / 3) edits of it.
std::vector<std::string> CloseMatches(const std::string& query,
                                      const std::vector<std::string>& names) {
  const std::string q = Lower(query);
  const std::vector<std::string> q_words = Words(q);
  const size_t budget = std::max<size_t>(2, q.size() / 3);
  struct Candidate {
    size_t distance;
    size_t index;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) continue;
    if (std::find(names.begin(), names.begin() + i, names[i]) != names.begin() + i) continue;
    const std::string n = Lower(names[i]);
    const size_t d = EditDistance(q, n);
    bool close = d <= budget || (!q.empty() && n.find(q) != std::string::npos);
    if (!close && !q_words.empty()) {
      close = std::all_of(q_words.begin(), q_words.end(),
                          [&](const std::string& w) { return n.find(w) != std::string::npos; });
    }
    if (close) candidates.push_back({d, i});
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  std::vector<std::string> out;
  for (size_t k = 0; k < candidates.size() && k < kMaxCloseMatches; ++k) {
    out.push_back(names[candidates[k].index]);
  }
  return out;
}

std::string NameOf(const json& preset) {
  if (!preset.is_object()) return "";
  auto it = preset.find("Name");
  return it != preset.end() && it->is_string() ? it->get<std::string>() : "";
}

}  // namespace

bool LooksLikePreset(const json& object) {
  if (!object.is_object() || object.contains("points")) return false;
  for (const char* key : {"RGBPoints", "IndexedColors", "Annotations", "ColorSpace", "Name"}) {
    if (object.contains(key)) return true;
  }
  return false;
}

std::vector<std::string> PresetNames(const json& root) {
  std::vector<std::string> names;
  if (root.is_array()) {
    for (const json& p : root) names.push_back(NameOf(p));
  } else {
    names.push_back(NameOf(root));
  }
  return names;
}

StatusOr<LoadedTransferFunction> LoadPreset(const json& root, const std::string& source,
                                            const std::string& preset_name) {
  const bool list = root.is_array();
  if (list && root.empty()) {
    return InvalidArgument(source + ": empty array: expected a list of ParaView colour-map presets");
  }
  const std::vector<std::string> names = PresetNames(root);
  size_t index = 0;
  if (!preset_name.empty()) {
    auto exact = std::find(names.begin(), names.end(), preset_name);
    if (exact == names.end()) {
      const std::string want = Lower(preset_name);
      exact = std::find_if(names.begin(), names.end(),
                           [&](const std::string& n) { return Lower(n) == want; });
    }
    if (exact == names.end()) {
      const std::vector<std::string> close = CloseMatches(preset_name, names);
      std::string message = source + ": no preset named " + Quoted(preset_name);
      if (close.empty()) {
        message += " among its " + std::to_string(names.size()) +
                   (names.size() == 1 ? " preset" : " presets") +
                   " and no close matches (names match exactly, then ignoring case)";
      } else {
        message += "; close matches: ";
        for (size_t i = 0; i < close.size(); ++i) message += (i ? ", " : "") + Quoted(close[i]);
      }
      return InvalidArgument(message);
    }
    index = static_cast<size_t>(exact - names.begin());
  }
  const json& preset = list ? root[index] : root;
  const std::string prefix = list ? "[" + std::to_string(index) + "]." : "";
  if (!preset.is_object()) {
    return InvalidArgument(source + ": " + prefix.substr(0, prefix.size() - 1) + " is " +
                           TypeOf(preset) +
                           ": expected a ParaView colour-map preset, an object with RGBPoints");
  }
  const std::string& name = names[index];
  const std::string where = name.empty() ? source : source + ": preset " + Quoted(name);
  VOPT_ASSIGN_OR_RETURN(LoadedTransferFunction loaded, ParseOne(preset, where, prefix));
  loaded.preset_name = name;
  loaded.preset_count = names.size();
  return loaded;
}

}  // namespace vopt::engine::paraview
