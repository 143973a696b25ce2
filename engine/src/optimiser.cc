#include "vopt/engine/optimiser.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include "vopt/engine/view_sets.h"

namespace vopt::engine {
bool OptimiserOverrides::empty() const {
  return !objective && !coarse_views && !starts && !max_evals && !tol_deg && !initial_step_deg && !speculate &&
         !scan_width && !scan_height && !plane_views && !evals_per_start && !prune_rounds && !polish_evals && !basin_sep_deg &&
         !prune_margin;
}

OptimiserOptions ApplyOverrides(OptimiserOptions base, const OptimiserOverrides& v) {
  if (v.objective) base.objective = *v.objective;
  if (v.coarse_views) base.coarse_views = *v.coarse_views;
  if (v.starts) base.starts = *v.starts;
  if (v.max_evals) base.max_evals = *v.max_evals;
  if (v.tol_deg) base.tol_deg = *v.tol_deg;
  if (v.initial_step_deg) base.initial_step_deg = *v.initial_step_deg;
  if (v.speculate) base.speculate = *v.speculate;
  if (v.scan_width) base.scan_width = *v.scan_width;
  if (v.scan_height) base.scan_height = *v.scan_height;
  if (v.plane_views) base.plane_views = *v.plane_views;
  if (v.evals_per_start) base.evals_per_start = *v.evals_per_start;
  if (v.prune_rounds) base.prune_rounds = *v.prune_rounds;
  if (v.polish_evals) base.polish_evals = *v.polish_evals;
  if (v.basin_sep_deg) base.basin_sep_deg = *v.basin_sep_deg;
  if (v.prune_margin) base.prune_margin = *v.prune_margin;
  return base;
}

OptimiserOptions ForImage(OptimiserOptions o, int width, int height) {
  if (o.scan_width >= width && o.scan_height >= height) o.scan_width = o.scan_height = 0;
  return o;
}

OptimiserOverrides OverridesOf(const OptimiserOptions& o) {
  OptimiserOverrides all;
  all.objective = o.objective;
  all.coarse_views = o.coarse_views;
  all.starts = o.starts;
  all.max_evals = o.max_evals;
  all.tol_deg = o.tol_deg;
  all.initial_step_deg = o.initial_step_deg;
  all.speculate = o.speculate;
  all.scan_width = o.scan_width;
  all.scan_height = o.scan_height;
  all.plane_views = o.plane_views;
  all.basin_sep_deg = o.basin_sep_deg;
  all.evals_per_start = o.evals_per_start;
  all.prune_rounds = o.prune_rounds;
  all.prune_margin = o.prune_margin;
  all.polish_evals = o.polish_evals;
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
  if (o.max_evals < 1) {
    return InvalidArgument("max_evals " + std::to_string(o.max_evals) +
                           " invalid: must be >= 1 (the Nelder-Mead budget; the coarse scan is not counted)");
  }
  if (!(o.tol_deg > 0.0 && o.tol_deg <= 180.0)) {
    return InvalidArgument("tol " + std::to_string(o.tol_deg) + " invalid: must be in (0, 180] degrees");
  }
  if (o.starts < 0) return InvalidArgument("starts " + std::to_string(o.starts) + " invalid: must be >= 0");
  if (o.coarse_views < 0 || o.coarse_views > 1000000) {
    return InvalidArgument("coarse views " + std::to_string(o.coarse_views) + " invalid: must be in [0, 1000000]");
  }
  if (!(o.initial_step_deg >= 0.0 && o.initial_step_deg <= 90.0)) {
    return InvalidArgument("initial step " + std::to_string(o.initial_step_deg) + " invalid: must be in [0, 90] degrees");
  }
  if (o.scan_width < 0 || o.scan_width > 16384 || o.scan_height < 0 || o.scan_height > 16384 ||
      (o.scan_width == 0) != (o.scan_height == 0)) {
    return InvalidArgument("scan_width x scan_height " + std::to_string(o.scan_width) + "x" +
                           std::to_string(o.scan_height) +
                           " invalid: both 0 (the query's image) or both in [1, 16384]");
  }
  if (o.plane_views < 0 || o.plane_views > 100000 || o.plane_views % 4 != 0) {
    return InvalidArgument("plane_views " + std::to_string(o.plane_views) +
                           " invalid: must be a multiple of 4 in [0, 100000] (views per coordinate great circle)");
  }
  if (o.evals_per_start != 0 && (o.evals_per_start < 3 || o.evals_per_start > 1000000)) {
    return InvalidArgument("evals_per_start " + std::to_string(o.evals_per_start) +
                           " invalid: must be 0 (no cap) or in [3, 1000000] (a simplex)");
  }
  if (o.prune_rounds < 0 || o.prune_rounds > 1000000) {
    return InvalidArgument("prune_rounds " + std::to_string(o.prune_rounds) +
                           " invalid: must be in [0, 1000000] (0: never prune)");
  }
  if (!(o.prune_margin >= 0.0 && o.prune_margin <= 1000.0)) {
    return InvalidArgument("prune_margin " + std::to_string(o.prune_margin) +
                           " invalid: must be in [0, 1000] (a fraction of the scan's MI range)");
  }
  if (o.polish_evals < 0 || o.polish_evals > 1000000) {
    return InvalidArgument("polish_evals " + std::to_string(o.polish_evals) +
                           " invalid: must be in [0, 1000000] (0: no polish)");
  }
  if (!(o.basin_sep_deg >= 0.0 && o.basin_sep_deg <= 180.0)) {
    return InvalidArgument("basin_sep_deg " + std::to_string(o.basin_sep_deg) +
                           " invalid: must be in [0, 180] degrees (0: 1.5 scan spacings)");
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
