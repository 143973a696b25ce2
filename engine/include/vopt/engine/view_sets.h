// docs/spec.md §6 view sets.
#pragma once

#include <vector>

#include "vopt/engine/types.h"

namespace vopt::engine {

// G(n_theta, n_phi): theta_a = -pi + 2 pi (a + 0.5) / n_theta,
// phi_b = -pi/2 + pi (b + 0.5) / n_phi; theta fastest.
std::vector<Pose> GridViews(int n_theta, int n_phi);

// F(n): n near-uniform directions (golden-angle spiral), canonical.
std::vector<Pose> FibonacciViews(int n);

}  // namespace vopt::engine
