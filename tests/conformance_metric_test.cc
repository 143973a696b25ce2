// The conformance suite's cases for docs/spec.md §5 "Other metrics": every
// engine gives the single-threaded CPU engine's values bit for bit under
// each metric, options and volume; the metrics leave the joint histogram's
// numbers alone; skipping changes none of them; a banded view adds up.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "conformance_fixture.h"

namespace vopt::engine::conformance {
namespace {

constexpr ViewMetric kOthers[] = {ViewMetric::kViewpointEntropy, ViewMetric::kDepthEntropy, ViewMetric::kDataEntropy,
                                  ViewMetric::kDds, ViewMetric::kVmi};

// Every field of docs/spec.md §5's report, the five metrics included.
void ExpectSameMetrics(const ViewResult& a, const ViewResult& b) {
  EXPECT_EQ(a.mi.mi_bits, b.mi.mi_bits);
  EXPECT_EQ(a.mi.mi_plugin_bits, b.mi.mi_plugin_bits);
  EXPECT_EQ(a.mi.h_x_bits, b.mi.h_x_bits);
  EXPECT_EQ(a.mi.viewpoint_entropy_bits, b.mi.viewpoint_entropy_bits);
  EXPECT_EQ(a.mi.lightness_entropy_bits, b.mi.lightness_entropy_bits);
  EXPECT_EQ(a.mi.depth_entropy_bits, b.mi.depth_entropy_bits);
  EXPECT_EQ(a.mi.vmi_bits, b.mi.vmi_bits);
  EXPECT_EQ(a.mi.dds, b.mi.dds);
  EXPECT_EQ(a.samples_marched, b.samples_marched);
  EXPECT_EQ(a.samples_skipped, b.samples_skipped);
}

// The metric's value is the score, and the pixel metrics are not trivial.
void ExpectScoreIsTheMetric(const ViewResult& r, ViewMetric m) {
  const double want = m == ViewMetric::kViewpointEntropy ? r.mi.viewpoint_entropy_bits
                      : m == ViewMetric::kDepthEntropy   ? r.mi.depth_entropy_bits
                      : m == ViewMetric::kDataEntropy    ? r.mi.h_x_bits
                      : m == ViewMetric::kDds            ? r.mi.dds
                                                         : r.mi.vmi_bits;
  EXPECT_EQ(r.mi.mi_bits, want);
  EXPECT_GE(r.mi.dds, 0.0);
  EXPECT_LE(r.mi.dds, 1.0);
  EXPECT_GE(r.mi.vmi_bits, 0.0);
}

TEST_P(Conformance, OtherMetricsMatchReference) {
  auto volumes = RealVolumes();
  volumes.push_back({"synthetic-nan", SyntheticVolume(true), NanPolicy::kEmpty});
  for (const auto& nv : volumes) {
    auto dut = Up(*engine_, nv.volume, nv.policy);
    auto ref = Up(*ref_, nv.volume, nv.policy);
    ASSERT_TRUE(dut && ref);
    for (Binning binning : {Binning::kLinear, Binning::kNearest}) {
      for (ViewMetric m : kOthers) {
        SCOPED_TRACE(nv.name + " " + ToString(binning) + " " + ToString(m));
        ViewConfig c = BaseConfig(48);
        c.metric.binning = binning;
        c.metric.nan_policy = nv.policy;
        c.metric.view_metric = m;
        auto got = engine_->EvaluateViews(*dut, c, TestPoses());
        auto want = ref_->EvaluateViews(*ref, c, TestPoses());
        ASSERT_TRUE(got.ok() && want.ok()) << got.status().ToString() << want.status().ToString();
        for (size_t k = 0; k < want->size(); ++k) {
          ExpectSameMetrics((*got)[k], (*want)[k]);
          ExpectScoreIsTheMetric((*want)[k], m);
        }
        ViewResult one;
        ASSERT_TRUE(engine_->ViewHistogram(*dut, c, TestPoses()[1], &one).ok());
        ExpectSameMetrics(one, (*want)[1]);
      }
    }
  }
}

TEST_P(Conformance, OtherMetricsUnderErtCountAllSampleColourAndNoSkipping) {
  const Volume v = SyntheticVolume(false);
  auto dut = Up(*engine_, v, NanPolicy::kReject);
  auto ref = Up(*ref_, v, NanPolicy::kReject);
  ASSERT_TRUE(dut && ref);
  for (int variant = 0; variant < 4; ++variant) {
    SCOPED_TRACE("variant " + std::to_string(variant));
    ViewConfig c = BaseConfig(40);
    c.metric.view_metric = ViewMetric::kDds;
    if (variant == 0) c.metric.ert = 0.7;
    if (variant == 1) c.metric.count = CountMode::kAll;
    if (variant == 2) c.metric.colour = ColourMode::kSample;
    if (variant == 3) c.camera.distance = 0.6;  // the eye inside the sphere: near = 0
    auto got = engine_->EvaluateViews(*dut, c, TestPoses());
    auto want = ref_->EvaluateViews(*ref, c, TestPoses());
    ASSERT_TRUE(got.ok() && want.ok());
    ViewConfig off = c;
    off.metric.empty_space_skipping = false;
    auto unskipped = ref_->EvaluateViews(*ref, off, TestPoses());
    ASSERT_TRUE(unskipped.ok());
    for (size_t k = 0; k < want->size(); ++k) {
      ExpectSameMetrics((*got)[k], (*want)[k]);
      EXPECT_EQ((*unskipped)[k].mi.dds, (*want)[k].mi.dds);
      EXPECT_EQ((*unskipped)[k].mi.vmi_bits, (*want)[k].mi.vmi_bits);
      EXPECT_EQ((*unskipped)[k].mi.depth_entropy_bits, (*want)[k].mi.depth_entropy_bits);
    }
  }
}

// The other metrics add counts beside the joint histogram, never to it: the
// data-colour numbers are data_colour_mi's, and under data_colour_mi the
// five fields stay 0.
TEST_P(Conformance, OtherMetricsLeaveTheJointHistogramAlone) {
  auto volumes = RealVolumes();
  auto dut = Up(*engine_, volumes[1].volume, NanPolicy::kReject);
  ASSERT_TRUE(dut);
  ViewConfig base = BaseConfig(48);
  auto plain = engine_->EvaluateViews(*dut, base, TestPoses());
  ASSERT_TRUE(plain.ok());
  for (const ViewResult& r : *plain) {
    EXPECT_EQ(r.mi.viewpoint_entropy_bits + r.mi.lightness_entropy_bits + r.mi.depth_entropy_bits +
                  r.mi.vmi_bits + r.mi.dds,
              0.0);
  }
  ViewConfig vmi = base;
  vmi.metric.view_metric = ViewMetric::kVmi;
  auto other = engine_->EvaluateViews(*dut, vmi, TestPoses());
  ASSERT_TRUE(other.ok());
  for (size_t k = 0; k < plain->size(); ++k) {
    EXPECT_EQ((*other)[k].mi.mi_plugin_bits, (*plain)[k].mi.mi_plugin_bits);
    EXPECT_EQ((*other)[k].mi.h_x_bits, (*plain)[k].mi.h_x_bits);
    EXPECT_EQ((*other)[k].mi.h_xy_bits, (*plain)[k].mi.h_xy_bits);
    EXPECT_EQ((*other)[k].samples_marched, (*plain)[k].samples_marched);
    EXPECT_GT((*other)[k].mi.viewpoint_entropy_bits, 0.0);
    EXPECT_GT((*other)[k].mi.depth_entropy_bits, 0.0);
  }
}

TEST_P(Conformance, OtherMetricsOfAViewLargerThanALaunchAddUpTheirBands) {
  if (GetParam() == EngineKind::kCpu) GTEST_SKIP() << "the cpu engine marches a view in tiles, not launches";
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig c = BaseConfig(4096);
  c.camera.height = 2112;  // 8.65M pixels: bands of 2048 and 64 rows
  c.metric.view_metric = ViewMetric::kDds;
  const Pose pose{0.4, -0.3};
  ViewResult whole;
  ASSERT_TRUE(engine_->ViewHistogram(*vol, c, pose, &whole).ok());
  auto banded = engine_->EvaluateViews(*vol, c, std::vector<Pose>{pose});
  ASSERT_TRUE(banded.ok()) << banded.status().ToString();
  ExpectSameMetrics((*banded)[0], whole);
}

}  // namespace
}  // namespace vopt::engine::conformance
