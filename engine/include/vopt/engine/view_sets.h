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

// P(n): n views on each of the three coordinate great circles (the equator,
// and the meridians theta = 0 / pi and theta = +-pi/2), each direction once
// (the circles share the axis views), canonical. Views there look along a
// voxel plane: the MI has thin ridges on these circles that a Fibonacci set
// steps over (docs/accuracy). n a multiple of 4 puts the six axis views in.
std::vector<Pose> PlaneViews(int n);

}  // namespace vopt::engine
