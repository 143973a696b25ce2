// docs/spec.md §2's camera terms for other tools: the camera of a pose in
// world coordinates, from the same double-precision frame the engines round
// to float (engine/src/camera_frame.cc), so a VTK or ParaView camera built
// from them sees what vopt's RenderView shows.
#pragma once

#include <array>

#include "vopt/engine/types.h"

namespace vopt::engine {

class ResidentVolume;

// The pose is canonicalised first (CanonicalPose), as the engines do before
// they build the camera: a pose outside phi in [-pi/2, pi/2] gets the terms
// of the view the engine renders for it. Spacing as the engine holds it
// (pass float spacing widened to double to match a resident volume bit for
// bit). eye = origin + c + d*R*(cos(phi) sin(theta), sin(phi),
// cos(phi) cos(theta)), focal_point = origin + c, view_up = right x fwd,
// view_angle_deg = camera.fov_y_deg.
CameraTerms ComputeCameraTerms(const CameraOptions& camera, int nx, int ny, int nz,
                               const std::array<double, 3>& spacing, const std::array<double, 3>& origin,
                               Pose pose);
// The same for a host volume (its dims, spacing and origin).
CameraTerms ComputeCameraTerms(const CameraOptions& camera, const Volume& volume, Pose pose);
// The same for a resident volume (dims, spacing) placed at origin.
CameraTerms ComputeCameraTerms(const CameraOptions& camera, const ResidentVolume& volume,
                               const std::array<double, 3>& origin, Pose pose);

}  // namespace vopt::engine
