// Host-side set-up shared by both engines: config validation, the camera
// frame (double, rounded once), the march parameters and brick visibility.
#include <algorithm>
#include <array>
#include <cmath>
#include <glm/glm.hpp>
#include <numbers>
#include <string>

#include "kernels/march.h"
#include "kernels/view_metrics.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"

namespace vopt::engine {
namespace {

kernels::Vec3 ToVec3(const glm::dvec3& v) {
  return {static_cast<float>(v.x), static_cast<float>(v.y), static_cast<float>(v.z)};
}

glm::dvec3 BoxExtent(int nx, int ny, int nz, double sx, double sy, double sz) {
  return {(nx - 1) * sx, (ny - 1) * sy, (nz - 1) * sz};
}

glm::dvec3 BoxExtent(const ResidentVolume& v) {
  return BoxExtent(v.nx, v.ny, v.nz, v.sx, v.sy, v.sz);
}

// docs/spec.md §2's frame in double, in box coordinates (node (0,0,0) at 0):
// the one definition behind both the engines' float frame and the camera
// terms reported for other tools.
struct FrameD {
  glm::dvec3 centre, eye, fwd, right, up;
};

FrameD MakeFrameD(const glm::dvec3& extent, const CameraOptions& cam, Pose pose) {
  FrameD f;
  f.centre = 0.5 * extent;
  const double radius = 0.5 * glm::length(extent);
  const double ct = std::cos(pose.theta), st = std::sin(pose.theta);
  const double cp = std::cos(pose.phi), sp = std::sin(pose.phi);
  f.eye = f.centre + cam.distance * radius * glm::dvec3(cp * st, sp, cp * ct);
  f.fwd = glm::normalize(f.centre - f.eye);
  f.right = glm::dvec3(ct, 0.0, -st);
  f.up = glm::cross(f.right, f.fwd);
  return f;
}

std::array<double, 3> Arr(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

Status OutOfRange(const std::string& name, double value, const std::string& rule) {
  return InvalidArgument(name + " " + NumberText(value) + " invalid: " + rule);  // "bins 1", not "1.000000"
}

// The enum options (each a choice the wire, the CLI and the state codec
// range-check too) and docs/spec.md §5's rule for LINEAR binning.
Status ValidateEstimatorOptions(const MetricOptions& m) {
  if (m.binning != Binning::kNearest && m.binning != Binning::kLinear) {
    return InvalidArgument("binning " + std::to_string(static_cast<int>(m.binning)) +
                           " invalid: must be nearest or linear");
  }
  if (m.sample_offset != SampleOffset::kCentre && m.sample_offset != SampleOffset::kR2) {
    return InvalidArgument("sample_offset " + std::to_string(static_cast<int>(m.sample_offset)) +
                           " invalid: must be centre or r2");
  }
  if (static_cast<int>(m.view_metric) < 0 || m.view_metric > ViewMetric::kVmi) {
    return InvalidArgument("metric " + std::to_string(static_cast<int>(m.view_metric)) +
                           " invalid: must be data_colour_mi, viewpoint_entropy, depth_entropy, data_entropy, dds or vmi");
  }
  if (m.binning == Binning::kLinear && m.estimator == Estimator::kMillerMadow) {
    return InvalidArgument(
        "estimator miller-madow invalid with binning linear: linear binning spreads each sample "
        "over up to 16 cells, so the Miller-Madow correction (occupied cells / 2N ln 2) removes "
        "most of the MI; use estimator plugin or auto (docs/spec.md section 5)");
  }
  return Status::Ok();
}

}  // namespace

Status ValidateViewConfig(const ViewConfig& c) {
  const auto& cam = c.camera;
  const auto& m = c.metric;
  if (cam.width < 1 || cam.width > kMaxImageSide) return OutOfRange("width", cam.width, "must be in [1, " + std::to_string(kMaxImageSide) + "]");
  if (cam.height < 1 || cam.height > kMaxImageSide) return OutOfRange("height", cam.height, "must be in [1, " + std::to_string(kMaxImageSide) + "]");
  if (!(std::isfinite(cam.distance) && cam.distance > 0.0 && cam.distance <= 1e6)) {
    return OutOfRange("distance", cam.distance, "must be in (0, 1e6] bounding radii");
  }
  if (!(cam.fov_y_deg > 0.0 && cam.fov_y_deg < 180.0)) {
    return OutOfRange("fov", cam.fov_y_deg, "must be in (0, 180) degrees");
  }
  if (m.value_bins < 2 || m.value_bins > 65536) {
    return OutOfRange("bins", m.value_bins, "must be in [2, 65536]");
  }
  if (m.colour_levels < 2 || m.colour_levels > 64) {
    return OutOfRange("levels", m.colour_levels, "must be in [2, 64]");
  }
  const double cells = static_cast<double>(m.value_bins) * m.colour_levels * m.colour_levels *
                       m.colour_levels;
  if (cells > double(1 << 24)) {
    return InvalidArgument("bins x levels^3 = " + std::to_string(static_cast<long long>(cells)) +
                           " histogram cells invalid: at most 16777216");
  }
  if (!(std::isfinite(m.step_factor) && m.step_factor >= 1e-3 && m.step_factor <= 100.0)) {
    return OutOfRange("step", m.step_factor, "must be in [0.001, 100] times the smallest spacing");
  }
  if (!(m.ert == 0.0 || (m.ert > 0.0 && m.ert <= 1.0))) {
    return OutOfRange("ert", m.ert, "must be 0 (off) or in (0, 1]");
  }
  VOPT_RETURN_IF_ERROR(ValidateEstimatorOptions(m));
  if (m.fixed_range) {
    if (!(std::isfinite(m.range_lo) && std::isfinite(m.range_hi) && m.range_lo <= m.range_hi)) {
      return InvalidArgument("range " + std::to_string(m.range_lo) + ":" +
                             std::to_string(m.range_hi) +
                             " invalid: needs finite lo <= hi");
    }
  }
  if (c.tf.table.size() < 2) {
    return InvalidArgument("transfer function table has " + std::to_string(c.tf.table.size()) +
                           " entries: at least 2 are needed");
  }
  if (!(std::isfinite(c.tf.density) && c.tf.density > 0.0f)) {
    return OutOfRange("density", c.tf.density, "must be finite and > 0");
  }
  return Status::Ok();
}

ValueRange RangeInUse(const ResidentVolume& v, const MetricOptions& m) {
  if (m.fixed_range) return {m.range_lo, m.range_hi};
  return {v.value_min, v.value_max};
}

kernels::CameraFrame MakeCameraFrame(const ResidentVolume& v, const CameraOptions& cam, Pose pose) {
  const FrameD d = MakeFrameD(BoxExtent(v), cam, pose);
  kernels::CameraFrame f;
  f.eye = ToVec3(d.eye);
  f.fwd = ToVec3(d.fwd);
  f.right = ToVec3(d.right);
  f.up = ToVec3(d.up);
  f.tan_half_fov = static_cast<float>(std::tan(cam.fov_y_deg * std::numbers::pi / 360.0));
  f.aspect = static_cast<float>(static_cast<double>(cam.width) / cam.height);
  f.width = cam.width;
  f.height = cam.height;
  return f;
}

CameraTerms ComputeCameraTerms(const CameraOptions& camera, int nx, int ny, int nz,
                               const std::array<double, 3>& spacing, const std::array<double, 3>& origin,
                               Pose pose) {
  const FrameD d =
      MakeFrameD(BoxExtent(nx, ny, nz, spacing[0], spacing[1], spacing[2]), camera, CanonicalPose(pose));
  const glm::dvec3 o(origin[0], origin[1], origin[2]);
  CameraTerms t;
  t.eye = Arr(o + d.eye);
  t.focal_point = Arr(o + d.centre);
  t.view_up = Arr(d.up);
  t.view_angle_deg = camera.fov_y_deg;
  return t;
}

CameraTerms ComputeCameraTerms(const CameraOptions& camera, const Volume& v, Pose pose) {
  return ComputeCameraTerms(camera, v.nx, v.ny, v.nz, {v.sx, v.sy, v.sz}, {v.ox, v.oy, v.oz}, pose);
}

CameraTerms ComputeCameraTerms(const CameraOptions& camera, const ResidentVolume& v,
                               const std::array<double, 3>& origin, Pose pose) {
  return ComputeCameraTerms(camera, v.nx, v.ny, v.nz, {v.sx, v.sy, v.sz}, origin, pose);
}

std::vector<uint8_t> BrickVisibility(const BrickGrid& bricks, const TransferFunction& tf,
                                     const ValueRange& range) {
  const int t = static_cast<int>(tf.table.size());
  // positive[m] = number of entries < m with opacity > 0.
  std::vector<int> positive(t + 1, 0);
  for (int m = 0; m < t; ++m) positive[m + 1] = positive[m] + (tf.table[m][3] > 0.0f ? 1 : 0);
  const kernels::ValueScale scale = kernels::MakeValueScale(range.lo, range.hi);
  std::vector<uint8_t> visible(bricks.count(), 0);
  for (size_t b = 0; b < bricks.count(); ++b) {
    if (!(bricks.min[b] <= bricks.max[b])) continue;  // no finite node
    const float vmin = kernels::NormaliseValue(bricks.min[b], scale);
    const float vmax = kernels::NormaliseValue(bricks.max[b], scale);
    // Entries that a lookup in [vmin, vmax] can touch, widened by one.
    const int m0 = std::max(0, static_cast<int>(std::floor(vmin * (t - 1))) - 1);
    const int m1 = std::min(t - 1, static_cast<int>(std::floor(vmax * (t - 1))) + 2);
    visible[b] = positive[m1 + 1] - positive[m0] > 0 ? 1 : 0;
  }
  return visible;
}

std::vector<uint8_t> BrickSkipDistances(const BrickGrid& g, const std::vector<uint8_t>& visible) {
  const size_t n = g.count();
  std::vector<uint8_t> skip(n);
  for (size_t b = 0; b < n; ++b) skip[b] = visible[b] ? 0 : 1;
  // Level L holds where every brick within distance L-1 is invisible: the
  // level-(L-1) set eroded by a 3x3x3 cube, done one axis at a time.
  std::vector<uint8_t> in(n), tmp(n);
  const int dims[3] = {g.bnx, g.bny, g.bnz};
  const size_t stride[3] = {1, static_cast<size_t>(g.bnx), static_cast<size_t>(g.bnx) * g.bny};
  for (int level = 2; level <= kMaxBrickSkip; ++level) {
    for (size_t b = 0; b < n; ++b) in[b] = skip[b] >= level - 1;
    for (int a = 0; a < 3; ++a) {
      for (size_t b = 0; b < n; ++b) {
        const int c = static_cast<int>((b / stride[a]) % dims[a]);
        // Outside the grid counts as empty: rays leave the volume there.
        const bool lo = c == 0 || in[b - stride[a]];
        const bool hi = c == dims[a] - 1 || in[b + stride[a]];
        tmp[b] = in[b] && lo && hi;
      }
      std::swap(in, tmp);
    }
    bool grew = false;
    for (size_t b = 0; b < n; ++b) {
      if (in[b]) {
        skip[b] = static_cast<uint8_t>(level);
        grew = true;
      }
    }
    if (!grew) break;
  }
  return skip;
}

std::shared_ptr<const std::vector<uint8_t>> BrickSkipTable(const ResidentVolume& v,
                                                           const ViewConfig& c) {
  if (!c.metric.empty_space_skipping || c.metric.count != CountMode::kVisible) return nullptr;
  const ValueRange range = RangeInUse(v, c.metric);
  auto& cache = v.skip_cache;
  std::lock_guard<std::mutex> lock(cache.mu);
  if (!cache.table || cache.tf != c.tf.table || cache.lo != range.lo || cache.hi != range.hi) {
    cache.table = std::make_shared<const std::vector<uint8_t>>(
        BrickSkipDistances(v.bricks, BrickVisibility(v.bricks, c.tf, range)));
    cache.tf = c.tf.table;
    cache.lo = range.lo;
    cache.hi = range.hi;
  }
  return cache.table;
}

std::vector<int> CentreFirstTileOrder(int tiles_x, int tiles_y, int tile_w, int tile_h) {
  std::vector<int> order(static_cast<size_t>(tiles_x) * tiles_y);
  for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  auto dist = [&](int t) {
    const double dx = ((t % tiles_x + 0.5) - 0.5 * tiles_x) * tile_w;
    const double dy = ((t / tiles_x + 0.5) - 0.5 * tiles_y) * tile_h;
    return dx * dx + dy * dy;
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return dist(a) < dist(b); });
  return order;
}

kernels::MarchParams MakeMarchParams(const ResidentVolume& v, const ViewConfig& c) {
  kernels::MarchParams p{};
  p.nx = v.nx;
  p.ny = v.ny;
  p.nz = v.nz;
  p.spacing = {v.sx, v.sy, v.sz};
  p.inv_spacing = {1.0f / v.sx, 1.0f / v.sy, 1.0f / v.sz};
  p.box_hi = ToVec3(BoxExtent(v));
  const double min_spacing = std::min({v.sx, v.sy, v.sz});
  p.step = static_cast<float>(c.metric.step_factor * min_spacing);
  const ValueRange r = RangeInUse(v, c.metric);
  p.range = kernels::MakeValueScale(r.lo, r.hi);
  p.tf = nullptr;
  p.tf_size = static_cast<int>(c.tf.table.size());
  p.density = c.tf.density;
  // Delta / min(spacing) is the step factor itself.
  const double e = c.metric.step_factor;
  p.exponent = static_cast<float>(e);
  p.exponent_form = e == 1.0   ? kernels::ExponentForm::kOne
                    : e == 0.5 ? kernels::ExponentForm::kHalf
                    : e == 2.0 ? kernels::ExponentForm::kTwo
                               : kernels::ExponentForm::kGeneral;
  p.value_bins = c.metric.value_bins;
  p.colour_levels = c.metric.colour_levels;
  p.count_all = c.metric.count == CountMode::kAll;
  p.colour_sample = c.metric.colour == ColourMode::kSample;
  p.linear_bins = c.metric.binning == Binning::kLinear;
  p.r2_offset = c.metric.sample_offset == SampleOffset::kR2;
  p.ert = c.metric.ert > 0.0 ? static_cast<float>(c.metric.ert) : 2.0f;
  p.brick_skip = nullptr;
  p.brick_shift = 0;
  while ((1 << p.brick_shift) < v.bricks.brick_size) ++p.brick_shift;
  p.bnx = v.bricks.bnx;
  p.bny = v.bricks.bny;
  p.bnz = v.bricks.bnz;
  const double extent = glm::length(BoxExtent(v));
  const double reach = c.camera.distance * 0.5 * extent + extent;  // farthest t in the box
  p.skip_margin = static_cast<float>(1e-3 * min_spacing + 4e-6 * reach);
  // docs/spec.md §5 "Other metrics": depths over [max(0, (d - 1) R), (d + 1) R],
  // the bounding sphere seen from the eye, in double, rounded once.
  const double radius = 0.5 * extent, d = c.camera.distance;
  const double near = std::max(0.0, (d - 1.0) * radius), far = (d + 1.0) * radius;
  p.depth_near = static_cast<float>(near);
  p.depth_scale = static_cast<float>(kernels::kDepthBins / (far - near));
  return p;
}

}  // namespace vopt::engine
