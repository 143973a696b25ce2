// Helpers shared by the transfer-function readers (the project's format and
// ParaView presets). Internal to vopt_io.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vopt/engine/io.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine::tf_json {

using nlohmann::json;

std::string FormatNumber(double v);

// A finite number at `where`, or an error naming source and where.
StatusOr<double> Number(const json& j, const std::string& source, const std::string& where);

// v in [0, 1], or "<source>: <where> = v out of range: every <what> must be in [0, 1]".
Status CheckUnit(double v, const std::string& source, const std::string& where, const char* what);

// At least one point; sorts the points by x (stable).
Status Finish(const std::string& source, TransferFunctionSpec* spec);

// Blanks out what ParaView's JSON reader accepts and strict JSON does not:
// a comma whose next token is ']' or '}', and // and /* */ comments. Only
// characters outside strings change, each to a space (newlines stay), so
// line and column numbers in parse errors still point into the file.
std::string RelaxedJsonToStrict(const std::string& text);

}  // namespace vopt::engine::tf_json

namespace vopt::engine::paraview {

using nlohmann::json;

// A ParaView preset object: has no "points" and one of RGBPoints,
// IndexedColors, Annotations, ColorSpace or Name.
bool LooksLikePreset(const json& object);

// A preset file (an array of presets, or one preset object) to a TF: the
// preset chosen by preset_name (see io.h).
StatusOr<LoadedTransferFunction> LoadPreset(const json& root, const std::string& source,
                                            const std::string& preset_name);

// Every preset's Name in file order ("" for one without).
std::vector<std::string> PresetNames(const json& root);

}  // namespace vopt::engine::paraview
