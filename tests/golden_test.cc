// Golden cases on the real volumes: expected numbers come from
// tests/golden/reference.py, an independent double-precision implementation
// of docs/spec.md (numpy, no shared code), committed as tests/golden/expected.json.
// The engine is float, so a handful of samples may land in a neighbouring bin
// or flip visibility at a threshold: tolerances below are set by that.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

namespace vopt {
namespace {

using namespace engine;

nlohmann::json ReadGolden() {
  std::ifstream in(VOPT_GOLDEN_JSON);
  EXPECT_TRUE(in) << "cannot open " << VOPT_GOLDEN_JSON;
  return in ? nlohmann::json::parse(in) : nlohmann::json::object();
}

// A case's "binning" / "sample_offset" (docs/spec.md §3-4) onto the metric
// options; a case without them is the defaults' (NEAREST, CENTRE).
::testing::AssertionResult ApplyOptions(const nlohmann::json& g, MetricOptions* m) {
  const std::string binning = g.value("binning", "nearest");
  const std::string offset = g.value("sample_offset", "centre");
  if (binning == "nearest") {
    m->binning = Binning::kNearest;
  } else if (binning == "linear") {
    m->binning = Binning::kLinear;
  } else {
    return ::testing::AssertionFailure() << "unknown binning " << binning;
  }
  if (offset == "centre") {
    m->sample_offset = SampleOffset::kCentre;
  } else if (offset == "r2") {
    m->sample_offset = SampleOffset::kR2;
  } else {
    return ::testing::AssertionFailure() << "unknown sample_offset " << offset;
  }
  m->estimator = Estimator::kAuto;
  return ::testing::AssertionSuccess();
}

struct Volumes {
  Engine* engine;
  std::map<std::string, std::shared_ptr<const ResidentVolume>> loaded;
  const ResidentVolume* Get(const std::string& name) {
    if (!loaded.count(name)) {
      auto vol = ReadVolume(vopt::testing::DataPath(name));
      EXPECT_TRUE(vol.ok()) << vol.status().ToString();
      if (!vol.ok()) return nullptr;
      loaded[name] = engine->Upload(*vol, NanPolicy::kReject).value();
    }
    return loaded[name].get();
  }
};

ViewConfig GoldenConfig(const nlohmann::json& golden) {
  auto tf_spec = ReadTransferFunction(vopt::testing::DataPath(golden["tf"].get<std::string>()));
  EXPECT_TRUE(tf_spec.ok()) << tf_spec.status().ToString();
  ViewConfig c;
  c.camera.width = golden["width"];
  c.camera.height = golden["height"];
  c.tf = BuildTransferFunction(*tf_spec).value();
  return c;
}

TEST(Golden, RealVolumesMatchTheIndependentReference) {
  const auto golden = ReadGolden();
  ASSERT_TRUE(golden.contains("cases"));
  // The cases without option keys are the paper's estimator (nearest bins,
  // centred samples), as the reference computes them.
  ViewConfig c = GoldenConfig(golden);
  c.metric.binning = Binning::kNearest;
  c.metric.sample_offset = SampleOffset::kCentre;
  auto engine = CreateEngine(EngineKind::kCpu).value();
  Volumes volumes{engine.get(), {}};
  int checked = 0;
  for (const auto& g : golden["cases"]) {
    if (g.contains("binning") || g.contains("sample_offset")) continue;  // the option cases: below
    const std::string name = g["volume"];
    const ResidentVolume* vol = volumes.Get(name);
    ASSERT_NE(vol, nullptr);
    const Pose p{g["theta"], g["phi"]};
    const auto r = engine->EvaluateViews(*vol, c, std::span(&p, 1)).value()[0];
    const double n_want = g["samples"];
    SCOPED_TRACE(name + " theta " + std::to_string(p.theta) + " phi " + std::to_string(p.phi));
    EXPECT_NEAR(static_cast<double>(r.mi.samples), n_want, 0.002 * n_want);
    EXPECT_NEAR(r.mi.mi_plugin_bits, g["mi_plugin_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.mi_bits, g["mi_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.h_x_bits, g["h_x_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.h_y_bits, g["h_y_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.h_xy_bits, g["h_xy_bits"].get<double>(), 0.005);
    std::printf("%-14s theta %6.3f phi %6.3f: mi %.6f vs %.6f, N %llu vs %.0f\n", name.c_str(), p.theta, p.phi,
                r.mi.mi_bits, g["mi_bits"].get<double>(), static_cast<unsigned long long>(r.mi.samples), n_want);
    ++checked;
  }
  EXPECT_EQ(checked, 12);
}

// The options of docs/spec.md §3 (sample_offset CENTRE | R2) and §4 (binning
// NEAREST | LINEAR), every combination, on two volumes at an exact axis view
// and an off-axis one, estimator AUTO (§5: Miller-Madow under NEAREST, the
// plug-in under LINEAR). Samples must match exactly (they do on every case
// above). Tolerances in bits: the float engine against the double reference
// differs by float rounding of the sample positions (~1e-5 voxel at t ~ 200),
// which reference.py reproduces when it perturbs its positions by that much:
// under NEAREST a sample moved across a bin edge moves one whole count, and
// the MI then spreads by up to 4e-4 bits on these cases (the cases above
// differ by up to 1.5e-3); under LINEAR the same move shifts a weight by
// 1/64 and the MI spreads by up to 8e-5 bits (the entropies 7e-5, Kxy 0.1 %).
// So 1e-4 for LINEAR's MI, 2e-3 for NEAREST's; 1 % on occupied_cells
// (LINEAR cells whose weight product is 0 must stay empty). Measured at
// 478fd1b: LINEAR within 5.8e-5 bits, NEAREST within 5.0e-4, N exact.
TEST(Golden, BinningAndSampleOffsetMatchTheIndependentReference) {
  const auto golden = ReadGolden();
  ASSERT_TRUE(golden.contains("cases"));
  const ViewConfig base = GoldenConfig(golden);
  auto engine = CreateEngine(EngineKind::kCpu).value();
  Volumes volumes{engine.get(), {}};
  int checked = 0;
  double worst_linear = 0.0, worst_nearest = 0.0;
  for (const auto& g : golden["cases"]) {
    if (!g.contains("binning") && !g.contains("sample_offset")) continue;
    ViewConfig c = base;
    ASSERT_TRUE(ApplyOptions(g, &c.metric));
    const bool linear = c.metric.binning == Binning::kLinear;
    const std::string name = g["volume"];
    const ResidentVolume* vol = volumes.Get(name);
    ASSERT_NE(vol, nullptr);
    const Pose p{g["theta"], g["phi"]};
    const std::string label = name + " theta " + std::to_string(p.theta) + " phi " + std::to_string(p.phi) +
                              " " + g["binning"].get<std::string>() + " " +
                              g["sample_offset"].get<std::string>();
    SCOPED_TRACE(label);
    EXPECT_STREQ(ToString(EffectiveEstimator(c.metric)), g["estimator"].get<std::string>().c_str());
    ++checked;
    auto rs = engine->EvaluateViews(*vol, c, std::span(&p, 1));
    ASSERT_TRUE(rs.ok()) << rs.status().ToString();
    const auto& r = (*rs)[0];
    const double mi_tol = linear ? 1e-4 : 2e-3;
    const double h_tol = linear ? 2e-4 : 5e-3;
    EXPECT_EQ(r.mi.samples, g["samples"].get<uint64_t>());
    EXPECT_NEAR(r.mi.mi_bits, g["mi_bits"].get<double>(), mi_tol);
    EXPECT_NEAR(r.mi.mi_plugin_bits, g["mi_plugin_bits"].get<double>(), mi_tol);
    EXPECT_NEAR(r.mi.h_x_bits, g["h_x_bits"].get<double>(), h_tol);
    EXPECT_NEAR(r.mi.h_y_bits, g["h_y_bits"].get<double>(), h_tol);
    EXPECT_NEAR(r.mi.h_xy_bits, g["h_xy_bits"].get<double>(), h_tol);
    const double k_want = g["occupied_cells"];
    EXPECT_NEAR(static_cast<double>(r.mi.occupied_cells), k_want, 0.01 * k_want);
    const double d = std::max(std::abs(r.mi.mi_bits - g["mi_bits"].get<double>()),
                              std::abs(r.mi.mi_plugin_bits - g["mi_plugin_bits"].get<double>()));
    (linear ? worst_linear : worst_nearest) = std::max(linear ? worst_linear : worst_nearest, d);
    std::printf("%-52s mi %.6f vs %.6f (|d| %.1e), plug-in %.6f vs %.6f, N %llu vs %llu, Kxy %llu vs %.0f\n",
                label.c_str(), r.mi.mi_bits, g["mi_bits"].get<double>(), d, r.mi.mi_plugin_bits,
                g["mi_plugin_bits"].get<double>(), static_cast<unsigned long long>(r.mi.samples),
                static_cast<unsigned long long>(g["samples"].get<uint64_t>()),
                static_cast<unsigned long long>(r.mi.occupied_cells), k_want);
  }
  std::printf("largest |difference|: linear %.2e bits, nearest %.2e bits\n", worst_linear, worst_nearest);
  EXPECT_EQ(checked, 16);
}

// docs/spec.md §5 "Other metrics" against expected.json's "metric_cases":
// every volume at an axis and an off-axis pose under the engine defaults
// (binning LINEAR, sample_offset R2, distance 4, named in each case). Any
// metric but data_colour_mi makes the engine fill all five fields, and its
// score (mi_bits) is then that metric's field; under data_colour_mi they are
// 0 and mi_bits is the MI.
//
// Tolerances, from measurement (CPU engine against reference.py, float
// against double, on these 6 cases):
// - Pixel entropies (colour, lightness, depth): every one of the 6 x 48^2
//   pixels lands in the reference's bins; the entropies agree to 3e-15 (the
//   summation). A pixel at a bin edge may still move to a neighbouring bin
//   under float rounding: reference.py with its rays jittered by 1e-6
//   (relative) moves one pixel and an entropy by up to 1.1e-3 (the worst
//   single move of 48^2 pixels is (log2 48^2 + log2 e) / 48^2 = 5.5e-3).
//   2e-3 admits about one such pixel per case and still fails the nearest
//   wrong readings tried there: Rec. 601 lightness weights (up to 2e-2 off),
//   255 depth bins (8.7e-3), t_half half a step early (6.2e-3).
// - vmi: measured up to 2.5e-4 bits. A visible sample at a NEAREST value
//   bin edge moves its whole contribution to S[x] and its count to M[x]: on
//   ironprot at (0, 0) the 2.5e-4 is one sample (w = 0.11, v Bx = 443.99998
//   in double, 2e-5 below the edge, under one float ulp of v Bx) in bin 444
//   instead of 443, which alone gives the engine's value to 6 digits.
//   reference.py with its sample positions rounded to float moves vmi by up
//   to 1.2e-4, with its rays jittered by 1e-7 (relative) by up to 6.5e-4.
//   1e-3 is 4x the measured difference, above that spread, and still fails
//   floor(w 65536) without the + 0.5 (1.6e-3 and 2.0e-3 off on hydrogen).
// - dds: measured 1.7e-6 (H(X) under LINEAR, whose tolerance is 2e-4 above);
//   the pixel entropies' 2e-3 over log2 257 or log2 256, and H(X)'s over
//   log2 512, each a third: 1e-4. Its combination of the engine's own fields
//   is checked to 1e-12.
TEST(Golden, OtherMetricsMatchTheFloat64Reference) {
  const auto golden = ReadGolden();
  ASSERT_TRUE(golden.contains("metric_cases")) << "expected.json has no metric_cases";
  const ViewConfig base = GoldenConfig(golden);
  auto engine = CreateEngine(EngineKind::kCpu).value();
  Volumes volumes{engine.get(), {}};
  struct Field {
    const char* key;
    double MiResult::*member;
    double tol;
    double worst = 0.0;
  };
  Field fields[] = {{"viewpoint_entropy_bits", &MiResult::viewpoint_entropy_bits, 2e-3},
                    {"lightness_entropy_bits", &MiResult::lightness_entropy_bits, 2e-3},
                    {"depth_entropy_bits", &MiResult::depth_entropy_bits, 2e-3},
                    {"vmi_bits", &MiResult::vmi_bits, 1e-3},
                    {"dds", &MiResult::dds, 1e-4}};
  int checked = 0;
  for (const auto& g : golden["metric_cases"]) {
    ViewConfig c = base;
    ASSERT_TRUE(ApplyOptions(g, &c.metric));
    c.camera.distance = g["distance"];
    const std::string name = g["volume"];
    const ResidentVolume* vol = volumes.Get(name);
    ASSERT_NE(vol, nullptr);
    const Pose p{g["theta"], g["phi"]};
    const std::string label = name + " theta " + std::to_string(p.theta) + " phi " + std::to_string(p.phi);
    SCOPED_TRACE(label);
    auto evaluate = [&](ViewMetric m) {
      ViewConfig cm = c;
      cm.metric.view_metric = m;
      auto rs = engine->EvaluateViews(*vol, cm, std::span(&p, 1));
      EXPECT_TRUE(rs.ok()) << rs.status().ToString();
      return rs.ok() ? (*rs)[0].mi : MiResult{};
    };
    const MiResult r = evaluate(ViewMetric::kViewpointEntropy);
    ++checked;
    EXPECT_EQ(r.samples, g["samples"].get<uint64_t>());
    EXPECT_NEAR(r.mi_plugin_bits, g["mi_plugin_bits"].get<double>(), 1e-4);  // the data-colour MI, kept
    EXPECT_NEAR(r.h_x_bits, g["h_x_bits"].get<double>(), 2e-4);
    std::printf("%-36s", label.c_str());
    for (Field& f : fields) {
      const double want = g[f.key].get<double>(), got = r.*f.member;
      EXPECT_NEAR(got, want, f.tol) << f.key;
      f.worst = std::max(f.worst, std::abs(got - want));
      std::printf(" %s %.6f vs %.6f (|d| %.1e)", f.key, got, want, std::abs(got - want));
    }
    std::printf("\n");
    EXPECT_NEAR(r.dds,
                (r.depth_entropy_bits / std::log2(257.0) + r.h_x_bits / std::log2(c.metric.value_bins) +
                 r.lightness_entropy_bits / std::log2(256.0)) / 3,
                1e-12);
    // The score is the metric's own field (data_entropy: §5's H(X)).
    EXPECT_EQ(r.mi_bits, r.viewpoint_entropy_bits);
    const std::pair<ViewMetric, double MiResult::*> scores[] = {
        {ViewMetric::kDepthEntropy, &MiResult::depth_entropy_bits},
        {ViewMetric::kDataEntropy, &MiResult::h_x_bits},
        {ViewMetric::kDds, &MiResult::dds},
        {ViewMetric::kVmi, &MiResult::vmi_bits}};
    for (const auto& [metric, member] : scores) {
      const MiResult s = evaluate(metric);
      EXPECT_EQ(s.mi_bits, s.*member) << ToString(metric);
      EXPECT_EQ(s.*member, r.*member) << ToString(metric) << ": the metric changes the score, not the counts";
    }
    // data_colour_mi counts none of it: the five fields are 0, the score the MI.
    const MiResult d = evaluate(ViewMetric::kDataColourMi);
    for (const Field& f : fields) EXPECT_EQ(d.*f.member, 0.0) << f.key;
    EXPECT_EQ(d.mi_bits, r.mi_plugin_bits);
    EXPECT_NEAR(d.mi_bits, g["mi_bits"].get<double>(), 1e-4);
  }
  std::printf("largest |difference|:");
  for (const Field& f : fields) std::printf(" %s %.2e", f.key, f.worst);
  std::printf("\n");
  EXPECT_EQ(checked, 6);
}

// Plug-in MI and entropies of a joint histogram, in bits, written out plainly
// (docs/spec.md §5) for the hand cases below.
struct HandMi {
  double mi, h_x, h_y, h_xy;
  uint64_t n, kxy, kx, ky;
};
HandMi PlainMi(const std::vector<std::vector<double>>& j) {
  HandMi r{};
  std::vector<double> jx(j.size(), 0.0), jy(j[0].size(), 0.0);
  double n = 0.0;
  for (size_t x = 0; x < j.size(); ++x) {
    for (size_t y = 0; y < j[x].size(); ++y) {
      jx[x] += j[x][y];
      jy[y] += j[x][y];
      n += j[x][y];
      if (j[x][y] > 0) ++r.kxy;
    }
  }
  for (size_t x = 0; x < j.size(); ++x) {
    for (size_t y = 0; y < j[x].size(); ++y) {
      if (j[x][y] > 0) {
        r.mi += j[x][y] / n * std::log2(j[x][y] * n / (jx[x] * jy[y]));
        r.h_xy -= j[x][y] / n * std::log2(j[x][y] / n);
      }
    }
  }
  for (double c : jx) {
    if (c > 0) {
      ++r.kx;
      r.h_x -= c / n * std::log2(c / n);
    }
  }
  for (double c : jy) {
    if (c > 0) {
      ++r.ky;
      r.h_y -= c / n * std::log2(c / n);
    }
  }
  r.n = static_cast<uint64_t>(n);
  return r;
}

// A hand-traced view, checked three ways: by hand here, by reference.py
// (expected.json's "hand_cases") and by the engine.
//
// The volume: 3 x 3 x 5 nodes, spacing 1, node (i,j,k) = k, so lo = 0, hi =
// 4 and v = z / 4 anywhere. The view: pose (0, 0), a 1 x 1 image, so the one
// ray is fwd = (0,0,-1) from the eye on +z through x = y = 1 (nodes (1,1,k):
// the x and y weights are 0). It meets the box on [t0, t0 + 4], t0 = eye_z -
// 4; step_factor 1 (Delta = 1, e = 1: alpha = min(1, rho a) exactly), CENTRE
// offset: 4 samples at z = 3.5, 2.5, 1.5, 0.5, so v = 7/8, 5/8, 3/8, 1/8.
// TF: T = 2, rgba(0) = (0,0,0,0.5), rgba(1) = (1,0,0,0.5): every sample is
// visible with r = v, g = b = 0 and alpha = 0.5. COMPOSITE colour after
// each sample, C += (1 - A) 0.5 v, A += (1 - A) 0.5:
//   C = 7/16 = 0.4375, + 1/2 1/2 5/8 = 0.59375, + 1/4 1/2 3/8 = 0.640625,
//   + 1/8 1/2 1/8 = 0.6484375.
// Bx = 2 value bins, L = 2 colour levels: By = 8 colour bins, y = (q_r 2 + q_g) 2 + q_b.
TEST(Golden, HandTracedTinyVolume) {
  const auto golden = ReadGolden();
  ASSERT_TRUE(golden.contains("hand_cases")) << "expected.json has no hand_cases";
  const double v[4] = {0.875, 0.625, 0.375, 0.125};
  const double comp[4] = {0.4375, 0.59375, 0.640625, 0.6484375};
  std::map<std::string, std::vector<std::vector<double>>> by_hand;
  // NEAREST: x = min(1, floor(2 v)) = 1, 1, 0, 0; q_r = min(1, floor(2 C)) =
  // 0, 1, 1, 1 (colour bin 0 or 4); one count each:
  // J[1][0] = 1 (sample 1), J[1][4] = 1 (2), J[0][4] = 2 (3, 4).
  {
    std::vector<std::vector<double>> j(2, std::vector<double>(8, 0.0));
    for (int s = 0; s < 4; ++s) {
      const int x = std::min(1, static_cast<int>(std::floor(2 * v[s])));
      const int q = std::min(1, static_cast<int>(std::floor(2 * comp[s])));
      j[x][q * 4] += 1;
    }
    EXPECT_EQ(j[1][0], 1);
    EXPECT_EQ(j[1][4], 1);
    EXPECT_EQ(j[0][4], 2);
    by_hand["nearest"] = j;
  }
  // LINEAR: value f = 2 v - 0.5 clamped to [0, 1] = 1, 0.75, 0.25, 0 (x0 = 0
  // always), upper weight a_x = floor(64 f + 0.5) = 64, 48, 16, 0; red f = 2 C
  // - 0.5 = 0.375, 0.6875, 0.78125, 0.796875, a_r = 24, 44, 50, 51 (each 64 f
  // an integer, far from a rounding edge); green and blue f = -0.5 -> 0, a =
  // 0: the lower bin has all 64 and the upper bins nothing (no cell). Each
  // sample adds (64 - a_x or a_x)(64 - a_r or a_r) 64 64 to cells x in {0, 1},
  // colour bin 0 (r lower) or 4 (r upper). In units of 64 64:
  //   J[0][0] = 0 40 + 16 20 + 48 14 + 64 13 = 1824
  //   J[0][4] = 0 24 + 16 44 + 48 50 + 64 51 = 6368
  //   J[1][0] = 64 40 + 48 20 + 16 14 + 0 13 = 3744
  //   J[1][4] = 64 24 + 48 44 + 16 50 + 0 51 = 4448
  // (sample 1 adds nothing to x = 0, sample 4 nothing to x = 1: Kxy = 4).
  {
    const double ax[4] = {64, 48, 16, 0}, ar[4] = {24, 44, 50, 51};
    std::vector<std::vector<double>> j(2, std::vector<double>(8, 0.0));
    for (int s = 0; s < 4; ++s) {
      for (int dx = 0; dx < 2; ++dx) {
        for (int dr = 0; dr < 2; ++dr) {
          j[dx][dr * 4] += (dx ? ax[s] : 64 - ax[s]) * (dr ? ar[s] : 64 - ar[s]) * 64 * 64;
        }
      }
    }
    EXPECT_EQ(j[0][0], 1824.0 * 4096);
    EXPECT_EQ(j[0][4], 6368.0 * 4096);
    EXPECT_EQ(j[1][0], 3744.0 * 4096);
    EXPECT_EQ(j[1][4], 4448.0 * 4096);
    by_hand["linear"] = j;
  }

  auto engine = CreateEngine(EngineKind::kCpu).value();
  int checked = 0;
  for (const auto& g : golden["hand_cases"]) {
    const std::string binning = g["binning"];
    SCOPED_TRACE(g["name"].get<std::string>());
    ASSERT_TRUE(by_hand.count(binning));
    const HandMi want = PlainMi(by_hand[binning]);
    const bool linear = binning == "linear";
    const uint64_t samples = linear ? want.n >> 24 : want.n;
    ASSERT_EQ(samples, 4u);
    // Nearest: Kxy - Kx - Ky + 1 = 3 - 2 - 2 + 1 = 0, so Miller-Madow = plug-in.
    // Linear: AUTO is the plug-in.
    const double mm = want.mi - (static_cast<double>(want.kxy) - want.kx - want.ky + 1) /
                                    (2.0 * static_cast<double>(want.n) * std::log(2.0));
    const double mi_auto = linear ? want.mi : mm;
    std::printf("%s by hand: mi %.12f plug-in %.12f H(X) %.6f H(Y) %.6f H(X,Y) %.6f, N %llu, Kxy %llu\n",
                g["name"].get<std::string>().c_str(), mi_auto, want.mi, want.h_x, want.h_y, want.h_xy,
                static_cast<unsigned long long>(samples), static_cast<unsigned long long>(want.kxy));

    // The independent reference, by hand.
    EXPECT_NEAR(g["mi_plugin_bits"].get<double>(), want.mi, 1e-12);
    EXPECT_NEAR(g["mi_bits"].get<double>(), mi_auto, 1e-12);
    EXPECT_NEAR(g["h_x_bits"].get<double>(), want.h_x, 1e-12);
    EXPECT_NEAR(g["h_y_bits"].get<double>(), want.h_y, 1e-12);
    EXPECT_NEAR(g["h_xy_bits"].get<double>(), want.h_xy, 1e-12);
    EXPECT_EQ(g["samples"].get<uint64_t>(), samples);
    EXPECT_EQ(g["occupied_cells"].get<uint64_t>(), want.kxy);

    // The engine, on the case as expected.json describes it.
    Volume vol;
    vol.nx = g["size"][0];
    vol.ny = g["size"][1];
    vol.nz = g["size"][2];
    vol.sx = g["spacing"][0].get<float>();
    vol.sy = g["spacing"][1].get<float>();
    vol.sz = g["spacing"][2].get<float>();
    for (const auto& x : g["data"]) vol.data.push_back(x.get<float>());
    ASSERT_EQ(vol.data.size(), vol.voxel_count());
    TransferFunctionSpec tf;
    tf.table_size = g["tf"]["table_size"];
    tf.density = g["tf"]["density"];
    for (const auto& pt : g["tf"]["points"]) {
      TfControlPoint cp;
      cp.x = pt["x"];
      for (int ch = 0; ch < 4; ++ch) cp.rgba[ch] = pt["rgba"][ch];
      tf.points.push_back(cp);
    }
    ViewConfig c;
    c.camera.width = g["width"];
    c.camera.height = g["height"];
    c.metric.step_factor = g["step_factor"];
    c.metric.value_bins = g["value_bins"];
    c.metric.colour_levels = g["colour_levels"];
    ASSERT_TRUE(ApplyOptions(g, &c.metric));
    c.tf = BuildTransferFunction(tf).value();
    auto resident = engine->Upload(vol, NanPolicy::kReject);
    ASSERT_TRUE(resident.ok()) << resident.status().ToString();
    const Pose p{g["theta"], g["phi"]};
    ViewResult r;
    auto hist = engine->ViewHistogram(**resident, c, p, &r);
    ASSERT_TRUE(hist.ok()) << hist.status().ToString();
    ++checked;
    // Every weight is far from a rounding edge: the float engine's histogram
    // is the hand one, count for count.
    ASSERT_EQ(hist->value_bins, 2);
    ASSERT_EQ(hist->colour_bins, 8);
    for (int x = 0; x < 2; ++x) {
      for (int y = 0; y < 8; ++y) {
        EXPECT_EQ(static_cast<double>(hist->counts[x * 8 + y]), by_hand[binning][x][y])
            << "cell (" << x << ", " << y << ")";
      }
    }
    EXPECT_EQ(r.mi.samples, samples);
    EXPECT_EQ(r.mi.occupied_cells, want.kxy);
    EXPECT_NEAR(r.mi.mi_plugin_bits, want.mi, 1e-9);
    EXPECT_NEAR(r.mi.mi_bits, mi_auto, 1e-9);
    EXPECT_NEAR(r.mi.h_x_bits, want.h_x, 1e-9);
    EXPECT_NEAR(r.mi.h_y_bits, want.h_y, 1e-9);
    EXPECT_NEAR(r.mi.h_xy_bits, want.h_xy, 1e-9);
    std::printf("%s engine:  mi %.12f plug-in %.12f, N %llu, Kxy %llu\n", g["name"].get<std::string>().c_str(),
                r.mi.mi_bits, r.mi.mi_plugin_bits, static_cast<unsigned long long>(r.mi.samples),
                static_cast<unsigned long long>(r.mi.occupied_cells));
  }
  EXPECT_EQ(checked, 2);
}

}  // namespace
}  // namespace vopt
