// A TF that leaves nothing to measure: a one-line warning for the caller to
// print, so a whole-volume-transparent or -opaque TF is not a silent MI of 0.
#pragma once

#include <optional>
#include <string>

#include "vopt/engine/types.h"

namespace vopt::engine {

// nullopt for a TF that can show structure, else one line (no trailing
// newline) saying what is wrong:
//  - every table entry has opacity 0:
//    "transfer function is fully transparent: every view's MI is 0 ..."
//  - min(1, density * opacity) = 1 at every entry (in float, as the
//    kernels compute it): "transfer function is fully opaque: only the first
//    sample of each ray shows ..."
// The table is what the kernels interpolate, so every sample of every
// volume falls between two such entries.
std::optional<std::string> TransferFunctionWarning(const TransferFunction& tf);

// Builds the table first. A spec that does not build gets nullopt: its
// error is BuildTransferFunction's to report.
std::optional<std::string> TransferFunctionWarning(const TransferFunctionSpec& spec);

}  // namespace vopt::engine
