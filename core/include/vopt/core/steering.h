// The steering pose: a best view a camera can follow from one timestep to
// the next (docs/design.md "Steering"). Warm-started from the previous pose,
// it refines that pose's basin, runs the global search too, and moves to the
// global answer's basin only when it beats the current one by a margin; an
// optional turn limit and a great-circle path for cameras that animate.
//
// Thread safety: stateless; `evaluate` is called from the calling thread.
// Cancellation is the evaluator's (a CANCELLED batch ends the search).
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vopt/core/scene_settings.h"
#include "vopt/engine/queries.h"

namespace vopt::core {

// Two poses closer than this are one basin.
inline constexpr double kSameBasinDeg = 10.0;
// The robust score's stencil: four views this far (great circle) from the
// pose, on its diagonals (north-east, ...), off the meridians and the
// equator along which views parallel to a voxel plane make thin ridges.
inline constexpr double kRobustDeg = 3.0;

// The four stencil poses of p (canonical).
std::vector<engine::Pose> RobustStencil(engine::Pose p);
// The median of the pose's MI and its four stencil views' (RobustStencil):
// a view whose MI is a spike or ridge narrower than the stencil (sampling
// resonances of the estimator; docs/design.md "Steering") scores as its
// surroundings, a broad basin as its own MI.
double RobustScore(double centre_bits, std::span<const engine::ViewResult> stencil);

// A view and its robust score (RobustScore).
struct ScoredView {
  engine::ViewResult view;
  double score = 0.0;
};

// Climbs the robust score from `from` by Nelder-Mead (16 points from a
// first step of 6 deg, each point evaluated with its stencil in one batch)
// under options.objective; returns the best-scored point seen, `from`
// itself when none scored better. Adds every view evaluated to
// *evaluations. The steering pose's last step (SteerBestView) is this climb.
// Preconditions: options valid (ValidateOptimiserOptions); only its
// objective and max_evals are read. Thread safety: as SteerBestView.
engine::StatusOr<ScoredView> ClimbRobustScore(const engine::BatchEvaluator& evaluate,
                                              const engine::OptimiserOptions& options, const ScoredView& from,
                                              int* evaluations);

using model::SteeringMove;  // how a steering answer moved (vopt/model/scene_settings.h)

struct SteeringAnswer {
  engine::BestViewAnswer global;  // the global search (and its reference scan, if asked)
  engine::ViewResult chosen;      // the steering pose's view
  engine::Pose pose;              // canonical
  SteeringMove move;
  int evaluations = 0;            // all views evaluated, the local refinement's included
  // options.pose_budget_ms ran out before a step's end (the global search's,
  // the basin's refinement, the scoring or a climb): each step after that
  // made only its least (docs/design.md "Steering").
  bool budget_limited = false;
};

// With a reference, global.regret is the returned pose's.
// Without a previous pose (move.warm false): the global search; its answer
// when steering_pose is false (BestView without warm start), else the
// best-scored (RobustScore) of its basins (below), the first
// pose of a camera. With one: the global search, then the previous pose's basin (the
// best of the previous pose and the global search's views within 45 deg of
// it, refined by Nelder-Mead: no scan, budget min(max_evals, 40), first
// step 10 deg), then the choice on robust scores (RobustScore) between the
// basin's candidates (its best, the previous pose, its next two distinct
// views) and the global search's basins (its best, each Nelder-Mead
// run's best, up to eight, and its 48 best scan views, all more than
// kSameBasinDeg apart); the reported
// MI is the chosen pose's own. Preconditions: options valid
// (ValidateOptimiserOptions), steering valid (ValidateSteeringOptions).
// scan_evaluate: the global search's scan at options.scan_width x
// scan_height (FindBestView); its views never start or bound the basin.
engine::StatusOr<SteeringAnswer> SteerBestView(const engine::BatchEvaluator& evaluate,
                                               const engine::OptimiserOptions& options,
                                               const std::optional<engine::Pose>& previous,
                                               bool steering_pose, const SteeringOptions& steering,
                                               const std::optional<engine::ReferenceOptions>& reference = std::nullopt,
                                               const engine::BatchEvaluator& scan_evaluate = nullptr);

// The pose a fraction t in [0, 1] of the way from a to b along the great
// circle (canonical); a when a and b are antipodal-free equal.
engine::Pose Slerp(engine::Pose a, engine::Pose b, double t);
// n poses strictly between a and b, evenly spaced on the great circle.
std::vector<engine::Pose> GreatCirclePath(engine::Pose a, engine::Pose b, int n);

}  // namespace vopt::core
