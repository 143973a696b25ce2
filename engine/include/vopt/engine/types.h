// Plain-struct types shared by both engines, the optimiser, the file readers
// and the server. Defaults are docs/spec.md's.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vopt/engine/status.h"

namespace vopt::engine {

enum class CountMode { kVisible, kAll };
enum class ColourMode { kComposite, kSample };
// kAuto (the default): kMillerMadow under Binning::kNearest, kPlugin under
// kLinear (docs/spec.md §5); EffectiveEstimator resolves it.
enum class Estimator { kMillerMadow, kPlugin, kAuto };
enum class NanPolicy { kReject, kEmpty };
// kExact: software trilinear, bit-equal between engines. kFast: the CUDA
// engine's hardware-filtered texture (the CPU engine treats it as kExact).
enum class Sampling { kExact, kFast };
enum class Objective { kMaximize, kMinimize };
// docs/spec.md §4: the histogram cell a counted sample goes to (kNearest:
// one cell) or the 2 x 8 cells around it with integer weights (kLinear).
enum class Binning { kNearest, kLinear };
// docs/spec.md §3: where along the ray the samples sit, t_k = t0 + (k + u)
// Delta: u = 0.5 (kCentre) or the pixel's R2 low-discrepancy offset (kR2).
enum class SampleOffset { kCentre, kR2 };
// docs/spec.md §5 "Other metrics": what a view's score measures. The
// optimiser's `metric` row chooses it; an evaluation reports it as mi_bits.
enum class ViewMetric { kDataColourMi, kViewpointEntropy, kDepthEntropy, kDataEntropy, kDds, kVmi };

const char* ToString(CountMode m);
const char* ToString(ColourMode m);
const char* ToString(Estimator m);
const char* ToString(NanPolicy m);
const char* ToString(Sampling m);
const char* ToString(Objective m);
const char* ToString(Binning m);
const char* ToString(SampleOffset m);
const char* ToString(ViewMetric m);

// One timestep on the host: nx*ny*nz floats, x fastest.
struct Volume {
  int nx = 0, ny = 0, nz = 0;
  float sx = 1.0f, sy = 1.0f, sz = 1.0f;
  // World position of node (0,0,0) (the file's origin). The engine works in
  // box coordinates (node (0,0,0) at 0); the origin only shifts the camera
  // terms reported for other tools (CameraTerms).
  double ox = 0.0, oy = 0.0, oz = 0.0;
  std::vector<float> data;

  size_t voxel_count() const {
    return static_cast<size_t>(nx) * static_cast<size_t>(ny) *
           static_cast<size_t>(nz);
  }
};

struct TfControlPoint {
  double x = 0.0;                     // normalised value in [0, 1]
  std::array<double, 4> rgba{};       // each in [0, 1]
};

struct TransferFunctionSpec {
  int table_size = 256;               // T >= 2
  double density = 1.0;               // rho > 0
  std::vector<TfControlPoint> points; // sorted by x after validation
};

// The built table (docs/spec.md §3): T RGBA entries, float.
struct TransferFunction {
  std::vector<std::array<float, 4>> table;
  float density = 1.0f;
};

// The built-in default TF used when none is given (a ramp through blue,
// green, yellow, red with rising opacity; zero opacity at the low end so
// empty space stays empty).
TransferFunctionSpec DefaultTransferFunctionSpec();

struct CameraOptions {
  double distance = 4.0;   // in units of the bounding radius R
  double fov_y_deg = 30.0;
  int width = 256;
  int height = 256;
  // Render only (docs/spec.md §3's image): alpha from the accumulated
  // opacity and straight colour, instead of C over an opaque black. Set by
  // the layer that renders (a RenderView's `transparent`); never evaluated.
  bool transparent = false;
};

struct MetricOptions {
  int value_bins = 512;    // Bx
  int colour_levels = 8;   // L, By = L^3
  double step_factor = 0.5;
  CountMode count = CountMode::kVisible;
  ColourMode colour = ColourMode::kComposite;
  Estimator estimator = Estimator::kAuto;
  double ert = 0.0;        // early ray termination threshold; 0 = off
  bool fixed_range = false;
  double range_lo = 0.0, range_hi = 1.0;
  NanPolicy nan_policy = NanPolicy::kReject;
  bool empty_space_skipping = true;  // never changes a count
  Sampling sampling = Sampling::kExact;
  // docs/spec.md §3-4: the defaults measure the data, not the sampling grid
  // (docs/benchmarks.md "Stability"); NEAREST + CENTRE is the paper's.
  Binning binning = Binning::kLinear;
  SampleOffset sample_offset = SampleOffset::kR2;
  // What the score measures: not a scene option of its own but the search's
  // (OptimiserOptions::metric), copied here by the layer that builds the
  // evaluations (the core's snapshot, the CLI), so the engines see it.
  ViewMetric view_metric = ViewMetric::kDataColourMi;
};

// The estimator in effect: kAuto resolved by the binning (never kAuto).
Estimator EffectiveEstimator(const MetricOptions& m);

// Everything an evaluation needs besides the volume and the pose.
struct ViewConfig {
  CameraOptions camera;
  MetricOptions metric;
  TransferFunction tf;
};

struct Pose {
  double theta = 0.0;  // yaw about +y, radians
  double phi = 0.0;    // pitch from the xz-plane, radians
};

// Canonical form of docs/spec.md §2: theta in [-pi, pi), phi in [-pi/2, pi/2].
Pose CanonicalPose(Pose p);
// Great-circle angle (radians) between the view directions of two poses.
double GreatCircleAngle(Pose a, Pose b);

// docs/spec.md §2's camera terms for other tools (VTK, ParaView), in world
// coordinates (origin + index x spacing): position, focal point (the box
// centre), view-up (unit) and the vertical view angle in degrees. Computed
// by ComputeCameraTerms (vopt/engine/camera_terms.h).
struct CameraTerms {
  std::array<double, 3> eye{};
  std::array<double, 3> focal_point{};
  std::array<double, 3> view_up{};
  double view_angle_deg = 0.0;
};

// A joint histogram: value_bins x colour_bins exact counts, row-major by
// value bin (J[x][y] at x * colour_bins + y).
struct JointHistogram {
  int value_bins = 0;
  int colour_bins = 0;
  std::vector<uint64_t> counts;
};

struct MiResult {
  double mi_bits = 0.0;         // the chosen estimator
  double mi_plugin_bits = 0.0;
  double mi_mm_bits = 0.0;      // Miller-Madow
  double h_x_bits = 0.0;
  double h_y_bits = 0.0;
  double h_xy_bits = 0.0;
  uint64_t samples = 0;         // N
  uint64_t occupied_cells = 0;  // Kxy
  uint64_t occupied_x = 0;      // Kx
  uint64_t occupied_y = 0;      // Ky
  bool empty = true;            // N == 0
  // docs/spec.md §5 "Other metrics", made only when the view's metric is
  // not data_colour_mi (0 otherwise); mi_bits is then the metric's value.
  double viewpoint_entropy_bits = 0.0;
  double lightness_entropy_bits = 0.0;
  double depth_entropy_bits = 0.0;
  double vmi_bits = 0.0;
  double dds = 0.0;             // in [0, 1]
};

struct ViewResult {
  Pose pose;                    // canonical
  MiResult mi;
  uint64_t samples_marched = 0; // samples whose value was computed
  uint64_t samples_skipped = 0; // skipped by empty space or termination
  double elapsed_ms = 0.0;      // this view's share of the batch's time
  // The pose's camera terms, where the caller knows the volume's origin
  // (the service's replies, the CLI); engines leave it unset.
  std::optional<CameraTerms> camera;
};

// An RGBA8 image, rows from the top.
struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;
};

}  // namespace vopt::engine
