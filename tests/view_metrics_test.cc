// docs/spec.md §5 "Other metrics" by hand: one ray through a tiny ramp whose
// every weight is exact (the golden hand case's volume), a view that sees
// nothing, the depth bins' near and far ends, and the score under each
// metric. The engines' agreement is the conformance suite's; the float64
// reference's is golden_test's.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "kernels/march.h"
#include "kernels/view_metrics.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

// 3 x 3 x 5 nodes, node (i, j, k) = k, seen down -z by one ray through
// nodes (1, 1, k): step 1 and centred offsets give 4 samples at z = 3.5 ..
// 0.5, v = 7/8, 5/8, 3/8, 1/8; TF r = v, opacity 0.5, so alpha = 0.5 exactly.
struct HandRay {
  Volume volume;
  ViewConfig config;
  HandRay() {
    volume.nx = volume.ny = 3;
    volume.nz = 5;
    for (int k = 0; k < 5; ++k) {
      for (int n = 0; n < 9; ++n) volume.data.push_back(static_cast<float>(k));
    }
    TransferFunctionSpec tf;
    tf.table_size = 2;
    tf.points = {{0.0, {0.0, 0.0, 0.0, 0.5}}, {1.0, {1.0, 0.0, 0.0, 0.5}}};
    config.tf = BuildTransferFunction(tf).value();
    config.camera.width = config.camera.height = 1;
    config.metric.step_factor = 1.0;
    config.metric.value_bins = 2;
    config.metric.colour_levels = 2;
    config.metric.binning = Binning::kNearest;
    config.metric.sample_offset = SampleOffset::kCentre;
  }
  ViewResult Evaluate(ViewMetric m) {
    auto engine = CreateEngine(EngineKind::kCpu).value();
    auto resident = engine->Upload(volume, NanPolicy::kReject).value();
    ViewConfig c = config;
    c.metric.view_metric = m;
    return engine->EvaluateViews(*resident, c, std::vector<Pose>{{0.0, 0.0}}).value()[0];
  }
};

// Contributions (1 - A) alpha = 1/2, 1/4, 1/8, 1/16, times 65536 exactly:
// S = (8192 + 4096, 32768 + 16384) over the value bins (0, 1); M = (2, 2).
// D = 0.8 log2(0.8 / 0.5) + 0.2 log2(0.2 / 0.5). One pixel: every pixel
// histogram has one full bin, entropy 0; H(X) = 1 bit (2 and 2 samples), so
// dds = (0 + 1 / log2 2 + 0) / 3.
TEST(ViewMetrics, HandTracedRay) {
  HandRay h;
  const ViewResult r = h.Evaluate(ViewMetric::kVmi);
  const double d = 0.8 * std::log2(1.6) + 0.2 * std::log2(0.4);
  EXPECT_NEAR(r.mi.vmi_bits, d, 1e-15);
  EXPECT_EQ(r.mi.mi_bits, r.mi.vmi_bits);
  EXPECT_EQ(r.mi.viewpoint_entropy_bits, 0.0);
  EXPECT_EQ(r.mi.lightness_entropy_bits, 0.0);
  EXPECT_EQ(r.mi.depth_entropy_bits, 0.0);
  EXPECT_EQ(r.mi.h_x_bits, 1.0);
  EXPECT_NEAR(r.mi.dds, 1.0 / 3.0, 1e-15);
  EXPECT_EQ(h.Evaluate(ViewMetric::kDds).mi.mi_bits, r.mi.dds);
  EXPECT_EQ(h.Evaluate(ViewMetric::kDataEntropy).mi.mi_bits, 1.0);
  // Under data_colour_mi the score is the MI and nothing else is counted.
  const ViewResult plain = h.Evaluate(ViewMetric::kDataColourMi);
  EXPECT_EQ(plain.mi.mi_bits, r.mi.mi_mm_bits);
  EXPECT_EQ(plain.mi.vmi_bits, 0.0);
  EXPECT_EQ(plain.mi.dds, 0.0);
}

// The ray's depth is the first sample's t (A = 1/2 after it); its bin is
// floor((t - 3R) 256 / 2R) at d = 4. The eye is at z = 2 + 4R, the box's top
// at z = 4, so t = 4R - 2 + 0.5.
TEST(ViewMetrics, DepthIsTheFirstSampleReachingHalfOpacity) {
  HandRay h;
  h.config.metric.view_metric = ViewMetric::kDepthEntropy;
  auto engine = CreateEngine(EngineKind::kCpu).value();
  auto resident = engine->Upload(h.volume, NanPolicy::kReject).value();
  const kernels::MarchParams p = MakeMarchParams(*resident, h.config);
  const double radius = std::sqrt(4.0 + 4.0 + 16.0) / 2.0;
  EXPECT_EQ(p.depth_near, static_cast<float>(3.0 * radius));
  EXPECT_EQ(p.depth_scale, static_cast<float>(256.0 / (2.0 * radius)));
  std::vector<kernels::Rgba> tf;
  for (const auto& e : h.config.tf.table) tf.push_back({e[0], e[1], e[2], e[3]});
  kernels::MarchParams q = p;
  q.tf = tf.data();
  const std::vector<float> data = h.volume.data;
  const kernels::TrilinearSampler sampler{{data.data(), 3, 3, 5}};
  const kernels::CameraFrame f = MakeCameraFrame(*resident, h.config.camera, {0.0, 0.0});
  // The other metrics' march: a contributing sink (the engines wrap their
  // counting sink so; here a null one with the contributions in an array).
  struct ArrayTarget {
    std::vector<uint64_t>* counts;
    void Add(uint32_t i, uint64_t n) { (*counts)[i] += n; }
  };
  const kernels::MetricLayout layout{8, 2};
  std::vector<uint64_t> counts(layout.size(), 0);
  kernels::NullSink sink;
  kernels::ContributionRun<ArrayTarget> run{{&counts}, layout};
  kernels::ContributingSink<kernels::NullSink, decltype(run)> both{sink, run};
  const kernels::RayOutcome o = kernels::MarchRay(q, sampler, kernels::PixelSampleRay(f, q, 0, 0), both);
  run.Flush();
  EXPECT_EQ(counts[layout.met() + 1], 2u);  // HandTracedRay's contributions: 2 samples met in each bin
  EXPECT_EQ(counts[layout.seen() + 1], 32768u + 16384u);
  EXPECT_NEAR(o.depth, 4.0 * radius - 2.0 + 0.5, 1e-5);
  EXPECT_EQ(kernels::DepthBin(q, o.depth), static_cast<int>(std::floor((4.0 * radius - 1.5 - 3.0 * radius) *
                                                                        256.0 / (2.0 * radius))));
  EXPECT_EQ(kernels::DepthBin(q, -1.0f), kernels::kDepthBins);       // never reached 1/2
  EXPECT_EQ(kernels::DepthBin(q, 1e9f), kernels::kDepthBins - 1);    // clamped at the far end
  EXPECT_EQ(kernels::DepthBin(q, 0.0f), 0);                          // and at the near one
  // The data_colour_mi march (a plain sink) tracks no depth.
  EXPECT_LT(kernels::MarchRay(q, sampler, kernels::PixelSampleRay(f, q, 0, 0), sink).depth, 0.0f);
}

// A TF with no opacity: every pixel black and at no depth, so every pixel
// entropy is 0, nothing contributes (vmi 0) and the view is empty.
TEST(ViewMetrics, AViewThatSeesNothingScoresZero) {
  HandRay h;
  TransferFunctionSpec clear;
  clear.points = {{0.0, {1.0, 1.0, 1.0, 0.0}}, {1.0, {1.0, 1.0, 1.0, 0.0}}};
  h.config.tf = BuildTransferFunction(clear).value();
  h.config.camera.width = h.config.camera.height = 16;
  for (ViewMetric m : {ViewMetric::kViewpointEntropy, ViewMetric::kDepthEntropy, ViewMetric::kDds,
                       ViewMetric::kVmi}) {
    const ViewResult r = h.Evaluate(m);
    EXPECT_TRUE(r.mi.empty);
    EXPECT_EQ(r.mi.mi_bits, 0.0) << ToString(m);
    EXPECT_EQ(r.mi.viewpoint_entropy_bits + r.mi.depth_entropy_bits + r.mi.vmi_bits + r.mi.dds, 0.0);
  }
}

// Pixels that miss the box count too (the background is black and at no
// depth): from d = 4 the ramp covers the middle of a 16 x 16 view, so the
// pixels split between colours and depths; seen from d = 1.5 every ray
// enters the box's top and reaches r > 1/2, so every pixel has one colour.
TEST(ViewMetrics, BackgroundPixelsCount) {
  HandRay h;
  h.config.camera.width = h.config.camera.height = 16;
  h.config.camera.distance = 1.5;
  EXPECT_EQ(h.Evaluate(ViewMetric::kViewpointEntropy).mi.viewpoint_entropy_bits, 0.0);
  h.config.camera.distance = 4.0;
  const ViewResult r = h.Evaluate(ViewMetric::kViewpointEntropy);
  EXPECT_GT(r.mi.viewpoint_entropy_bits, 0.0);
  EXPECT_GT(r.mi.depth_entropy_bits, 0.0);
  EXPECT_LE(r.mi.viewpoint_entropy_bits, std::log2(8.0));
  EXPECT_LE(r.mi.depth_entropy_bits, std::log2(257.0));
}

}  // namespace
}  // namespace vopt::engine
