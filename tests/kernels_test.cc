// Hand-computed cases for each function of engine/kernels (docs/spec.md §1-4).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <vector>

#include "kernels/march.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"

namespace vopt {
namespace {

using engine::Pose;
using kernels::Vec3;
constexpr double kPi = std::numbers::pi;

engine::ResidentVolume Box(int nx, int ny, int nz, float s = 1.0f) {
  engine::ResidentVolume v;
  v.nx = nx;
  v.ny = ny;
  v.nz = nz;
  v.sx = v.sy = v.sz = s;
  return v;
}

void ExpectVec(Vec3 a, double x, double y, double z, double tol = 1e-6) {
  EXPECT_NEAR(a.x, x, tol);
  EXPECT_NEAR(a.y, y, tol);
  EXPECT_NEAR(a.z, z, tol);
}

TEST(Camera, BasisAtOrigin) {
  // 11^3 nodes: box [0,10]^3, centre (5,5,5), R = 5 sqrt(3).
  const auto v = Box(11, 11, 11);
  engine::CameraOptions cam;
  const auto f = engine::MakeCameraFrame(v, cam, {0.0, 0.0});
  const double r = 5.0 * std::sqrt(3.0);
  ExpectVec(f.eye, 5, 5, 5 + 4 * r, 1e-5);
  ExpectVec(f.fwd, 0, 0, -1);
  ExpectVec(f.right, 1, 0, 0);
  ExpectVec(f.up, 0, 1, 0);
  EXPECT_NEAR(f.tan_half_fov, std::tan(15.0 * kPi / 180.0), 1e-7);
}

TEST(Camera, BasisAtThePoles) {
  const auto v = Box(11, 11, 11);
  engine::CameraOptions cam;
  // North pole, theta = 0: eye on +y looking down; right stays (1,0,0).
  auto f = engine::MakeCameraFrame(v, cam, {0.0, kPi / 2});
  ExpectVec(f.fwd, 0, -1, 0);
  ExpectVec(f.right, 1, 0, 0);
  // up = right x fwd = (1,0,0) x (0,-1,0) = (0,0,-1)
  ExpectVec(f.up, 0, 0, -1);
  // South pole, theta = pi/2: right = (0,0,-1), fwd = (0,1,0),
  // up = (0,0,-1) x (0,1,0) = (1,0,0).
  f = engine::MakeCameraFrame(v, cam, {kPi / 2, -kPi / 2});
  ExpectVec(f.fwd, 0, 1, 0);
  ExpectVec(f.right, 0, 0, -1);
  ExpectVec(f.up, 1, 0, 0);
}

TEST(Camera, YawQuarterTurnLooksAlongMinusX) {
  const auto v = Box(11, 11, 11);
  const auto f = engine::MakeCameraFrame(v, {}, {kPi / 2, 0.0});
  ExpectVec(f.fwd, -1, 0, 0);
  ExpectVec(f.right, 0, 0, -1);
  ExpectVec(f.up, 0, 1, 0);
}

TEST(Camera, PixelRays) {
  kernels::CameraFrame f{};
  f.eye = {0, 0, 10};
  f.fwd = {0, 0, -1};
  f.right = {1, 0, 0};
  f.up = {0, 1, 0};
  f.tan_half_fov = 0.5f;
  f.aspect = 2.0f;
  f.width = 4;
  f.height = 2;
  // Pixel (0, 0): u = (2*0.5/4 - 1) * 0.5 * 2 = -0.75, w = (1 - 2*0.5/2) * 0.5 = 0.25.
  auto r = kernels::PixelRay(f, 0, 0);
  const double n = std::sqrt(0.75 * 0.75 + 0.25 * 0.25 + 1.0);
  ExpectVec(r.dir, -0.75 / n, 0.25 / n, -1.0 / n);
  ExpectVec(r.origin, 0, 0, 10);
  // Pixel (3, 1): u = (2*3.5/4 - 1) = 0.75, w = -0.25.
  r = kernels::PixelRay(f, 3, 1);
  ExpectVec(r.dir, 0.75 / n, -0.25 / n, -1.0 / n);
}

TEST(Slab, HitMissAndInside) {
  float t0 = -1, t1 = -1;
  const Vec3 lo{0, 0, 0}, hi{10, 10, 10};
  kernels::Ray r{{5, 5, 20}, {0, 0, -1}};
  ASSERT_TRUE(kernels::IntersectBox(r, lo, hi, &t0, &t1));
  EXPECT_FLOAT_EQ(t0, 10.0f);
  EXPECT_FLOAT_EQ(t1, 20.0f);
  // Parallel to an axis, outside the slab: miss.
  r = {{15, 5, 20}, {0, 0, -1}};
  EXPECT_FALSE(kernels::IntersectBox(r, lo, hi, &t0, &t1));
  // Pointing away: miss.
  r = {{5, 5, 20}, {0, 0, 1}};
  EXPECT_FALSE(kernels::IntersectBox(r, lo, hi, &t0, &t1));
  // From inside: t0 clamped at 0.
  r = {{5, 5, 5}, {1, 0, 0}};
  ASSERT_TRUE(kernels::IntersectBox(r, lo, hi, &t0, &t1));
  EXPECT_FLOAT_EQ(t0, 0.0f);
  EXPECT_FLOAT_EQ(t1, 5.0f);
  // Diagonal through the corner region.
  const float s = 1.0f / std::sqrt(2.0f);
  r = {{-5, -5, 5}, {s, s, 0}};
  ASSERT_TRUE(kernels::IntersectBox(r, lo, hi, &t0, &t1));
  EXPECT_NEAR(t0, 5.0 * std::sqrt(2.0), 1e-5);
  EXPECT_NEAR(t1, 15.0 * std::sqrt(2.0), 1e-5);
}

TEST(Samples, PositionsAndCount) {
  // t in [10, 20), step 0.5: t_k = 10.25, 10.75, ..., 19.75: 20 samples.
  EXPECT_EQ(kernels::SampleCount(10.0f, 20.0f, 0.5f), 20);
  // [0, 1) with step 0.4: 0.2, 0.6 (1.0 is not < 1): 2 samples.
  EXPECT_EQ(kernels::SampleCount(0.0f, 1.0f, 0.4f), 2);
  // Span shorter than half a step: none.
  EXPECT_EQ(kernels::SampleCount(0.0f, 0.2f, 0.5f), 0);
  EXPECT_EQ(kernels::SampleCount(0.0f, 0.25f, 0.5f), 0);  // 0.25 is not < 0.25
  EXPECT_EQ(kernels::SampleCount(0.0f, 0.26f, 0.5f), 1);
}

TEST(Trilinear, CornersCentreAndClamp) {
  // 2x2x2 nodes with value = i + 2 j + 4 k.
  std::vector<float> d(8);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) d[i + 2 * (j + 2 * k)] = i + 2 * j + 4 * k;
  kernels::VolumeView v{d.data(), 2, 2, 2};
  EXPECT_FLOAT_EQ(kernels::SampleTrilinear(v, 0, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(kernels::SampleTrilinear(v, 1, 1, 1), 7.0f);
  EXPECT_FLOAT_EQ(kernels::SampleTrilinear(v, 0.5f, 0.5f, 0.5f), 3.5f);
  EXPECT_FLOAT_EQ(kernels::SampleTrilinear(v, 0.25f, 0.0f, 1.0f), 4.25f);
  // Clamped into the box.
  EXPECT_FLOAT_EQ(kernels::SampleTrilinear(v, -3.0f, 5.0f, 0.0f), 2.0f);
  // NaN in any of the eight nodes makes the sample empty, even at weight 0.
  d[7] = std::nanf("");
  EXPECT_TRUE(std::isnan(kernels::SampleTrilinear(v, 0.0f, 0.0f, 0.0f)));
}

TEST(Trilinear, CellChoiceAtTheUpperFace) {
  int i0 = -1;
  float w = -1;
  kernels::CellAndWeight(4.0f, 5, &i0, &w);  // g = n-1: cell n-2, weight 1
  EXPECT_EQ(i0, 3);
  EXPECT_FLOAT_EQ(w, 1.0f);
  kernels::CellAndWeight(2.0f, 5, &i0, &w);
  EXPECT_EQ(i0, 2);
  EXPECT_FLOAT_EQ(w, 0.0f);
}

TEST(TransferFunction, BuildAndLookup) {
  engine::TransferFunctionSpec spec;
  spec.table_size = 5;  // x_m = 0, .25, .5, .75, 1
  spec.points = {{0.25, {0, 0, 0, 0}}, {0.75, {1, 0.5, 0, 1}}};
  auto tf = engine::BuildTransferFunction(spec);
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->table.size(), 5u);
  EXPECT_FLOAT_EQ(tf->table[0][3], 0.0f);   // constant before the first point
  EXPECT_FLOAT_EQ(tf->table[2][0], 0.5f);   // halfway
  EXPECT_FLOAT_EQ(tf->table[2][1], 0.25f);
  EXPECT_FLOAT_EQ(tf->table[4][3], 1.0f);   // constant after the last
  std::vector<kernels::Rgba> t;
  for (auto& e : tf->table) t.push_back({e[0], e[1], e[2], e[3]});
  // v = 0.625: f = 2.5, m = 2, w = 0.5 -> mean of entries 2 and 3.
  auto c = kernels::LookupTf(t.data(), 5, 0.625f);
  EXPECT_FLOAT_EQ(c.a, 0.75f);
  EXPECT_FLOAT_EQ(c.r, 0.75f);
  // v = 1: m = T-2 = 3, w = 1 -> the last entry exactly.
  c = kernels::LookupTf(t.data(), 5, 1.0f);
  EXPECT_FLOAT_EQ(c.a, 1.0f);
  c = kernels::LookupTf(t.data(), 5, 0.0f);
  EXPECT_FLOAT_EQ(c.a, 0.0f);
}

TEST(TransferFunction, RefusesOutOfRange) {
  engine::TransferFunctionSpec spec;
  spec.points = {{0.5, {0, 0, 1.5, 0}}};
  auto tf = engine::BuildTransferFunction(spec);
  ASSERT_FALSE(tf.ok());
  EXPECT_EQ(tf.status().code(), engine::StatusCode::kInvalidArgument);
  EXPECT_NE(tf.status().message().find("rgba[2]"), std::string::npos);
  spec.points = {{1.5, {0, 0, 0, 0}}};
  EXPECT_FALSE(engine::BuildTransferFunction(spec).ok());
  spec.points = {{0.5, {0, 0, 0, 0}}};
  spec.table_size = 1;
  EXPECT_FALSE(engine::BuildTransferFunction(spec).ok());
  spec.table_size = 256;
  spec.density = 0;
  EXPECT_FALSE(engine::BuildTransferFunction(spec).ok());
}

TEST(Opacity, CorrectionForms) {
  using kernels::ExponentForm;
  // e = 1: alpha = min(1, rho a).
  EXPECT_FLOAT_EQ(kernels::CorrectedOpacity(0.3f, 2.0f, 1.0f, ExponentForm::kOne), 0.6f);
  EXPECT_FLOAT_EQ(kernels::CorrectedOpacity(0.8f, 2.0f, 1.0f, ExponentForm::kOne), 1.0f);
  // e = 0.5: 1 - sqrt(1 - 0.75) = 0.5.
  EXPECT_FLOAT_EQ(kernels::CorrectedOpacity(0.75f, 1.0f, 0.5f, ExponentForm::kHalf), 0.5f);
  // e = 2: 1 - 0.5^2 = 0.75.
  EXPECT_FLOAT_EQ(kernels::CorrectedOpacity(0.5f, 1.0f, 2.0f, ExponentForm::kTwo), 0.75f);
  // General exponent against double precision.
  for (float a : {0.001f, 0.1f, 0.5f, 0.9f, 0.999f}) {
    for (float e : {0.25f, 0.3f, 1.7f, 3.0f}) {
      const double want = 1.0 - std::pow(1.0 - a, static_cast<double>(e));
      EXPECT_NEAR(kernels::CorrectedOpacity(a, 1.0f, e, ExponentForm::kGeneral), want, 2e-6)
          << "a=" << a << " e=" << e;
    }
  }
  EXPECT_FLOAT_EQ(kernels::CorrectedOpacity(1.0f, 1.0f, 0.3f, ExponentForm::kGeneral), 1.0f);
  EXPECT_FLOAT_EQ(kernels::CorrectedOpacity(0.0f, 1.0f, 0.3f, ExponentForm::kGeneral), 0.0f);
}

TEST(PortableMath, Log2AndExp2) {
  for (float x : {1e-30f, 1e-7f, 0.01f, 0.5f, 0.7071f, 1.0f, 3.0f, 1e20f}) {
    EXPECT_NEAR(kernels::PortableLog2(x), std::log2(static_cast<double>(x)),
                2e-6 * std::max(1.0, std::fabs(std::log2(static_cast<double>(x)))));
  }
  for (float y : {-100.0f, -20.5f, -1.0f, -0.3f, 0.0f}) {
    EXPECT_NEAR(kernels::PortableExp2(y), std::exp2(static_cast<double>(y)),
                1e-6 * std::exp2(static_cast<double>(y)));
  }
  EXPECT_EQ(kernels::PortableExp2(-200.0f), 0.0f);
}

TEST(Binning, EdgesAndBoundaries) {
  EXPECT_EQ(kernels::ValueBin(0.0f, 512), 0);
  EXPECT_EQ(kernels::ValueBin(1.0f, 512), 511);  // v = 1 goes to the last bin
  EXPECT_EQ(kernels::ValueBin(0.5f, 512), 256);  // exactly on a boundary: upper bin
  EXPECT_EQ(kernels::ValueBin(std::nextafter(0.5f, 0.0f), 512), 255);
  EXPECT_EQ(kernels::ValueBin(0.25f, 4), 1);
  EXPECT_EQ(kernels::QuantiseChannel(0.0f, 8), 0);
  EXPECT_EQ(kernels::QuantiseChannel(1.0f, 8), 7);
  EXPECT_EQ(kernels::QuantiseChannel(0.125f, 8), 1);
  EXPECT_EQ(kernels::QuantiseChannel(-0.5f, 8), 0);
  EXPECT_EQ(kernels::QuantiseChannel(2.0f, 8), 7);
  // y = (q(r) L + q(g)) L + q(b)
  EXPECT_EQ(kernels::ColourBin(1.0f, 0.0f, 0.0f, 8), 7 * 64);
  EXPECT_EQ(kernels::ColourBin(0.0f, 1.0f, 0.0f, 8), 7 * 8);
  EXPECT_EQ(kernels::ColourBin(0.3f, 0.6f, 0.9f, 8), (2 * 8 + 4) * 8 + 7);
}

TEST(Normalise, RangeAndDegenerate) {
  const kernels::ValueScale s = kernels::MakeValueScale(0.0, 10.0);
  EXPECT_FLOAT_EQ(kernels::NormaliseValue(5.0f, s), 0.5f);
  EXPECT_FLOAT_EQ(kernels::NormaliseValue(-5.0f, s), 0.0f);
  EXPECT_FLOAT_EQ(kernels::NormaliseValue(50.0f, s), 1.0f);
  EXPECT_EQ(kernels::NormaliseValue(3.0f, kernels::MakeValueScale(3.0, 3.0)), 0.0f);  // hi == lo
}

// A range so narrow that 1/(hi - lo) overflows a float: v still spans
// [0, 1] (it used to be NaN at lo and 1 elsewhere).
TEST(Normalise, SubnormalRange) {
  const float lo = 1.0e-40f;
  const float hi = 1.0e-40f + 4.0e-45f;  // a few subnormal ulps apart
  const kernels::ValueScale s = kernels::MakeValueScale(lo, hi);
  EXPECT_TRUE(std::isfinite(s.inv));
  EXPECT_EQ(kernels::NormaliseValue(lo, s), 0.0f);
  EXPECT_FLOAT_EQ(kernels::NormaliseValue(hi, s), 1.0f);
  const float mid = std::nextafter(std::nextafter(lo, 1.0f), 1.0f);
  const float v = kernels::NormaliseValue(mid, s);
  EXPECT_GT(v, 0.0f);
  EXPECT_LT(v, 1.0f);
  EXPECT_FLOAT_EQ(kernels::NormaliseValue(-1.0e30f, s), 0.0f);  // far outside: saturates
  EXPECT_FLOAT_EQ(kernels::NormaliseValue(1.0e30f, s), 1.0f);
  // An ordinary range keeps pre = 1, so nothing else changes.
  EXPECT_EQ(kernels::MakeValueScale(-2.0, 5.0).pre, 1.0f);
}

// The CUDA engine's centre order must be a permutation (every pixel
// marched exactly once), nearest the centre first, in pixel distance.
TEST(TileOrder, CentreFirstIsAPermutationByDistance) {
  for (auto [tx, ty, tw, th] : std::vector<std::array<int, 4>>{{32, 32, 16, 16}, {64, 128, 8, 4}, {5, 3, 8, 8}, {1, 1, 16, 16}, {7, 1, 8, 4}}) {
    const std::vector<int> order = engine::CentreFirstTileOrder(tx, ty, tw, th);
    ASSERT_EQ(order.size(), static_cast<size_t>(tx) * ty);
    std::vector<int> seen(order.size(), 0);
    double last = -1.0;
    for (int t : order) {
      ASSERT_GE(t, 0);
      ASSERT_LT(t, tx * ty);
      ++seen[t];
      const double dx = ((t % tx + 0.5) - 0.5 * tx) * tw, dy = ((t / tx + 0.5) - 0.5 * ty) * th;
      EXPECT_GE(dx * dx + dy * dy, last);
      last = dx * dx + dy * dy;
    }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), static_cast<long>(order.size()));
  }
  // 8 x 4 tiles on a 512 x 512 image: the first tiles touch the centre pixel.
  const std::vector<int> order = engine::CentreFirstTileOrder(64, 128, 8, 4);
  const int t = order[0];
  EXPECT_LE(std::abs((t % 64) * 8 + 4 - 256), 4);
  EXPECT_LE(std::abs((t / 64) * 4 + 2 - 256), 2);
}

TEST(CanonicalPose, FoldsAndWraps) {
  auto p = engine::CanonicalPose({0.5, kPi / 2 + 0.25});
  EXPECT_NEAR(p.phi, kPi / 2 - 0.25, 1e-12);
  EXPECT_NEAR(p.theta, 0.5 + kPi - 2 * kPi, 1e-12);
  p = engine::CanonicalPose({kPi, 0.0});
  EXPECT_NEAR(p.theta, -kPi, 1e-12);  // theta in [-pi, pi)
  p = engine::CanonicalPose({7 * kPi + 0.1, -0.2});
  EXPECT_NEAR(p.theta, -kPi + 0.1, 1e-9);
  p = engine::CanonicalPose({0.0, -kPi / 2});
  EXPECT_NEAR(p.phi, -kPi / 2, 1e-12);
  // Same eye: the great-circle angle between (t, f) and (t + pi, pi - f) is 0.
  EXPECT_NEAR(engine::GreatCircleAngle({0.3, 0.4}, {0.3 + kPi, kPi - 0.4}), 0.0, 1e-12);
  EXPECT_NEAR(engine::GreatCircleAngle({0.0, 0.0}, {kPi / 2, 0.0}), kPi / 2, 1e-12);
}

// A hand-marched ray: one ray straight down the z axis through a constant
// slab, checked sample by sample against docs/spec.md §3's compositing.
struct RecordingSink {
  std::vector<std::pair<int, int>> cells;
  std::vector<kernels::LinearBins> linear;
  void Count(int x, int y) { cells.emplace_back(x, y); }
  void CountLinear(const kernels::LinearBins& l) { linear.push_back(l); }
};

// March parameters over an nx x ny x nz box of unit spacing: value range
// [0, hi], density 1, the opacity exponent equal to the step, `levels` value
// bins and colour levels, ERT off, no skipping.
kernels::MarchParams UnitSpacingParams(int nx, int ny, int nz, float step, double hi,
                                       const std::vector<kernels::Rgba>& tf, kernels::ExponentForm form,
                                       int levels) {
  kernels::MarchParams p{};
  p.nx = nx;
  p.ny = ny;
  p.nz = nz;
  p.spacing = {1, 1, 1};
  p.inv_spacing = {1, 1, 1};
  p.box_hi = {nx - 1.0f, ny - 1.0f, nz - 1.0f};
  p.step = step;
  p.range = kernels::MakeValueScale(0.0, hi);
  p.tf = tf.data();
  p.tf_size = static_cast<int>(tf.size());
  p.density = 1.0f;
  p.exponent = step;
  p.exponent_form = form;
  p.value_bins = p.colour_levels = levels;
  p.ert = 2.0f;
  return p;
}

TEST(March, ConstantColumnByHand) {
  // 3x3x5 nodes (box [0,2]x[0,2]x[0,4]), value 1 everywhere, range [0, 2]
  // so v = 0.5. TF: constant rgba (0.9, 0.3, 0, 0.5) so alpha per step of 0.5
  // is 1 - sqrt(0.5). Colours keep clear of quantisation boundaries.
  std::vector<float> d(3 * 3 * 5, 1.0f);
  std::vector<kernels::Rgba> tf = {{0.9f, 0.3f, 0, 0.5f}, {0.9f, 0.3f, 0, 0.5f}};
  kernels::MarchParams p = UnitSpacingParams(3, 3, 5, 0.5f, 2.0, tf, kernels::ExponentForm::kHalf, 4);
  kernels::TrilinearSampler s{{d.data(), 3, 3, 5}};
  kernels::Ray ray{{1, 1, 10}, {0, 0, -1}};
  RecordingSink sink;
  auto o = kernels::MarchRay(p, s, ray, sink);
  // t in [6, 10): samples at 6.25 ... 9.75 = 8 samples.
  EXPECT_EQ(o.marched, 8u);
  EXPECT_EQ(o.skipped, 0u);
  ASSERT_EQ(sink.cells.size(), 8u);
  const double alpha = 1.0 - std::sqrt(0.5);
  double a = 0, r = 0, g = 0;
  for (int k = 0; k < 8; ++k) {
    const double w = (1 - a) * alpha;
    r += w * 0.9;
    g += w * 0.3;
    a += w;
    EXPECT_EQ(sink.cells[k].first, 2);  // v = 0.5 in 4 bins
    const int qr = std::min(3, static_cast<int>(std::floor(4 * r)));
    const int qg = std::min(3, static_cast<int>(std::floor(4 * g)));
    EXPECT_EQ(sink.cells[k].second, (qr * 4 + qg) * 4 + 0) << "sample " << k;
  }
  EXPECT_NEAR(o.a, a, 1e-6);
  EXPECT_NEAR(o.r, r, 1e-6);
  EXPECT_NEAR(o.a, 1.0 - std::pow(0.5, 4.0), 1e-6);  // (1 - alpha)^8 = 0.5^4

  // Early termination at 0.7: stops after the first sample with A >= 0.7.
  p.ert = 0.7f;
  RecordingSink sink2;
  o = kernels::MarchRay(p, s, ray, sink2);
  // A after k samples = 1 - 0.5^(k/2): k = 4 gives 0.75.
  EXPECT_EQ(sink2.cells.size(), 4u);
  EXPECT_EQ(o.marched, 4u);
  EXPECT_EQ(o.skipped, 4u);
}


// The MPI engine's premise: a ray marched as a chain of segments, each from
// the exact state the one in front ended with, gives the whole march's
// floats bit for bit and the same counted cells, wherever the ray is cut.
TEST(March, SegmentChainEqualsTheWholeRay) {
  const int n = 9;
  std::vector<float> d(n * n * n);
  for (size_t i = 0; i < d.size(); ++i) d[i] = static_cast<float>((i * 37) % 101) / 100.0f;
  std::vector<kernels::Rgba> tf = {{0.1f, 0.2f, 0.9f, 0.0f}, {0.8f, 0.6f, 0.1f, 0.3f}, {0.9f, 0.1f, 0.3f, 0.2f}};
  kernels::MarchParams p = UnitSpacingParams(n, n, n, 0.37f, 1.0, tf, kernels::ExponentForm::kGeneral, 16);
  kernels::TrilinearSampler s{{d.data(), n, n, n}};
  const kernels::Ray ray{{-3.0f, 2.3f, 1.7f}, kernels::Normalize(Vec3{1.0f, 0.21f, 0.33f})};
  float t0, t1;
  ASSERT_TRUE(kernels::IntersectBox(ray, {0, 0, 0}, p.box_hi, &t0, &t1));
  const int samples = kernels::SampleCount(t0, t1, p.step);
  ASSERT_GT(samples, 12);
  for (float ert : {2.0f, 0.8f}) {
    for (bool all : {false, true}) {
      p.ert = ert;
      p.count_all = all;
      RecordingSink whole_sink;
      const auto whole = kernels::MarchRay(p, s, ray, whole_sink);
      for (int cut1 = 1; cut1 < samples; cut1 += 3) {
        const int cut2 = std::min(samples, cut1 + 5);
        RecordingSink chain_sink;
        kernels::RayOutcome state{0, 0, 0, 0, 0u, 0u};
        uint32_t marched = 0, skipped = 0;
        for (auto [kb, ke] : {std::pair{0, cut1}, std::pair{cut1, cut2}, std::pair{cut2, samples}}) {
          state = kernels::MarchSegment(p, s, ray, t0, kb, ke, state, chain_sink);
          marched += state.marched;
          skipped += state.skipped;
        }
        EXPECT_EQ(kernels::FloatToBits(state.r), kernels::FloatToBits(whole.r)) << cut1;
        EXPECT_EQ(kernels::FloatToBits(state.g), kernels::FloatToBits(whole.g)) << cut1;
        EXPECT_EQ(kernels::FloatToBits(state.b), kernels::FloatToBits(whole.b)) << cut1;
        EXPECT_EQ(kernels::FloatToBits(state.a), kernels::FloatToBits(whole.a)) << cut1;
        EXPECT_EQ(chain_sink.cells, whole_sink.cells) << cut1;
        EXPECT_EQ(marched, whole.marched) << cut1;
        EXPECT_EQ(skipped, whole.skipped) << cut1;
      }
      EXPECT_GT(whole_sink.cells.size(), 4u);
    }
  }
}

}  // namespace
}  // namespace vopt
