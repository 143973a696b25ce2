// Numerical stress suite (issue 5): degenerate fields, extreme value ranges,
// degenerate transfer functions, missing data, singular poses, 64-bit counts
// and extreme bin counts, on the CPU engine (the reference). Every case
// states the answer it expects and why; all of them insist on finite output.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <type_traits>
#include <utility>
#include <vector>

#include "kernels/march.h"
#include "synthetic.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;
constexpr double kPi = std::numbers::pi;

std::unique_ptr<Engine> Cpu() { return std::move(CreateEngine(EngineKind::kCpu)).value(); }

TransferFunction Tf(std::vector<TfControlPoint> points) {
  TransferFunctionSpec s;
  s.points = std::move(points);
  return BuildTransferFunction(s).value();
}

ViewConfig Config(int size = 32) {
  ViewConfig c;
  c.camera.width = c.camera.height = size;
  c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
  return c;
}

Volume Filled(int n, float value) {
  Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.assign(v.voxel_count(), value);
  return v;
}

const std::vector<Pose> kPoses = {{0.0, 0.0}, {0.7, 0.3}, {-2.0, -1.1}, {2.5, 0.9}};

// Every reported number is finite and the information identities hold:
// 0 <= I_plugin <= min(H(X), H(Y)), H(X,Y) <= H(X) + H(Y), empty iff N == 0,
// and I_mm is docs/spec.md §5's correction of I_plugin, clamped at 0. (The correction
// (Kxy - Kx - Ky + 1) / (2 N ln 2) is negative when fewer cells are occupied
// than Kx + Ky - 1, e.g. when colour is a function of value, so I_mm may
// exceed I_plugin and even min(H(X), H(Y)): a property of the estimator.)
void ExpectSane(const ViewResult& r, const std::string& what) {
  SCOPED_TRACE(what);
  const MiResult& m = r.mi;
  for (double x : {m.mi_bits, m.mi_plugin_bits, m.mi_mm_bits, m.h_x_bits, m.h_y_bits, m.h_xy_bits}) {
    ASSERT_TRUE(std::isfinite(x)) << x;
    EXPECT_GE(x, 0.0);
  }
  EXPECT_LE(m.mi_plugin_bits, std::min(m.h_x_bits, m.h_y_bits) + 1e-9);
  if (m.samples > 0) {
    const double corr = (static_cast<double>(m.occupied_cells) - static_cast<double>(m.occupied_x) -
                         static_cast<double>(m.occupied_y) + 1.0) /
                        (2.0 * static_cast<double>(m.samples) * std::numbers::ln2);
    EXPECT_NEAR(m.mi_mm_bits, std::max(0.0, m.mi_plugin_bits - corr), 1e-9);
  }
  EXPECT_LE(m.h_xy_bits, m.h_x_bits + m.h_y_bits + 1e-9);
  EXPECT_EQ(m.empty, m.samples == 0);
  EXPECT_TRUE(std::isfinite(r.pose.theta) && std::isfinite(r.pose.phi));
}

std::vector<ViewResult> EvalAll(Engine& e, const Volume& vol, const ViewConfig& c,
                                NanPolicy policy = NanPolicy::kReject) {
  auto up = e.Upload(vol, policy);
  EXPECT_TRUE(up.ok()) << up.status().message();
  auto r = e.EvaluateViews(**up, c, kPoses);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return std::move(r).value();
}

// Constant field: hi == lo, so docs/spec.md §1 gives v = 0 for every sample. With the
// default TF (opacity 0 at v = 0) nothing is visible: empty view, I = 0. With
// a TF opaque at 0 every sample is in value bin 0: H(X) = 0, so I = 0 exactly.
TEST(Stress, ConstantField) {
  auto e = Cpu();
  for (const auto& r : EvalAll(*e, Filled(8, 3.25f), Config())) {
    ExpectSane(r, "default tf");
    EXPECT_TRUE(r.mi.empty);
    EXPECT_EQ(r.mi.mi_bits, 0.0);
  }
  ViewConfig c = Config();
  c.tf = Tf({{0.0, {1, 0.5, 0.2, 0.3}}, {1.0, {1, 0.5, 0.2, 0.3}}});
  for (const auto& r : EvalAll(*e, Filled(8, -7.0f), c)) {
    ExpectSane(r, "visible constant");
    EXPECT_GT(r.mi.samples, 0u);
    EXPECT_EQ(r.mi.occupied_x, 1u);
    EXPECT_EQ(r.mi.h_x_bits, 0.0);
    EXPECT_EQ(r.mi.mi_plugin_bits, 0.0);
    EXPECT_EQ(r.mi.mi_bits, 0.0);
  }
}

// Two-valued field (0 below x = n/2, 1 above; trilinear gives a ramp in the
// one cell between): finite, and with bins = 2 the value entropy is at most
// one bit, so I <= 1 bit.
TEST(Stress, TwoValuedField) {
  auto e = Cpu();
  Volume v = Filled(16, 0.0f);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 8; i < 16; ++i) v.data[i + 16 * (j + 16 * k)] = 1.0f;
  ViewConfig c = Config();
  c.tf = Tf({{0.0, {0, 0, 1, 0.2}}, {1.0, {1, 0, 0, 0.6}}});
  for (int bins : {2, 512}) {
    c.metric.value_bins = bins;
    for (const auto& r : EvalAll(*e, v, c)) {
      ExpectSane(r, "bins " + std::to_string(bins));
      EXPECT_GT(r.mi.samples, 0u);
      if (bins == 2) EXPECT_LE(r.mi.h_x_bits, 1.0 + 1e-12);
    }
  }
}

// The metric depends on values only through v = (value - lo) / (hi - lo).
// Scaling by a power of two (2^-100 ~ 7.9e-31, 2^100 ~ 1.3e30) is exact in
// float, so every count, hence every MI, is bit-equal to the unscaled field's.
// Scaling by 1e-30 / 1e30 and shifting to mixed signs round differently, so
// the MI agrees only to within the rounding of v: 0.01 bits here.
TEST(Stress, ExtremeValueRanges) {
  auto e = Cpu();
  const Volume base = testing::MakeBlobs(24);
  const ViewConfig c = Config();
  const auto ref = EvalAll(*e, base, c);
  auto scaled = [&](double s, double shift) {
    Volume v = base;
    for (float& x : v.data) x = static_cast<float>(x * s + shift);
    return v;
  };
  for (double p2 : {std::ldexp(1.0, -100), std::ldexp(1.0, 100)}) {
    const auto r = EvalAll(*e, scaled(p2, 0.0), c);
    for (size_t i = 0; i < r.size(); ++i) {
      ExpectSane(r[i], "power of two");
      EXPECT_EQ(r[i].mi.samples, ref[i].mi.samples);
      EXPECT_EQ(r[i].mi.mi_bits, ref[i].mi.mi_bits) << "scale " << p2;
    }
  }
  struct Case { double scale, shift; const char* name; };
  for (const Case& k : {Case{1e-30, 0.0, "1e-30"}, Case{1e30, 0.0, "1e30"},
                        Case{1e30, -0.5e30, "1e30 mixed signs"}, Case{1e-30, -0.5e-30, "1e-30 mixed signs"},
                        Case{2e38, -1e38, "+-1e38"}}) {
    const auto r = EvalAll(*e, scaled(k.scale, k.shift), c);
    for (size_t i = 0; i < r.size(); ++i) {
      ExpectSane(r[i], k.name);
      EXPECT_GT(r[i].mi.samples, 0u) << k.name;
      EXPECT_NEAR(r[i].mi.mi_bits, ref[i].mi.mi_bits, 0.01) << k.name << " pose " << i;
    }
  }
}

// Denormal values. A field whose whole range is subnormal but at least
// 1/FLT_MAX wide (here [0, 1e-38]) normalises as well as a normal one: the
// float subtraction value - lo is exact for subnormals, 1/(hi - lo) fits a
// float, so the MI agrees with the unscaled field's to 0.01 bits. A range
// narrower than 1/FLT_MAX ~ 2.9e-39 (here 1e-40) makes 1/(hi - lo) overflow
// to +inf in the float kernel: v saturates to 1 above lo (and 0 at lo, where
// 0 * inf = NaN clamps to 0). Documented behaviour: still finite and sane,
// never NaN, no out-of-range table or bin index.
TEST(Stress, DenormalValues) {
  auto e = Cpu();
  const Volume base = testing::MakeBlobs(24);
  const ViewConfig c = Config();
  const auto ref = EvalAll(*e, base, c);
  for (double scale : {1e-38, 1e-40}) {
    Volume v = base;
    float max_value = 0;
    for (float& x : v.data) {
      x = static_cast<float>(x * scale);
      max_value = std::max(max_value, x);
    }
    ASSERT_LT(max_value, FLT_MIN);  // every value subnormal
    const auto r = EvalAll(*e, v, c);
    for (size_t i = 0; i < r.size(); ++i) {
      ExpectSane(r[i], "denormal " + std::to_string(scale));
      if (scale == 1e-38) EXPECT_NEAR(r[i].mi.mi_bits, ref[i].mi.mi_bits, 0.01) << i;
    }
  }
}

// A single visible voxel in a field of zeros (default TF: opacity 0 at v = 0).
// Views whose rays pass near it see a few samples, all in the top value bins;
// the answer is finite, non-negative and the view is not empty from the front.
TEST(Stress, SingleVisibleVoxel) {
  auto e = Cpu();
  Volume v = Filled(9, 0.0f);
  v.data[4 + 9 * (4 + 9 * 4)] = 1.0f;
  ViewConfig c = Config(64);
  const auto r = EvalAll(*e, v, c);
  for (const auto& x : r) {
    ExpectSane(x, "single voxel");
    EXPECT_GT(x.mi.samples, 0u);
    EXPECT_LT(x.mi.samples, 64u * 64u * 40u);
  }
}

// Fully opaque TF (alpha = 1 everywhere): the first visible sample of a ray
// makes A = 1, so the composited colour never changes after it. MI is finite
// and bounded; with early termination at 0.99 only the first sample of each
// hit ray is counted, so N <= the number of pixels.
TEST(Stress, FullyOpaqueTf) {
  auto e = Cpu();
  ViewConfig c = Config(32);
  c.tf = Tf({{0.0, {0, 0, 1, 1}}, {0.5, {0, 1, 0, 1}}, {1.0, {1, 0, 0, 1}}});
  const Volume vol = testing::MakeNoisy(20);
  for (const auto& r : EvalAll(*e, vol, c)) ExpectSane(r, "opaque");
  c.metric.ert = 0.99;
  for (const auto& r : EvalAll(*e, vol, c)) {
    ExpectSane(r, "opaque ert");
    EXPECT_GT(r.mi.samples, 0u);
    EXPECT_LE(r.mi.samples, 32u * 32u);
  }
}

// StatusOr::value() on a temporary gives a value, never a reference into
// the temporary (the range-for loops below used to read a destroyed
// StatusOr: stack-use-after-scope under AddressSanitizer).
static_assert(!std::is_reference_v<decltype(std::declval<StatusOr<std::vector<ViewResult>>>().value())>);

// Zero opacity everywhere: with count = VISIBLE no sample counts, the view is
// empty (N = 0, I = 0, no NaN) and the rendered image is black. With
// count = ALL every sample counts with colour black: H(Y) = 0, so I = 0.
TEST(Stress, ZeroOpacityTf) {
  auto e = Cpu();
  ViewConfig c = Config(32);
  c.tf = Tf({{0.0, {1, 1, 1, 0}}, {1.0, {1, 0, 0, 0}}});
  const Volume vol = testing::MakeBlobs(20);
  auto up = e->Upload(vol, NanPolicy::kReject).value();
  for (const auto& r : e->EvaluateViews(*up, c, kPoses).value()) {
    ExpectSane(r, "zero opacity");
    EXPECT_TRUE(r.mi.empty);
    EXPECT_EQ(r.mi.samples, 0u);
    EXPECT_EQ(r.mi.mi_bits, 0.0);
  }
  const Image img = e->Render(*up, c, {0.3, 0.2}).value();
  for (size_t i = 0; i < img.rgba.size(); i += 4) {
    ASSERT_EQ(img.rgba[i] | img.rgba[i + 1] | img.rgba[i + 2], 0) << "pixel " << i / 4;
  }
  c.metric.count = CountMode::kAll;
  for (const auto& r : e->EvaluateViews(*up, c, kPoses).value()) {
    ExpectSane(r, "zero opacity, count all");
    EXPECT_GT(r.mi.samples, 0u);
    EXPECT_EQ(r.mi.h_y_bits, 0.0);
    EXPECT_EQ(r.mi.mi_bits, 0.0);
  }
}

// NaN masks. REJECT refuses a timestep with any NaN (INVALID_ARGUMENT, the
// message names a node); EMPTY accepts it, NaN samples are neither composited
// nor counted, so a half-masked field counts fewer samples than the unmasked
// one and the answer stays finite. A field that is NaN everywhere under EMPTY
// has no finite value: every view is empty, I = 0.
TEST(Stress, NanMasks) {
  auto e = Cpu();
  Volume vol = testing::MakeBlobs(24);
  const auto full = EvalAll(*e, vol, Config());
  testing::MaskBelowX(&vol, 12);
  auto rej = e->Upload(vol, NanPolicy::kReject);
  ASSERT_FALSE(rej.ok());
  EXPECT_EQ(rej.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(rej.status().message().find("nan"), std::string::npos) << rej.status().message();
  const auto masked = EvalAll(*e, vol, Config(), NanPolicy::kEmpty);
  for (size_t i = 0; i < masked.size(); ++i) {
    ExpectSane(masked[i], "masked");
    EXPECT_LT(masked[i].mi.samples, full[i].mi.samples);
  }
  Volume all_nan = Filled(8, std::nanf(""));
  auto up = e->Upload(all_nan, NanPolicy::kEmpty);
  if (up.ok()) {
    for (const auto& r : e->EvaluateViews(**up, Config(), kPoses).value()) {
      ExpectSane(r, "all nan");
      EXPECT_TRUE(r.mi.empty);
      EXPECT_EQ(r.mi.mi_bits, 0.0);
    }
  } else {
    EXPECT_EQ(up.status().code(), StatusCode::kInvalidArgument);
  }
}

// +-Inf is refused under both policies (docs/spec.md §1), naming the node.
TEST(Stress, InfinityRefused) {
  auto e = Cpu();
  for (float inf : {std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()}) {
    Volume v = testing::MakeBlobs(10);
    v.data[123] = inf;
    for (NanPolicy p : {NanPolicy::kReject, NanPolicy::kEmpty}) {
      auto up = e->Upload(v, p);
      ASSERT_FALSE(up.ok());
      EXPECT_EQ(up.status().code(), StatusCode::kInvalidArgument);
      EXPECT_NE(up.status().message().find("inf"), std::string::npos) << up.status().message();
    }
  }
}

// Exact poles and theta = +-pi. Every answer is finite and reported in
// canonical form (theta in [-pi, pi), phi in [-pi/2, pi/2]); theta = pi and
// theta = -pi name one pose, so their metrics are bit-equal; so are
// (theta, pi/2) and (theta + 2 pi, pi/2).
TEST(Stress, PolesAndSeam) {
  auto e = Cpu();
  auto up = e->Upload(testing::MakeNoisy(20), NanPolicy::kReject).value();
  const ViewConfig c = Config(24);
  const std::vector<Pose> poses = {{0, kPi / 2},   {0, -kPi / 2},  {kPi, 0},          {-kPi, 0},
                                   {kPi, kPi / 2}, {-kPi, -kPi / 2}, {1.3, kPi / 2},  {1.3 + 2 * kPi, kPi / 2},
                                   {kPi, 0.4},     {-kPi, 0.4}};
  const auto r = e->EvaluateViews(*up, c, poses).value();
  for (const auto& x : r) {
    ExpectSane(x, "pole/seam");
    EXPECT_GE(x.pose.theta, -kPi);
    EXPECT_LT(x.pose.theta, kPi);
    EXPECT_GE(x.pose.phi, -kPi / 2);
    EXPECT_LE(x.pose.phi, kPi / 2);
    EXPECT_GT(x.mi.samples, 0u);
  }
  EXPECT_EQ(r[2].mi.mi_bits, r[3].mi.mi_bits);
  EXPECT_EQ(r[6].mi.mi_bits, r[7].mi.mi_bits);
  EXPECT_EQ(r[8].mi.mi_bits, r[9].mi.mi_bits);
}

// Thousands of random poses, far outside the canonical range too: (theta, phi)
// and (theta + pi, pi - phi) name the same eye (docs/spec.md §2), so the engine,
// which canonicalises first, gives bit-equal metrics and the same canonical
// pose; CanonicalPose is idempotent, in range, and 0 degrees from its input.
TEST(Stress, CanonicalEquivalenceRandomPoses) {
  auto e = Cpu();
  auto up = e->Upload(testing::MakeBlobs(16), NanPolicy::kReject).value();
  const ViewConfig c = Config(12);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  std::vector<Pose> a, b;
  for (int i = 0; i < 2000; ++i) {
    const Pose p{u(rng), u(rng)};
    a.push_back(p);
    b.push_back({p.theta + kPi, kPi - p.phi});
    const Pose q = CanonicalPose(p);
    ASSERT_GE(q.theta, -kPi);
    ASSERT_LT(q.theta, kPi);
    ASSERT_GE(q.phi, -kPi / 2);
    ASSERT_LE(q.phi, kPi / 2);
    const Pose qq = CanonicalPose(q);
    ASSERT_EQ(qq.theta, q.theta);
    ASSERT_EQ(qq.phi, q.phi);
    ASSERT_LT(GreatCircleAngle(p, q), 1e-6);
    ASSERT_LT(GreatCircleAngle(p, b.back()), 1e-6);
  }
  const auto ra = e->EvaluateViews(*up, c, a).value();
  const auto rb = e->EvaluateViews(*up, c, b).value();
  int pose_mismatch = 0;
  for (size_t i = 0; i < ra.size(); ++i) {
    ASSERT_TRUE(std::isfinite(ra[i].mi.mi_bits));
    // The two canonical forms may differ in the last bits (theta + pi and
    // pi - phi round in double), but they name the same direction, and the
    // metric of two poses 1e-6 degrees apart differs by a few samples' worth.
    ASSERT_LT(GreatCircleAngle(ra[i].pose, rb[i].pose), 1e-6) << i;
    if (ra[i].pose.theta != rb[i].pose.theta || ra[i].pose.phi != rb[i].pose.phi) {
      ++pose_mismatch;
      EXPECT_NEAR(ra[i].mi.mi_bits, rb[i].mi.mi_bits, 0.02) << "pose " << a[i].theta << "," << a[i].phi;
      continue;
    }
    ASSERT_EQ(ra[i].mi.mi_bits, rb[i].mi.mi_bits) << "pose " << a[i].theta << "," << a[i].phi;
    ASSERT_EQ(ra[i].mi.samples, rb[i].mi.samples);
  }
  // Canonical forms that differ in the last bits are rare (about 2% here);
  // every other pair is bit-equal.
  EXPECT_LT(pose_mismatch, 100);
}

// bins = 2 and bins = 4096: finite and sane, and exactly consistent. The value
// bin floor(v * B) for B = 2 equals floor(floor(v * 4096) / 2048) (scaling a
// float by a power of two is exact), so the 2-bin histogram is the 4096-bin
// one summed over blocks of 2048 value bins, cell for cell.
TEST(Stress, ExtremeBinCounts) {
  auto e = Cpu();
  auto up = e->Upload(testing::MakeNoisy(24), NanPolicy::kReject).value();
  ViewConfig c2 = Config(40), c4096 = Config(40);
  c2.metric.value_bins = 2;
  c4096.metric.value_bins = 4096;
  // The folding holds for one cell a sample (NEAREST); LINEAR's weights are
  // checked against it by their totals below.
  c2.metric.binning = c4096.metric.binning = Binning::kNearest;
  for (const Pose& p : kPoses) {
    ViewResult r2, r4096;
    const auto h2 = e->ViewHistogram(*up, c2, p, &r2).value();
    const auto h4096 = e->ViewHistogram(*up, c4096, p, &r4096).value();
    ExpectSane(r2, "bins 2");
    ExpectSane(r4096, "bins 4096");
    EXPECT_LE(r2.mi.h_x_bits, 1.0 + 1e-12);
    EXPECT_LE(r4096.mi.h_x_bits, 12.0 + 1e-12);
    ASSERT_EQ(h2.colour_bins, h4096.colour_bins);
    std::vector<uint64_t> folded(h2.counts.size(), 0);
    for (int x = 0; x < 4096; ++x)
      for (int y = 0; y < h4096.colour_bins; ++y)
        folded[(x / 2048) * h2.colour_bins + y] += h4096.counts[static_cast<size_t>(x) * h4096.colour_bins + y];
    EXPECT_EQ(folded, h2.counts);
    EXPECT_EQ(r2.mi.samples, r4096.mi.samples);
    for (ViewConfig c : {c2, c4096}) {
      c.metric.binning = Binning::kLinear;
      ViewResult lin;
      const auto h = e->ViewHistogram(*up, c, p, &lin).value();
      ExpectSane(lin, "linear");
      uint64_t total = 0;
      for (uint64_t n : h.counts) total += n;
      EXPECT_EQ(total, r2.mi.samples << 24) << c.metric.value_bins << " linear bins";
      EXPECT_EQ(lin.mi.samples, r2.mi.samples);
      EXPECT_LE(lin.mi.h_x_bits, std::log2(c.metric.value_bins) + 1e-12);
    }
  }
}

}  // namespace
}  // namespace vopt
