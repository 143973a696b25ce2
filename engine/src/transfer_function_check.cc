#include "vopt/engine/transfer_function_check.h"

#include <algorithm>

#include "vopt/engine/metric.h"

namespace vopt::engine {

std::optional<std::string> TransferFunctionWarning(const TransferFunction& tf) {
  if (tf.table.empty()) return std::nullopt;
  const bool transparent = std::all_of(tf.table.begin(), tf.table.end(),
                                       [](const std::array<float, 4>& e) { return e[3] <= 0.0f; });
  if (transparent) {
    return std::string(
        "transfer function is fully transparent: every view's MI is 0 (opacity is 0 at every "
        "table entry)");
  }
  const float density = tf.density;
  const bool opaque = std::all_of(tf.table.begin(), tf.table.end(), [&](const std::array<float, 4>& e) {
    return std::min(1.0f, density * e[3]) >= 1.0f;
  });
  if (opaque) {
    return std::string(
        "transfer function is fully opaque: only the first sample of each ray shows (density * "
        "opacity >= 1 at every table entry)");
  }
  return std::nullopt;
}

std::optional<std::string> TransferFunctionWarning(const TransferFunctionSpec& spec) {
  StatusOr<TransferFunction> tf = BuildTransferFunction(spec);
  if (!tf.ok()) return std::nullopt;
  return TransferFunctionWarning(*tf);
}

}  // namespace vopt::engine
