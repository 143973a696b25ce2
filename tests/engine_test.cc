// CPU engine invariants: skipping changes no count, determinism across
// runs and thread counts, canonical poses, NaN policies, validation.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <thread>

#include "kernels/march.h"
#include "synthetic.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;
constexpr double kPi = std::numbers::pi;

std::unique_ptr<Engine> Cpu(int threads = 0) {
  auto e = CreateEngine(EngineKind::kCpu, {.threads = threads});
  EXPECT_TRUE(e.ok());
  return std::move(e).value();
}

ViewConfig SmallConfig(int size = 48) {
  ViewConfig c;
  c.camera.width = c.camera.height = size;
  c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
  return c;
}

const std::vector<Pose> kPoses = {{0.0, 0.0},       {0.7, 0.3},  {-2.0, -1.1},
                                  {0.0, kPi / 2},   {1.0, -kPi / 2}, {-kPi, 0.2}};

// docs/spec.md §2's camera terms against hand-computed values: a non-cubic
// 5x3x9 grid, spacing (2, 0.5, 0.25), origin (-10, 5, 100). The box is
// 8 x 1 x 2, its centre (4, 0.5, 1), R = sqrt(69)/2, so at d = 4 the eye is
// 2*sqrt(69) from the centre.
void ExpectNear3(const std::array<double, 3>& got, const std::array<double, 3>& want, const char* what) {
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-12) << what << "[" << k << "]";
}

TEST(CameraTerms, HandComputedNonCubicSpacingOrigin) {
  CameraOptions cam;  // d = 4, fov 30
  cam.fov_y_deg = 25.0;
  const std::array<double, 3> sp{2.0, 0.5, 0.25}, o{-10.0, 5.0, 100.0};
  const double dr = 2.0 * std::sqrt(69.0);
  const std::array<double, 3> focal{-6.0, 5.5, 101.0};
  struct Case {
    Pose pose;
    std::array<double, 3> eye, up;
  };
  const double s3 = std::sin(0.3), c3 = std::cos(0.3), s4 = std::sin(0.4), c4 = std::cos(0.4);
  const Case cases[] = {
      // theta = phi = 0: on +z looking down -z, +y up.
      {{0.0, 0.0}, {-6.0, 5.5, 101.0 + dr}, {0.0, 1.0, 0.0}},
      // North pole: above, looking down -y; right = +x, so up = -z.
      {{0.0, kPi / 2}, {-6.0, 5.5 + dr, 101.0}, {0.0, 0.0, -1.0}},
      // South pole at theta = pi/2: right = -z, fwd = +y, up = +x.
      {{kPi / 2, -kPi / 2}, {-6.0, 5.5 - dr, 101.0}, {1.0, 0.0, 0.0}},
      // Canonical (0.3, 0.4): up = (-sin(phi) sin(theta), cos(phi), -sin(phi) cos(theta)).
      {{0.3, 0.4}, {-6.0 + dr * c4 * s3, 5.5 + dr * s4, 101.0 + dr * c4 * c3}, {-s4 * s3, c4, -s4 * c3}},
      // Non-canonical (0.3, pi - 0.4) = canonical (0.3 + pi, 0.4): the same
      // eye, and the up of the view the engine renders (+y side), not the
      // raw formula's flipped one.
      {{0.3, kPi - 0.4}, {-6.0 - dr * c4 * s3, 5.5 + dr * s4, 101.0 - dr * c4 * c3}, {s4 * s3, c4, s4 * c3}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(::testing::Message() << "pose " << c.pose.theta << " " << c.pose.phi);
    const CameraTerms t = ComputeCameraTerms(cam, 5, 3, 9, sp, o, c.pose);
    ExpectNear3(t.eye, c.eye, "eye");
    ExpectNear3(t.focal_point, focal, "focal_point");
    ExpectNear3(t.view_up, c.up, "view_up");
    EXPECT_EQ(t.view_angle_deg, 25.0);
    // view_up is unit and at right angles to the line of sight.
    double dot = 0, len = 0;
    for (int k = 0; k < 3; ++k) {
      dot += t.view_up[k] * (t.focal_point[k] - t.eye[k]);
      len += t.view_up[k] * t.view_up[k];
    }
    EXPECT_NEAR(dot, 0.0, 1e-9);
    EXPECT_NEAR(len, 1.0, 1e-12);
  }
  // The non-canonical pose gives exactly the canonical pose's terms.
  const CameraTerms a = ComputeCameraTerms(cam, 5, 3, 9, sp, o, {0.3, kPi - 0.4});
  const CameraTerms b = ComputeCameraTerms(cam, 5, 3, 9, sp, o, CanonicalPose({0.3, kPi - 0.4}));
  EXPECT_EQ(a.eye, b.eye);
  EXPECT_EQ(a.view_up, b.view_up);
}

// One definition: the terms minus the origin are the engines' float frame.
TEST(CameraTerms, MatchTheEnginesFrameAndTheVolumeOverloads) {
  Volume vol;
  vol.nx = 5;
  vol.ny = 3;
  vol.nz = 9;
  vol.sx = 2.0f;
  vol.sy = 0.5f;
  vol.sz = 0.3f;  // not exact in float: the overloads widen the float
  vol.ox = -10;
  vol.oy = 5;
  vol.oz = 100;
  vol.data.assign(vol.voxel_count(), 0.0f);
  vol.data[7] = 1.0f;
  auto e = Cpu(1);
  auto v = e->Upload(vol, NanPolicy::kReject).value();
  CameraOptions cam;
  cam.distance = 2.5;
  for (const Pose& p : kPoses) {
    const CameraTerms t = ComputeCameraTerms(cam, vol, p);
    const CameraTerms r = ComputeCameraTerms(cam, *v, {vol.ox, vol.oy, vol.oz}, p);
    EXPECT_EQ(t.eye, r.eye);
    EXPECT_EQ(t.view_up, r.view_up);
    const auto f = MakeCameraFrame(*v, cam, CanonicalPose(p));
    EXPECT_EQ(static_cast<float>(t.eye[0] - vol.ox), f.eye.x);
    EXPECT_EQ(static_cast<float>(t.eye[1] - vol.oy), f.eye.y);
    EXPECT_EQ(static_cast<float>(t.eye[2] - vol.oz), f.eye.z);
    EXPECT_EQ(static_cast<float>(t.view_up[0]), f.up.x);
    EXPECT_EQ(static_cast<float>(t.view_up[1]), f.up.y);
    EXPECT_EQ(static_cast<float>(t.view_up[2]), f.up.z);
    EXPECT_NEAR(t.focal_point[0], -10 + 4.0, 1e-12);
    EXPECT_NEAR(t.focal_point[1], 5 + 0.5, 1e-12);
    EXPECT_NEAR(t.focal_point[2], 100 + 0.5 * 8 * double(0.3f), 1e-12);
  }
}

TEST(CpuEngine, SkippingChangesNoCount) {
  auto e = Cpu();
  auto v = e->Upload(testing::MakeBlobs(40), NanPolicy::kReject).value();
  for (ColourMode colour : {ColourMode::kComposite, ColourMode::kSample}) {
    for (double ert : {0.0, 0.9}) {
      ViewConfig on = SmallConfig();
      on.metric.colour = colour;
      on.metric.ert = ert;
      ViewConfig off = on;
      off.metric.empty_space_skipping = false;
      uint64_t skipped_total = 0;
      for (const Pose& p : kPoses) {
        ViewResult ron, roff;
        const auto hon = e->ViewHistogram(*v, on, p, &ron).value();
        const auto hoff = e->ViewHistogram(*v, off, p, &roff).value();
        ASSERT_EQ(hon.counts, hoff.counts) << "pose " << p.theta << "," << p.phi;
        // Every sample is either marched or skipped, whatever the path.
        EXPECT_EQ(ron.samples_marched + ron.samples_skipped,
                  roff.samples_marched + roff.samples_skipped);
        EXPECT_LT(ron.samples_marched, roff.samples_marched);
        skipped_total += ron.samples_skipped;
      }
      EXPECT_GT(skipped_total, 0u);
    }
  }
}

TEST(CpuEngine, DeterministicAcrossRunsAndThreads) {
  auto v1 = testing::MakeNoisy(32);
  std::vector<JointHistogram> hs;
  for (int threads : {1, 2, 3, 5}) {
    auto e = Cpu(threads);
    auto v = e->Upload(v1, NanPolicy::kReject).value();
    for (int run = 0; run < 2; ++run) {
      hs.push_back(e->ViewHistogram(*v, SmallConfig(37), {0.4, 0.2}, nullptr).value());
    }
  }
  for (size_t i = 1; i < hs.size(); ++i) EXPECT_EQ(hs[i].counts, hs[0].counts) << i;
}

TEST(CpuEngine, BatchEqualsOneByOne) {
  auto e = Cpu(2);
  auto v = e->Upload(testing::MakeBlobs(32), NanPolicy::kReject).value();
  const auto poses = FibonacciViews(9);  // >= 2 x threads: the per-view path
  const auto batch = e->EvaluateViews(*v, SmallConfig(32), poses).value();
  ASSERT_EQ(batch.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto one = e->EvaluateViews(*v, SmallConfig(32), std::span(&poses[i], 1)).value();
    EXPECT_EQ(one[0].mi.samples, batch[i].mi.samples);
    EXPECT_EQ(one[0].mi.mi_bits, batch[i].mi.mi_bits);
    EXPECT_EQ(one[0].samples_marched, batch[i].samples_marched);
  }
}

// A long call is split into turns (EvalControl::yield, once each
// kYieldPixels of work, from the calling thread): a 600^2 render and each
// 600^2 view yield (360k pixels: five slabs or passes each), a 48^2 batch never,
// and the answers are the same with or without the hook (a large batch of
// 4 views, split per view, equals each view alone).
TEST(CpuEngine, LongCallsYieldBetweenSlabsAndAnswerTheSame) {
  auto e = Cpu(2);
  auto v = e->Upload(testing::MakeBlobs(32), NanPolicy::kReject).value();
  const std::thread::id caller = std::this_thread::get_id();
  int yields = 0;
  bool on_caller = true;
  EvalControl hook;
  hook.yield = [&] {
    ++yields;
    on_caller = on_caller && std::this_thread::get_id() == caller;
  };
  const ViewConfig big = SmallConfig(600);
  const Pose pose{0.7, 0.3};
  const auto img = e->Render(*v, big, pose, hook).value();
  EXPECT_GE(yields, 4);
  EXPECT_EQ(img.rgba, e->Render(*v, big, pose).value().rgba);
  yields = 0;
  const auto poses = FibonacciViews(4);  // >= 2 x threads, but over kWholeViewPixels: per view
  const auto batch = e->EvaluateViews(*v, big, poses, hook).value();
  EXPECT_GE(yields, 4 * 4);
  EXPECT_TRUE(on_caller);
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto one = e->EvaluateViews(*v, big, std::span(&poses[i], 1)).value();
    EXPECT_EQ(one[0].mi.samples, batch[i].mi.samples) << i;
    EXPECT_EQ(one[0].mi.mi_bits, batch[i].mi.mi_bits) << i;
  }
  yields = 0;
  ASSERT_TRUE(e->EvaluateViews(*v, SmallConfig(48), FibonacciViews(8), hook).ok());
  EXPECT_EQ(yields, 0);
}

TEST(CpuEngine, CanonicalPoseEquivalence) {
  auto e = Cpu();
  auto v = e->Upload(testing::MakeNoisy(32), NanPolicy::kReject).value();
  for (const Pose& p : std::vector<Pose>{{0.3, 0.4}, {-1.2, -0.9}, {2.5, 1.2}}) {
    const Pose twin{p.theta + kPi, kPi - p.phi};
    const std::vector<Pose> both = {p, twin};
    const auto r = e->EvaluateViews(*v, SmallConfig(), both).value();
    EXPECT_NEAR(r[0].mi.mi_bits, r[1].mi.mi_bits, 1e-4);
    EXPECT_NEAR(r[1].pose.theta, CanonicalPose(p).theta, 1e-9);
    EXPECT_NEAR(r[1].pose.phi, CanonicalPose(p).phi, 1e-9);
    EXPECT_GE(r[1].pose.theta, -kPi);
    EXPECT_LT(r[1].pose.theta, kPi);
  }
}

TEST(CpuEngine, ConstantFieldHasZeroMi) {
  Volume c;
  c.nx = c.ny = c.nz = 16;
  c.data.assign(c.voxel_count(), 3.0f);
  auto e = Cpu();
  auto v = e->Upload(c, NanPolicy::kReject).value();
  // hi == lo: v = 0, where the default TF has zero opacity: empty view.
  auto r = e->EvaluateViews(*v, SmallConfig(), std::vector<Pose>{{0, 0}}).value();
  EXPECT_TRUE(r[0].mi.empty);
  EXPECT_EQ(r[0].mi.mi_bits, 0.0);
  // Count every sample: one value bin, colours vary -> MI exactly 0, no NaN.
  ViewConfig all = SmallConfig();
  all.metric.count = CountMode::kAll;
  r = e->EvaluateViews(*v, all, std::vector<Pose>{{0, 0}}).value();
  EXPECT_FALSE(r[0].mi.empty);
  EXPECT_EQ(r[0].mi.mi_bits, 0.0);
  EXPECT_EQ(r[0].mi.h_x_bits, 0.0);
  EXPECT_FALSE(std::isnan(r[0].mi.mi_plugin_bits));
}

TEST(CpuEngine, CountAllIncludesInvisible) {
  auto e = Cpu();
  auto v = e->Upload(testing::MakeBlobs(32), NanPolicy::kReject).value();
  ViewConfig vis = SmallConfig(), all = SmallConfig();
  all.metric.count = CountMode::kAll;
  const Pose p{0.2, 0.1};
  const auto rv = e->EvaluateViews(*v, vis, std::span(&p, 1)).value();
  const auto ra = e->EvaluateViews(*v, all, std::span(&p, 1)).value();
  EXPECT_GT(ra[0].mi.samples, rv[0].mi.samples);
  EXPECT_EQ(ra[0].samples_skipped, 0u);  // no skipping under count = ALL
  EXPECT_EQ(ra[0].mi.samples, ra[0].samples_marched);  // no NaN: every sample counts
}

TEST(CpuEngine, NanPolicies) {
  auto vol = testing::MakeBlobs(32);
  testing::MaskBelowX(&vol, 12);
  auto e = Cpu();
  auto rejected = e->Upload(vol, NanPolicy::kReject);
  ASSERT_FALSE(rejected.ok());
  EXPECT_EQ(rejected.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(rejected.status().message().find("NaN"), std::string::npos);

  auto v = e->Upload(vol, NanPolicy::kEmpty).value();
  EXPECT_EQ(v->nan_nodes, 12u * 32 * 32);
  ViewConfig all = SmallConfig(24);
  all.metric.count = CountMode::kAll;
  const Pose p{0.5, 0.3};
  const auto r = e->EvaluateViews(*v, all, std::span(&p, 1)).value();
  // Independent count: samples whose cell has no NaN node (x cell >= 12).
  const auto frame = MakeCameraFrame(*v, all.camera, p);
  const auto params = MakeMarchParams(*v, all);
  uint64_t want = 0, total = 0;
  for (int j = 0; j < frame.height; ++j) {
    for (int i = 0; i < frame.width; ++i) {
      const auto ray = kernels::PixelSampleRay(frame, params, i, j);  // the pixel's sample offset
      float t0, t1;
      if (!kernels::IntersectBox(ray, {0, 0, 0}, params.box_hi, &t0, &t1)) continue;
      const int n = kernels::SampleCount(t0, t1, params.step, ray.offset);
      for (int k = 0; k < n; ++k) {
        const float t = t0 + (k + ray.offset) * params.step;
        const float gx = (ray.origin + t * ray.dir).x;
        ++total;
        if (kernels::CellIndex(gx, 32) >= 12) ++want;
      }
    }
  }
  EXPECT_EQ(r[0].mi.samples, want);
  EXPECT_EQ(r[0].samples_marched, total);
  EXPECT_TRUE(std::isfinite(r[0].mi.mi_bits));
  float finite_max = -INFINITY;
  for (float x : vol.data) {
    if (!std::isnan(x)) finite_max = std::max(finite_max, x);
  }
  EXPECT_EQ(v->value_max, finite_max);  // the range ignores NaN nodes
}

TEST(CpuEngine, AllNanVolumeIsEmpty) {
  Volume vol;
  vol.nx = vol.ny = vol.nz = 8;
  vol.data.assign(vol.voxel_count(), std::nanf(""));
  auto e = Cpu();
  auto v = e->Upload(vol, NanPolicy::kEmpty).value();
  const auto r = e->EvaluateViews(*v, SmallConfig(16), std::vector<Pose>{{0, 0}}).value();
  EXPECT_TRUE(r[0].mi.empty);
  EXPECT_EQ(r[0].mi.mi_bits, 0.0);
}

TEST(CpuEngine, InfinityRefusedUnderEveryPolicy) {
  auto vol = testing::MakeBlobs(8);
  vol.data[100] = INFINITY;
  auto e = Cpu();
  for (NanPolicy policy : {NanPolicy::kReject, NanPolicy::kEmpty}) {
    auto r = e->Upload(vol, policy);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("+inf"), std::string::npos) << r.status().message();
  }
}

// Volumes above 4 M voxels are scanned in parallel chunks: the reported node
// is still the first bad one, and the range and NaN count are whole.
TEST(CpuEngine, LargeVolumeScansAreExactAndDeterministic) {
  Volume vol;
  vol.nx = vol.ny = vol.nz = 170;  // 4.9 M voxels
  vol.data.assign(vol.voxel_count(), 1.0f);
  auto at = [&](int i, int j, int k) -> float& { return vol.data[i + 170 * (j + 170 * static_cast<size_t>(k))]; };
  at(7, 8, 150) = std::nanf("");
  at(5, 6, 100) = std::nanf("");
  at(1, 2, 3) = -4.0f;
  at(160, 161, 169) = 9.0f;
  auto e = Cpu();
  auto r = e->Upload(vol, NanPolicy::kReject);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("(5,6,100) is NaN"), std::string::npos) << r.status().message();
  auto v = e->Upload(vol, NanPolicy::kEmpty).value();
  EXPECT_EQ(v->nan_nodes, 2u);
  EXPECT_EQ(v->value_min, -4.0);
  EXPECT_EQ(v->value_max, 9.0);
  // The brick holding node (160,161,169) has max 9; one far from it has 1.
  const auto& g = v->bricks;
  const int bs = g.brick_size;
  const size_t b = (static_cast<size_t>(std::min(169 / bs, g.bnz - 1)) * g.bny + 161 / bs) * g.bnx + 160 / bs;
  EXPECT_EQ(g.max[b], 9.0f);
  EXPECT_EQ(g.max[0], 1.0f);
  EXPECT_EQ(g.min[0], -4.0f);
}

TEST(CpuEngine, UploadOwnedAndReclaimStorage) {
  auto e = Cpu();
  const Volume original = testing::MakeBlobs(24);
  auto copied = e->Upload(original, NanPolicy::kReject).value();
  Volume moved = original;
  auto owned = e->UploadOwned(std::move(moved), NanPolicy::kReject).value();
  const Pose p{0.3, 0.1};
  EXPECT_EQ(e->ViewHistogram(*copied, SmallConfig(24), p, nullptr).value().counts,
            e->ViewHistogram(*owned, SmallConfig(24), p, nullptr).value().counts);
  // A refused volume keeps its data: nothing the caller gave is lost.
  Volume bad = original;
  bad.data[5] = std::nanf("");
  EXPECT_FALSE(e->UploadOwned(std::move(bad), NanPolicy::kReject).ok());
  EXPECT_EQ(bad.data.size(), original.data.size());
  // Storage comes back only from the last holder.
  auto held = owned;
  EXPECT_TRUE(e->ReclaimStorage(std::move(owned)).empty());
  const auto storage = e->ReclaimStorage(std::move(held));
  EXPECT_EQ(storage, original.data);
}

TEST(CpuEngine, SkipTableIsCachedPerTransferFunctionAndRange) {
  auto e = Cpu();
  auto v = e->Upload(testing::MakeBlobs(24), NanPolicy::kReject).value();
  ViewConfig c = SmallConfig(16);
  const auto a = BrickSkipTable(*v, c);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(BrickSkipTable(*v, c), a);  // same TF and range: the same table
  EXPECT_EQ(*a, BrickSkipDistances(v->bricks, BrickVisibility(v->bricks, c.tf, RangeInUse(*v, c.metric))));
  c.metric.fixed_range = true;
  c.metric.range_lo = 0.0;
  c.metric.range_hi = 10.0;
  const auto b = BrickSkipTable(*v, c);
  EXPECT_NE(b, a);
  EXPECT_EQ(*b, BrickSkipDistances(v->bricks, BrickVisibility(v->bricks, c.tf, RangeInUse(*v, c.metric))));
  c.metric.count = CountMode::kAll;
  EXPECT_EQ(BrickSkipTable(*v, c), nullptr);  // no skipping under count = ALL
  c.metric.count = CountMode::kVisible;
  c.metric.empty_space_skipping = false;
  EXPECT_EQ(BrickSkipTable(*v, c), nullptr);
}

TEST(CpuEngine, ValidationMessages) {
  auto e = Cpu();
  Volume bad;
  bad.nx = 512;
  bad.ny = 512;
  bad.nz = 0;
  auto r = e->Upload(bad, NanPolicy::kReject);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "volume dims 512x512x0 invalid: every dimension must be >= 2");
  Volume shortv;
  shortv.nx = shortv.ny = shortv.nz = 4;
  shortv.data.resize(10);
  EXPECT_FALSE(e->Upload(shortv, NanPolicy::kReject).ok());
  // A voxel count past 2^64 is named, not just "overflows".
  Volume huge;
  huge.nx = huge.ny = huge.nz = 1 << 30;
  r = e->Upload(huge, NanPolicy::kReject);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "volume dims 1073741824x1073741824x1073741824 invalid: the voxel "
                                  "count 1237940039285380274899124224 overflows 64 bits");

  auto v = e->Upload(testing::MakeBlobs(8), NanPolicy::kReject).value();
  ViewConfig c = SmallConfig();
  c.metric.value_bins = 1;
  auto q = e->EvaluateViews(*v, c, std::vector<Pose>{{0, 0}});
  ASSERT_FALSE(q.ok());
  EXPECT_NE(q.status().message().find("bins 1"), std::string::npos) << q.status().message();
  c = SmallConfig();
  c.camera.width = 0;
  EXPECT_FALSE(e->EvaluateViews(*v, c, std::vector<Pose>{{0, 0}}).ok());
  c = SmallConfig();
  c.metric.ert = 1.5;
  EXPECT_FALSE(e->EvaluateViews(*v, c, std::vector<Pose>{{0, 0}}).ok());
  c = SmallConfig();
  c.metric.fixed_range = true;
  c.metric.range_lo = 2;
  c.metric.range_hi = 1;
  EXPECT_FALSE(e->EvaluateViews(*v, c, std::vector<Pose>{{0, 0}}).ok());
}

TEST(CpuEngine, CancelStopsABatch) {
  auto e = Cpu(2);
  auto v = e->Upload(testing::MakeBlobs(16), NanPolicy::kReject).value();
  EvalControl control;
  int polls = 0;
  control.cancelled = [&] { return ++polls > 3; };
  auto r = e->EvaluateViews(*v, SmallConfig(16), FibonacciViews(50), control);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
}

TEST(CpuEngine, RenderShowsTheBlobOnBlack) {
  auto e = Cpu();
  auto v = e->Upload(testing::MakeBlobs(32), NanPolicy::kReject).value();
  const auto img = e->Render(*v, SmallConfig(64), {0, 0}).value();
  ASSERT_EQ(img.width, 64);
  ASSERT_EQ(img.rgba.size(), 64u * 64 * 4);
  EXPECT_EQ(img.rgba[0], 0);  // a corner ray misses the box
  int lit = 0;
  for (size_t p = 0; p < img.rgba.size(); p += 4) lit += img.rgba[p] + img.rgba[p + 1] + img.rgba[p + 2] > 30;
  EXPECT_GT(lit, 64 * 64 / 40);
}

TEST(CpuEngine, FixedRangeChangesBinning) {
  auto e = Cpu();
  auto v = e->Upload(testing::MakeBlobs(24), NanPolicy::kReject).value();
  ViewConfig c = SmallConfig(24);
  const Pose p{0.1, 0.1};
  const auto a = e->EvaluateViews(*v, c, std::span(&p, 1)).value();
  c.metric.fixed_range = true;
  c.metric.range_lo = v->value_min;
  c.metric.range_hi = v->value_max;
  const auto b = e->EvaluateViews(*v, c, std::span(&p, 1)).value();
  EXPECT_EQ(a[0].mi.mi_bits, b[0].mi.mi_bits);  // pinned to its own range: same
  c.metric.range_hi = v->value_max * 4;
  const auto d = e->EvaluateViews(*v, c, std::span(&p, 1)).value();
  EXPECT_NE(a[0].mi.samples, d[0].mi.samples);
}

}  // namespace
}  // namespace vopt
