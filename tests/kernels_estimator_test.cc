// Hand-computed cases for docs/spec.md's estimator options in engine/kernels:
// the R2 sample offset (§3) and LINEAR binning with its sinks (§4).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <vector>

#include "kernels/march.h"

namespace vopt {
namespace {

// The spec's R2 offset in 64-bit arithmetic, independently of the kernel.
float R2ByHand(int i, int j) {
  const uint64_t h = (uint64_t{1} << 31) + uint64_t(i) * 3242174889ull + uint64_t(j) * 2447445414ull;
  return static_cast<float>(std::ldexp(static_cast<double>(h % (uint64_t{1} << 32)), -32));
}

TEST(SampleOffset, CentreAndR2ByHand) {
  EXPECT_EQ(kernels::SampleOffset(false, 7, 9), 0.5f);
  EXPECT_EQ(kernels::SampleOffset(true, 0, 0), 0.5f);  // h = 2^31
  // (1, 0): 2^31 + 3242174889 - 2^32 = 1094691241.
  EXPECT_EQ(kernels::SampleOffset(true, 1, 0), static_cast<float>(1094691241.0 / 4294967296.0));
  // (0, 1): 2^31 + 2447445414 - 2^32 = 299961766.
  EXPECT_EQ(kernels::SampleOffset(true, 0, 1), static_cast<float>(299961766.0 / 4294967296.0));
  double sum = 0.0;
  for (int j = 0; j < 64; ++j) {
    for (int i = 0; i < 64; ++i) {
      const float u = kernels::SampleOffset(true, i, j);
      ASSERT_EQ(u, R2ByHand(i, j)) << i << "," << j;
      ASSERT_GE(u, 0.0f);
      ASSERT_LE(u, 1.0f);
      sum += u;
    }
  }
  EXPECT_NEAR(sum / 4096.0, 0.5, 0.01);  // low discrepancy: the mean is close to 1/2
  // The largest h rounds to u = 1 exactly (2^32 - 1 is not a float).
  EXPECT_EQ(static_cast<float>(4294967295.0) * 2.3283064365386963e-10f, 1.0f);
}

TEST(SampleOffset, CountAndPositionsFollowTheOffset) {
  // [0, 1), step 0.4: u = 0 gives 0, 0.4, 0.8 (3 samples); u = 1 gives 0.4, 0.8.
  EXPECT_EQ(kernels::SampleCount(0.0f, 1.0f, 0.4f, 0.0f), 3);
  EXPECT_EQ(kernels::SampleCount(0.0f, 1.0f, 0.4f, 1.0f), 2);
  EXPECT_EQ(kernels::SampleCount(0.0f, 1.0f, 0.4f, 0.5f), kernels::SampleCount(0.0f, 1.0f, 0.4f));
  kernels::MarchParams p{};
  p.step = 0.5f;
  p.inv_spacing = {1, 1, 1};
  kernels::Ray ray{{0, 0, 0}, {1, 0, 0}};
  ray.offset = 0.25f;
  EXPECT_EQ(kernels::SampleIndex(p, ray, 2.0f, 3).x, 2.0f + 3.25f * 0.5f);
}

TEST(LinearBinning, BinsAndWeightsByHand) {
  int lo;
  uint32_t up;
  kernels::LinearBin(0.5f, 4, &lo, &up);  // f = 1.5: bins 1 and 2, half each
  EXPECT_EQ(lo, 1);
  EXPECT_EQ(up, 32u);
  kernels::LinearBin(0.0f, 4, &lo, &up);  // f = -0.5 clamps to 0: all in bin 0
  EXPECT_EQ(lo, 0);
  EXPECT_EQ(up, 0u);
  kernels::LinearBin(1.0f, 4, &lo, &up);  // f = 3.5 clamps to 3: x0 = 2, w = 1, all in bin 3
  EXPECT_EQ(lo, 2);
  EXPECT_EQ(up, 64u);
  kernels::LinearBin(0.3f, 8, &lo, &up);  // f = 1.9: x0 = 1, a = floor(57.6 + 0.5) = 58
  EXPECT_EQ(lo, 1);
  EXPECT_EQ(up, 58u);
  kernels::LinearBin(0.1f, 512, &lo, &up);  // f = 50.7: x0 = 50, a = floor(44.8 + 0.5) = 45
  EXPECT_EQ(lo, 50);
  EXPECT_EQ(up, 45u);
}

TEST(LinearBinning, CornersCarryTwoToThe24AndSkipZeroWeights) {
  const kernels::LinearBins l = kernels::MakeLinearBins(0.3f, 0.5f, 0.0f, 2.0f, 8, 4);
  // value 0.3 of 8: bins 1/2 (6/64, 58/64); r 0.5 of 4: f = 1.5, bins 1/2 half each;
  // g 0: bin 0 only; b clamped to 1: f = 3.5 -> x0 = 2, all in bin 3.
  EXPECT_EQ(l.x0, 1);
  EXPECT_EQ(l.r0, 1);
  EXPECT_EQ(l.g0, 0);
  EXPECT_EQ(l.b0, 2);
  uint64_t total = 0;
  std::map<uint32_t, uint32_t> cells;
  kernels::ForEachCorner(l, [&](int c, uint32_t w) {
    total += w;
    cells[kernels::CornerCell(l, c, 64)] = w;
  });
  EXPECT_EQ(total, uint64_t{1} << 24);
  ASSERT_EQ(cells.size(), 4u);  // 2 value x 2 red x 1 green x 1 blue
  // (x = 1, r = 1, g = 0, b = 3): weight 6 * 32 * 64 * 64.
  EXPECT_EQ(cells[1 * 64 + (1 * 4 + 0) * 4 + 3], 6u * 32u * 64u * 64u);
  EXPECT_EQ(cells[2 * 64 + (2 * 4 + 0) * 4 + 3], 58u * 32u * 64u * 64u);
}

struct MapTarget {
  std::map<uint32_t, uint64_t>* counts;
  void Add(uint32_t cell, uint64_t n) { (*counts)[cell] += n; }
};
struct MapTarget32 {
  std::map<uint32_t, uint64_t>* counts;
  void Add(uint32_t cell, uint32_t n) { (*counts)[cell] += n; }
};

// The run-merging sink adds what one Add per weighted cell adds, whatever
// the runs, with 64-bit or 32-bit (255 samples a run) accumulators.
TEST(LinearBinning, RunSinkEqualsOneAddPerCell) {
  std::vector<kernels::LinearBins> samples;
  for (int k = 0; k < 1000; ++k) {  // long runs of one corner, then changes
    const float v = k < 600 ? 0.4f + 0.0001f * static_cast<float>(k % 7) : 0.001f * static_cast<float>(k % 900);
    samples.push_back(kernels::MakeLinearBins(v, 0.2f, 0.7f, k < 300 ? 0.1f : 0.9f, 16, 4));
  }
  std::map<uint32_t, uint64_t> direct, merged64, merged32;
  kernels::RunLengthSink<MapTarget, uint64_t> d{{&direct}, 64};
  kernels::LinearRunSink<MapTarget, uint64_t> m64{{&merged64}, 64};
  kernels::LinearRunSink<MapTarget32, uint32_t> m32{{&merged32}, 64};
  for (const auto& s : samples) {
    d.CountLinear(s);
    m64.CountLinear(s);
    m32.CountLinear(s);
  }
  d.Flush();
  m64.Flush();
  m32.Flush();
  EXPECT_EQ(direct, merged64);
  EXPECT_EQ(direct, merged32);
  uint64_t total = 0;
  for (const auto& [cell, n] : direct) total += n;
  EXPECT_EQ(total, uint64_t{1000} << 24);
}

// A march under LINEAR hands the sink one LinearBins per counted sample,
// the same samples NEAREST counts, binned from the same colour.
TEST(LinearBinning, MarchCountsTheSameSamples) {
  std::vector<float> d(3 * 3 * 5, 1.0f);
  std::vector<kernels::Rgba> tf = {{0.9f, 0.3f, 0, 0.5f}, {0.9f, 0.3f, 0, 0.5f}};
  kernels::MarchParams p{};
  p.nx = 3;
  p.ny = 3;
  p.nz = 5;
  p.spacing = p.inv_spacing = {1, 1, 1};
  p.box_hi = {2, 2, 4};
  p.step = 0.5f;
  p.range = kernels::MakeValueScale(0.0, 2.0);
  p.tf = tf.data();
  p.tf_size = 2;
  p.density = 1.0f;
  p.exponent = 0.5f;
  p.exponent_form = kernels::ExponentForm::kHalf;
  p.value_bins = p.colour_levels = 4;
  p.ert = 2.0f;
  kernels::TrilinearSampler s{{d.data(), 3, 3, 5}};
  const kernels::Ray ray{{1, 1, 10}, {0, 0, -1}};
  struct Sink {
    int nearest = 0;
    std::vector<kernels::LinearBins> linear;
    void Count(int, int) { ++nearest; }
    void CountLinear(const kernels::LinearBins& l) { linear.push_back(l); }
  } near_sink, lin_sink;
  kernels::MarchRay(p, s, ray, near_sink);
  p.linear_bins = true;
  kernels::MarchRay(p, s, ray, lin_sink);
  EXPECT_EQ(near_sink.nearest, 8);
  ASSERT_EQ(lin_sink.linear.size(), 8u);
  EXPECT_EQ(lin_sink.nearest, 0);
  // v = 0.5 over 4 bins: f = 1.5, bins 1 and 2 with 32 each, at every sample.
  for (const auto& l : lin_sink.linear) {
    EXPECT_EQ(l.x0, 1);
    EXPECT_EQ(l.ax, 32u);
  }
}

}  // namespace
}  // namespace vopt
