// Internal to the engine: how sure a best-view answer is (docs/spec.md §6,
// "How sure an answer is"): noise_bits from a batch of sub-degree moves of
// the answer, margin_bits from the views the search evaluated elsewhere.
#pragma once

#include "vopt/engine/optimiser.h"

namespace vopt::engine::internal {

// Great-circle size of the noise probes' moves, and their number (one batch).
inline constexpr double kNoiseProbeDeg = 0.1;
inline constexpr int kNoiseProbes = 4;

// The basins' separation (radians, docs/spec.md §6): basin_sep_deg, or 1.5
// spacings of F(coarse_views), or 15 degrees without a scan. The search's
// starts and the margin's other basin both use it.
double BasinSeparation(const OptimiserOptions& options);

// The kNoiseProbes poses kNoiseProbeDeg from `answer` along its two tangent
// directions (yaw's and pitch's, both ways), canonical.
std::vector<Pose> NoiseProbes(Pose answer);

// Evaluates the probes in one batch and sets out->noise_bits (the largest
// |MI(probe) - MI(answer)|) and out->noise_evaluations; sets
// out->margin_bits from out->views (the answer's MI minus the best MI,
// in the objective's sense, among views evaluated at the query's image at
// least the basin separation from the answer; unset when there is none).
Status MeasureConfidence(const BatchEvaluator& evaluate, const OptimiserOptions& options, BestViewResult* out);

}  // namespace vopt::engine::internal
