// The axis-view artifact and its fix (docs/spec.md §3 sample_offset, §4
// binning), on the CPU engine: on the rigid two-blob field (64^3, the line
// between the blobs along x; tests/bench/stability_volumes.h) at a 64^2
// image and the default TF, the +x axis view (theta = 90 deg, phi = 0) of
// nearest binning with centred samples stands far above the views 1 deg
// around it (every ray parallel to x meets the same interpolation phase),
// and with linear binning and R2 offsets it does not. The spike is
// tests/bench/stability.h's: the axis view's MI minus the mean of 8 views
// on a 1 deg ring, as a fraction of the range of a coarse G(12,6) map plus
// those 9 views. tests/bench/stability_bench.cc measures the same on more
// volumes, axes and image sizes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "bench/stability.h"
#include "bench/stability_volumes.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/view_sets.h"

namespace vopt {
namespace {

using namespace engine;

// The spike at the +x axis view, and the range it is a fraction of.
struct Spike {
  double fraction = 0, range_bits = 0, axis_bits = 0, ring_mean_bits = 0;
};

Spike PlusXSpike(Binning binning, SampleOffset offset) {
  auto engine = std::move(CreateEngine(EngineKind::kCpu)).value();
  auto vol = engine->Upload(bench::RigidTwoBlobs(64), NanPolicy::kReject).value();
  ViewConfig c;
  c.camera.width = c.camera.height = 64;
  c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
  c.metric.binning = binning;
  c.metric.sample_offset = offset;
  std::vector<Pose> views = GridViews(12, 6);
  const size_t map_n = views.size();
  const auto probe = bench::AxisProbe({{bench::kPi / 2, 0.0}});
  views.insert(views.end(), probe.begin(), probe.end());
  auto res = engine->EvaluateViews(*vol, c, views);
  EXPECT_TRUE(res.ok()) << res.status().ToString();
  if (!res.ok()) return {};
  std::vector<double> mi;
  for (const auto& r : *res) mi.push_back(r.mi.mi_bits);
  Spike s;
  s.range_bits = bench::RangeOf(mi);
  s.fraction = bench::Spikes(std::span<const double>(mi).subspan(map_n), s.range_bits).at(0);
  s.axis_bits = mi[map_n];
  for (int k = 1; k <= bench::kRingViews; ++k) s.ring_mean_bits += mi[map_n + k] / bench::kRingViews;
  std::printf("%s + %s: +x axis %.4f bits, ring mean %.4f bits, range %.4f bits: spike %.2f%% of the range\n",
              ToString(binning), ToString(offset), s.axis_bits, s.ring_mean_bits, s.range_bits, 100 * s.fraction);
  return s;
}

// Measured on the CPU engine at 478fd1b (the engine with both options): the
// +x spike is 0.753 bits under nearest + centre (axis 2.257, ring 1.504),
// 59.9 % of the map's range (1.256 bits); under linear + r2 it is 0.016 bits
// (axis 0.826, ring 0.810), 2.1 % of nearest + centre's in bits but 22.6 %
// of its own map's range, which is only 0.071 bits: the axis spikes were
// most of nearest + centre's range, and R2's lattice of offsets beats
// against the voxel grid as the pose turns (a ripple of about 0.02 bits
// over 1-2 deg at every pose, 5-20 % of that range on this field; see
// stability_bench). So the spike as a fraction of its own range is not the
// fix's measure here; the spike in bits is. Thresholds with margin:
TEST(StabilityTest, NearestCentreSpikesAtTheAxisView) {
  const Spike s = PlusXSpike(Binning::kNearest, SampleOffset::kCentre);
  // Measured 59.9 %; the artifact is well above 10 %.
  EXPECT_GE(s.fraction, 0.10) << "the artifact this test demonstrates has gone: retune it";
}

TEST(StabilityTest, LinearR2RemovesMostOfTheAxisSpike) {
  const Spike artifact = PlusXSpike(Binning::kNearest, SampleOffset::kCentre);
  const Spike fixed = PlusXSpike(Binning::kLinear, SampleOffset::kR2);
  const double artifact_bits = artifact.axis_bits - artifact.ring_mean_bits;
  const double fixed_bits = fixed.axis_bits - fixed.ring_mean_bits;
  ASSERT_GT(artifact_bits, 0.1);
  // Measured 2.1 % of the artifact's spike (0.016 of 0.753 bits); at most 10 %.
  EXPECT_LE(std::abs(fixed_bits), 0.10 * artifact_bits);
  // Measured 22.6 % of its own (small) range; at most 35 %.
  EXPECT_LE(fixed.fraction, 0.35);
}

// (A spike within 3 % of this 64^2 map's range does not hold: R2's own
// ripple is larger there; at 512^2 the non-aligned fields' spikes are
// within 1 %, docs/benchmarks.md "Stability".)

}  // namespace
}  // namespace vopt
