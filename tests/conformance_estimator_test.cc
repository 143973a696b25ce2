// The conformance suite's cases for docs/spec.md's estimator options,
// `binning` (NEAREST | LINEAR) and `sample_offset` (CENTRE | R2): every
// engine matches the single-threaded CPU engine cell for cell under each
// combination, skipping changes no count, and the options do what §3-§5 say
// (LINEAR adds 2^24 a counted sample, R2 moves samples, not their number).
#include <gtest/gtest.h>

#include <numeric>
#include <string>
#include <vector>

#include "conformance_fixture.h"

namespace vopt::engine::conformance {
namespace {

struct Combo {
  Binning binning;
  SampleOffset offset;
};

std::vector<Combo> Combos() {
  return {{Binning::kNearest, SampleOffset::kCentre},
          {Binning::kNearest, SampleOffset::kR2},
          {Binning::kLinear, SampleOffset::kCentre},
          {Binning::kLinear, SampleOffset::kR2}};
}

std::string Name(const Combo& c) {
  return std::string(ToString(c.binning)) + "/" + ToString(c.offset);
}

ViewConfig ComboConfig(const Combo& c, int size = 64) {
  ViewConfig config = BaseConfig(size);
  config.metric.binning = c.binning;
  config.metric.sample_offset = c.offset;
  return config;
}

TEST_P(Conformance, EstimatorOptionsMatchReference) {
  auto volumes = RealVolumes();
  volumes.push_back({"synthetic-nan", SyntheticVolume(true), NanPolicy::kEmpty});
  for (const Combo& combo : Combos()) {
    for (const auto& nv : volumes) {
      for (ColourMode colour : {ColourMode::kComposite, ColourMode::kSample}) {
        ViewConfig c = ComboConfig(combo);
        c.metric.colour = colour;
        c.metric.nan_policy = nv.policy;
        ExpectMatchesReference(nv.name + " " + Name(combo) + " " + ToString(colour), nv.volume, nv.policy, c,
                               TestPoses());
      }
    }
  }
}

TEST_P(Conformance, EstimatorOptionsUnderErtCountAllAndOddLevels) {
  const Volume v = SyntheticVolume(false);
  for (const Combo& combo : Combos()) {
    ViewConfig c = ComboConfig(combo, 48);
    c.metric.ert = 0.8;
    c.metric.value_bins = 37;
    c.metric.colour_levels = 5;
    ExpectMatchesReference("ert " + Name(combo), v, NanPolicy::kReject, c, TestPoses());
    c.metric.ert = 0.0;
    c.metric.count = CountMode::kAll;
    ExpectMatchesReference("count all " + Name(combo), v, NanPolicy::kReject, c, TestPoses());
  }
}

TEST_P(Conformance, EstimatorOptionsSkippingChangesNoCount) {
  const auto volumes = RealVolumes();
  for (const Combo& combo : Combos()) {
    for (const auto& nv : volumes) {
      auto vol = Up(*engine_, nv.volume, nv.policy);
      ASSERT_TRUE(vol);
      ViewConfig on = ComboConfig(combo);
      ViewConfig off = on;
      off.metric.empty_space_skipping = false;
      for (const Pose& p : TestPoses()) {
        ViewResult ron, roff;
        auto hon = engine_->ViewHistogram(*vol, on, p, &ron);
        auto hoff = engine_->ViewHistogram(*vol, off, p, &roff);
        ASSERT_TRUE(hon.ok() && hoff.ok());
        EXPECT_TRUE(SameCounts(hon.value(), hoff.value())) << nv.name << " " << Name(combo);
        EXPECT_EQ(ron.samples_marched + ron.samples_skipped, roff.samples_marched + roff.samples_skipped);
      }
    }
  }
}

// LINEAR spreads each counted sample over its cells with weights adding up
// to 2^24, so N = 2^24 x NEAREST's N and `samples` is the same; the cells
// it occupies are more. R2 keeps each ray's number of samples within one
// (the offset moves them by less than a step) but changes the counts.
TEST_P(Conformance, LinearWeighsEachSampleTwoToThe24AndR2MovesSamples) {
  const auto volumes = RealVolumes();
  const auto& nv = volumes.front();
  auto vol = Up(*engine_, nv.volume, nv.policy);
  ASSERT_TRUE(vol);
  for (SampleOffset offset : {SampleOffset::kCentre, SampleOffset::kR2}) {
    for (const Pose& p : TestPoses()) {
      ViewResult rn, rl;
      auto hn = engine_->ViewHistogram(*vol, ComboConfig({Binning::kNearest, offset}), p, &rn);
      auto hl = engine_->ViewHistogram(*vol, ComboConfig({Binning::kLinear, offset}), p, &rl);
      ASSERT_TRUE(hn.ok() && hl.ok());
      const auto& cl = hl.value().counts;
      const uint64_t total = std::accumulate(cl.begin(), cl.end(), uint64_t{0});
      EXPECT_EQ(total, rn.mi.samples << 24);
      EXPECT_EQ(rl.mi.samples, rn.mi.samples);
      EXPECT_GT(rl.mi.occupied_cells, rn.mi.occupied_cells);
      EXPECT_EQ(rl.samples_marched, rn.samples_marched);
    }
  }
  ViewResult centre, r2;
  const Pose axis{0.0, 0.0};
  auto hc = engine_->ViewHistogram(*vol, ComboConfig({Binning::kNearest, SampleOffset::kCentre}), axis, &centre);
  auto hr = engine_->ViewHistogram(*vol, ComboConfig({Binning::kNearest, SampleOffset::kR2}), axis, &r2);
  ASSERT_TRUE(hc.ok() && hr.ok());
  EXPECT_FALSE(SameCounts(hc.value(), hr.value())) << "R2 changed no count";
  const double marched_c = static_cast<double>(centre.samples_marched + centre.samples_skipped);
  const double marched_r = static_cast<double>(r2.samples_marched + r2.samples_skipped);
  EXPECT_NEAR(marched_r, marched_c, 64.0 * 64.0) << "R2 changed the rays' sample counts by more than one each";
}

TEST_P(Conformance, MillerMadowWithLinearIsRefused) {
  auto vol = Up(*engine_, SyntheticVolume(false), NanPolicy::kReject);
  ASSERT_TRUE(vol);
  ViewConfig c = ComboConfig({Binning::kLinear, SampleOffset::kR2});
  c.metric.estimator = Estimator::kMillerMadow;
  auto r = engine_->EvaluateViews(*vol, c, TestPoses());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("miller-madow"), std::string::npos) << r.status().ToString();
  EXPECT_NE(r.status().message().find("linear"), std::string::npos) << r.status().ToString();
  c.metric.estimator = Estimator::kAuto;
  auto ok = engine_->EvaluateViews(*vol, c, TestPoses());
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  for (const ViewResult& x : ok.value()) EXPECT_EQ(x.mi.mi_bits, x.mi.mi_plugin_bits);
}

}  // namespace
}  // namespace vopt::engine::conformance
