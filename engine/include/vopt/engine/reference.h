// docs/spec.md §6's accuracy of a best-view answer: a dense reference scan (a
// Fibonacci view set refined by local Nelder-Mead searches from its best few
// views) and the regret of a returned pose against it.
#pragma once

#include <vector>

#include "vopt/engine/optimiser.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

// The setting error's high-resolution configuration (issue 12): the
// query's view configuration at this image size and ray step.
inline constexpr int kSettingReferenceSide = 1024;
inline constexpr double kSettingReferenceStep = 0.25;

struct ReferenceOptions {
  Objective objective = Objective::kMaximize;
  int scan_views = 2000;       // F(scan_views)
  // Plus PlaneViews(plane_views): 1 degree along each coordinate great
  // circle, where the MI's thin voxel-plane ridges lie. The search scans
  // these circles too (OptimiserOptions::plane_views), so a reference
  // without them is beaten there and understates the regret.
  int plane_views = 360;
  int refine_starts = 3;       // local searches from the best few (distinct) scan views
  int refine_max_evals = 40;   // per local search
  double refine_tol_deg = 0.1;
  // Setting error (off while setting_width is 0): the same reference scan
  // again under the query's configuration at setting_width x setting_height
  // and ray step setting_step_factor, and the returned pose evaluated under
  // it. Search regret says how far the search fell short under the query's
  // own metric; setting error how far the answer is from the best view the
  // finer metric sees.
  int setting_width = 0, setting_height = 0;
  double setting_step_factor = kSettingReferenceStep;
};

struct ReferenceResult {
  Pose best_pose;              // canonical
  ViewResult best;             // best of the scan and its refinement
  double best_bits = 0.0;      // best.mi.mi_bits
  double max_bits = 0.0;       // over every evaluated view (scan and refinement)
  double min_bits = 0.0;
  double range_bits() const { return max_bits - min_bits; }
  int evaluations = 0;
  std::vector<ViewResult> scan;  // F(scan_views) then PlaneViews(plane_views), in that order
};

// Preconditions: scan_views in [1, 1000000], plane_views in [0, 100000] and
// a multiple of 4, refine_starts >= 0,
// refine_max_evals >= 3 when refine_starts > 0, refine_tol_deg > 0;
// setting_width and setting_height both 0 or both in [1, kMaxImageSide],
// setting_step_factor in (0, 16] when they are set.
Status ValidateReferenceOptions(const ReferenceOptions& options);

StatusOr<ReferenceResult> ReferenceScan(const BatchEvaluator& evaluate,
                                        const ReferenceOptions& options = {});

struct Regret {
  // Reference best minus the returned view's metric (returned minus the
  // reference best when minimising), in bits. Negative when the returned view
  // beats the reference: reported as measured, not clamped.
  double bits = 0.0;
  // bits / (max - min over the reference); 0 when the range is 0 and bits is 0,
  // +inf when the range is 0 and bits > 0.
  double fraction = 0.0;
  double angle_deg = 0.0;      // great-circle angle, returned pose to the reference best
};

// returned_bits must be the returned pose's metric under the same metric as
// the reference (same ViewConfig), or the regret mixes two metrics.
Regret ComputeRegret(const ReferenceResult& reference, Pose returned, double returned_bits,
                     Objective objective = Objective::kMaximize);

// The query's configuration with the setting reference's image size and ray
// step. Precondition: options.setting_width > 0.
ViewConfig SettingReferenceConfig(const ViewConfig& query, const ReferenceOptions& options);

struct SettingError {
  ReferenceResult reference;  // the scan under SettingReferenceConfig
  double returned_bits = 0;   // the returned pose under that configuration
  Regret regret;              // of the returned pose against that scan
};

// setting_evaluate must evaluate under SettingReferenceConfig(query config,
// options). Runs the reference scan and evaluates `returned` (one view).
StatusOr<SettingError> MeasureSettingError(const BatchEvaluator& setting_evaluate, Pose returned,
                                           const ReferenceOptions& options);

}  // namespace vopt::engine
