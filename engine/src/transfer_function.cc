#include <algorithm>
#include <cmath>
#include <string>

#include "vopt/engine/metric.h"

namespace vopt::engine {

StatusOr<TransferFunction> BuildTransferFunction(const TransferFunctionSpec& spec) {
  if (spec.table_size < 2 || spec.table_size > 65536) {
    return InvalidArgument("transfer function table_size " + std::to_string(spec.table_size) +
                           " invalid: must be in [2, 65536]");
  }
  if (!(std::isfinite(spec.density) && spec.density > 0.0)) {
    return InvalidArgument("transfer function density " + std::to_string(spec.density) +
                           " invalid: must be finite and > 0");
  }
  if (spec.points.empty()) {
    return InvalidArgument("transfer function has no control points: at least one is needed");
  }
  std::vector<TfControlPoint> pts = spec.points;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto& p = pts[i];
    if (!(p.x >= 0.0 && p.x <= 1.0)) {
      return InvalidArgument("transfer function points[" + std::to_string(i) + "].x = " +
                             std::to_string(p.x) + " out of range: must be in [0, 1]");
    }
    for (int c = 0; c < 4; ++c) {
      if (!(p.rgba[c] >= 0.0 && p.rgba[c] <= 1.0)) {
        return InvalidArgument("transfer function points[" + std::to_string(i) + "].rgba[" +
                               std::to_string(c) + "] = " + std::to_string(p.rgba[c]) +
                               " out of range: every component must be in [0, 1]");
      }
    }
  }
  std::stable_sort(pts.begin(), pts.end(),
                   [](const TfControlPoint& a, const TfControlPoint& b) { return a.x < b.x; });
  TransferFunction tf;
  tf.density = static_cast<float>(spec.density);
  tf.table.resize(spec.table_size);
  const int t = spec.table_size;
  size_t seg = 0;
  for (int m = 0; m < t; ++m) {
    const double x = static_cast<double>(m) / (t - 1);
    std::array<double, 4> c;
    if (x <= pts.front().x) {
      c = pts.front().rgba;
    } else if (x >= pts.back().x) {
      c = pts.back().rgba;
    } else {
      while (seg + 1 < pts.size() && pts[seg + 1].x < x) ++seg;
      const auto& a = pts[seg];
      const auto& b = pts[seg + 1];
      const double w = b.x > a.x ? (x - a.x) / (b.x - a.x) : 1.0;
      for (int k = 0; k < 4; ++k) c[k] = (1.0 - w) * a.rgba[k] + w * b.rgba[k];
    }
    for (int k = 0; k < 4; ++k) tf.table[m][k] = static_cast<float>(c[k]);
  }
  return tf;
}

}  // namespace vopt::engine
