#include "vopt/engine/optimiser.h"

#include <cmath>
#include <string>

#include "vopt/engine/optimiser_table.h"
#include "vopt/engine/view_sets.h"

namespace vopt::engine {
bool OptimiserOverrides::empty() const {
  for (const auto& row : OptimiserOptionTable()) {
    if (row.get_override(*this)) return false;
  }
  return true;
}

ViewConfig WithMetric(ViewConfig view, const OptimiserOptions& options) {
  view.metric.view_metric = options.metric;
  return view;
}

std::optional<std::chrono::steady_clock::time_point> SearchDeadline(const OptimiserOptions& o) {
  if (o.deadline) return o.deadline;
  if (o.pose_budget_ms <= 0) return std::nullopt;
  return std::chrono::steady_clock::now() +
         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
             std::chrono::duration<double, std::milli>(o.pose_budget_ms));
}

bool DeadlinePassed(const std::optional<std::chrono::steady_clock::time_point>& deadline) {
  return deadline && std::chrono::steady_clock::now() >= *deadline;
}

OptimiserOptions ApplyOverrides(OptimiserOptions base, const OptimiserOverrides& v) {
  for (const auto& row : OptimiserOptionTable()) {
    if (const auto x = row.get_override(v)) row.set(base, *x);
  }
  return base;
}

OptimiserOptions ForImage(OptimiserOptions o, int width, int height) {
  if (o.scan_width >= width && o.scan_height >= height) o.scan_width = o.scan_height = 0;
  return o;
}

OptimiserOverrides OverridesOf(const OptimiserOptions& o) {
  OptimiserOverrides all;
  for (const auto& row : OptimiserOptionTable()) row.set_override(all, row.get(o));
  return all;
}

ViewConfig ScanConfig(const ViewConfig& query, const OptimiserOptions& o) {
  ViewConfig scan = query;
  if (o.scan_width > 0 && o.scan_height > 0) {
    scan.camera.width = o.scan_width;
    scan.camera.height = o.scan_height;
  }
  return scan;
}

Status ValidateOptimiserOptions(const OptimiserOptions& o) {
  // The scan's image as one value first: both 0 or both in the rows' domain.
  const OptionSpec& side = FindOptimiserOption("scan_width")->spec;
  if ((o.scan_width == 0) != (o.scan_height == 0) || !CheckValue(side, o.scan_width, "").ok() ||
      !CheckValue(side, o.scan_height, "").ok()) {
    return InvalidArgument("scan_width x scan_height " + std::to_string(o.scan_width) + "x" +
                           std::to_string(o.scan_height) + " invalid: both 0 (the query's image) or both in [1, " +
                           ValueText(side, side.hi) + "]");
  }
  for (const auto& row : OptimiserOptionTable()) {
    VOPT_RETURN_IF_ERROR(CheckValue(row.spec, row.get(o), row.spec.name));
  }
  for (const Pose& s : o.seeds) {
    if (!std::isfinite(s.theta) || !std::isfinite(s.phi)) {
      return InvalidArgument("start pose " + std::to_string(s.theta) + "," + std::to_string(s.phi) + " invalid: must be finite");
    }
  }
  if (o.seeds.empty() && (o.coarse_views == 0 || o.starts == 0)) {
    return InvalidArgument("optimiser has no start: give a start pose or a coarse scan with starts >= 1");
  }
  return Status::Ok();
}

}  // namespace vopt::engine
