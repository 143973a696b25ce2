// steering_bench's second table: the simple measures of issue 13's targets
// as restated, per series (one scene of the core, ten steps of a field
// turning about +y):
//   - max turn: the largest great-circle angle between consecutive
//     steering poses (target <= 90 deg);
//   - map loss: per step (max MI of the step's G(36,18) map - MI of the
//     steering pose) / (map max - map min), and its max over the steps
//     (target <= 2 %; negative where the pose beats every map view);
//   - follow error: per step the great-circle angle between pose_k and
//     pose_{k-1} turned with the field by the step's rotation about +y; its
//     max and median (0 for a pose that turns with the field, 36 for one
//     that stays put, up to 180 for one that flips);
//   - axis views: the steps whose pose is on an exact axis or
//     coordinate-plane view (|theta| or |phi| within 0.01 deg of a multiple
//     of 90 deg), the views of the sampling grid's spikes.
// Header-only, so the bench's CMake target is unchanged.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "synthetic.h"
#include "vopt/engine/types.h"

namespace vopt::steering_follow {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
// The fields' turn a step (MakeOrbitingBlobs' and MakeRigidBlobs' default).
constexpr double kFieldDegPerStep = 36.0;
// Within this of a multiple of 90 deg, a pose's angle is an axis or plane view.
constexpr double kAxisTolDeg = 0.01;

// The fields the bench runs: both turn rigidly about +y by kFieldDegPerStep
// a step (a point at angle a in the xz-plane, x = cos a, z = sin a, goes to
// a + 36 deg).
struct Field {
  std::string name;
  engine::Volume (*make)(int n, int step);
};
inline engine::Volume Orbiting(int n, int step) { return testing::MakeOrbitingBlobs(n, step, kFieldDegPerStep); }
inline engine::Volume Rigid(int n, int step) { return testing::MakeRigidBlobs(n, step, kFieldDegPerStep); }

// `--fields orbiting,rigid`: the named fields in that order; an unknown
// name ends the run (exit 2).
inline std::vector<Field> ParseFields(const std::string& s) {
  std::vector<Field> out;
  size_t at = 0;
  while (at <= s.size()) {
    const size_t comma = std::min(s.find(',', at), s.size());
    const std::string x = s.substr(at, comma - at);
    if (x == "orbiting") out.push_back({x, Orbiting});
    else if (x == "rigid") out.push_back({x, Rigid});
    else {
      std::fprintf(stderr, "--fields %s: '%s' is not orbiting or rigid\n", s.c_str(), x.c_str());
      std::exit(2);
    }
    at = comma + 1;
  }
  return out;
}

inline engine::Binning ParseBinning(const std::string& v) {
  if (v == "nearest") return engine::Binning::kNearest;
  if (v == "linear") return engine::Binning::kLinear;
  std::fprintf(stderr, "--binning %s: expected nearest or linear\n", v.c_str());
  std::exit(2);
}

inline engine::SampleOffset ParseSampleOffset(const std::string& v) {
  if (v == "centre") return engine::SampleOffset::kCentre;
  if (v == "r2") return engine::SampleOffset::kR2;
  std::fprintf(stderr, "--sample-offset %s: expected centre or r2\n", v.c_str());
  std::exit(2);
}

// Where a view direction at `pose` goes when the field turns by one step:
// a point at angle a (x = cos a, z = sin a) has view yaw theta =
// atan2(x, z) = 90 deg - a, and the field takes a to a + 36 deg, so theta
// to theta - 36 deg; phi is unchanged by a turn about +y.
inline engine::Pose TurnedWithField(engine::Pose pose, double deg_per_step = kFieldDegPerStep) {
  return engine::CanonicalPose({pose.theta - deg_per_step / kDeg, pose.phi});
}

// |theta| or |phi| within kAxisTolDeg of a multiple of 90 deg (a canonical pose).
inline bool OnAxisOrPlane(engine::Pose pose) {
  auto near = [](double rad) {
    const double d = std::abs(rad) * kDeg;
    return std::abs(d - 90.0 * std::round(d / 90.0)) <= kAxisTolDeg;
  };
  const engine::Pose c = engine::CanonicalPose(pose);
  return near(c.theta) || near(c.phi);
}

// One series' steering poses and the step's map, as they come.
struct FollowSeries {
  std::string label;
  std::vector<engine::Pose> pose;
  std::vector<double> mi;                        // the pose's own MI (the reply's)
  std::vector<double> map_max, map_min;          // the step's G(36,18) map

  void Add(engine::Pose p, double pose_mi, double max_mi, double min_mi) {
    pose.push_back(p);
    mi.push_back(pose_mi);
    map_max.push_back(max_mi);
    map_min.push_back(min_mi);
  }
};

inline double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

inline void PrintHeader() {
  std::printf("| volume | image | steering | max turn (deg) | max map loss | targets (turn <= 90, loss <= 2%%) | "
              "follow error max (deg) | follow error median (deg) | axis views | map loss per step (%%) | "
              "follow error per step (deg) | pose per step (theta,phi deg) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
}

// The row of one series (follow error for every field: both turn rigidly).
inline std::string Row(int n, int img, const FollowSeries& s, double max_turn_target = 90, double loss_target = 0.02) {
  double max_turn = 0, max_loss = -1e300;
  std::vector<double> follow;
  std::string losses, follows, poses;
  int axis = 0;
  char b[64];
  for (size_t k = 0; k < s.pose.size(); ++k) {
    const double range = std::max(1e-12, s.map_max[k] - s.map_min[k]);
    const double loss = (s.map_max[k] - s.mi[k]) / range;
    max_loss = std::max(max_loss, loss);
    std::snprintf(b, sizeof b, "%s%.1f", k ? " " : "", 100 * loss);
    losses += b;
    if (k > 0) {
      max_turn = std::max(max_turn, engine::GreatCircleAngle(s.pose[k - 1], s.pose[k]) * kDeg);
      const double f = engine::GreatCircleAngle(TurnedWithField(s.pose[k - 1]), s.pose[k]) * kDeg;
      follow.push_back(f);
      std::snprintf(b, sizeof b, "%s%.0f", k > 1 ? " " : "", f);
      follows += b;
    }
    axis += OnAxisOrPlane(s.pose[k]) ? 1 : 0;
    const engine::Pose c = engine::CanonicalPose(s.pose[k]);
    std::snprintf(b, sizeof b, "%s%.1f,%.1f", k ? " " : "", c.theta * kDeg, c.phi * kDeg);
    poses += b;
  }
  const double follow_max = follow.empty() ? NAN : *std::max_element(follow.begin(), follow.end());
  const bool met = max_turn <= max_turn_target && max_loss <= loss_target;
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "| %d^3 | %d^2 | %s | %.0f | %.2f%% | %s | %.0f | %.1f | %d/%zu | ", n, img,
                s.label.c_str(), max_turn, 100 * max_loss, met ? "yes" : "no", follow_max, Median(follow), axis,
                s.pose.size());
  out = line;
  out += losses + " | " + follows + " | " + poses + " |\n";
  return out;
}

}  // namespace vopt::steering_follow
