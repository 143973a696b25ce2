// SPEC §5: mutual information from integer counts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "vopt/engine/metric.h"

namespace vopt {
namespace {

using engine::ComputeMi;
using engine::Estimator;
using engine::JointHistogram;

JointHistogram Empty(int bx, int by) {
  JointHistogram h;
  h.value_bins = bx;
  h.colour_bins = by;
  h.counts.assign(static_cast<size_t>(bx) * by, 0);
  return h;
}

TEST(Mi, EmptyViewIsFlagged) {
  const auto r = ComputeMi(Empty(8, 8), Estimator::kMillerMadow);
  EXPECT_TRUE(r.empty);
  EXPECT_EQ(r.samples, 0u);
  EXPECT_EQ(r.mi_bits, 0.0);
  EXPECT_FALSE(std::isnan(r.h_x_bits));
}

TEST(Mi, SingleCellIsZeroNotNan) {
  auto h = Empty(4, 4);
  h.counts[5] = 1000;
  const auto r = ComputeMi(h, Estimator::kPlugin);
  EXPECT_FALSE(r.empty);
  EXPECT_EQ(r.mi_bits, 0.0);
  EXPECT_EQ(r.h_x_bits, 0.0);
  EXPECT_EQ(r.h_xy_bits, 0.0);
  EXPECT_EQ(r.occupied_cells, 1u);
}

TEST(Mi, HandComputedTwoByTwo) {
  // J = [[3, 1], [1, 3]], N = 8: p = 3/8 on the diagonal, Jx = Jy = 4.
  auto h = Empty(2, 2);
  h.counts = {3, 1, 1, 3};
  const auto r = ComputeMi(h, Estimator::kPlugin);
  const double want = 2 * (3.0 / 8) * std::log2(3.0 * 8 / 16) + 2 * (1.0 / 8) * std::log2(1.0 * 8 / 16);
  EXPECT_NEAR(r.mi_plugin_bits, want, 1e-15);
  EXPECT_NEAR(r.h_x_bits, 1.0, 1e-15);
  EXPECT_NEAR(r.h_y_bits, 1.0, 1e-15);
  EXPECT_NEAR(r.h_xy_bits, r.h_x_bits + r.h_y_bits - r.mi_plugin_bits, 1e-14);
  // Miller-Madow: (4 - 2 - 2 + 1) / (2 N ln 2).
  EXPECT_NEAR(r.mi_mm_bits, want - 1.0 / (16 * std::numbers::ln2), 1e-15);
}

TEST(Mi, FunctionalDependenceGivesHofY) {
  // Y = X mod 4 over 16 value bins with uneven counts: I = H(Y).
  auto h = Empty(16, 4);
  for (int x = 0; x < 16; ++x) h.counts[x * 4 + (x % 4)] = 10 + 7 * x;
  const auto r = ComputeMi(h, Estimator::kPlugin);
  EXPECT_NEAR(r.mi_plugin_bits, r.h_y_bits, 1e-12);
  EXPECT_GT(r.h_y_bits, 1.9);
}

TEST(Mi, IndependentSamplesCorrectedNearZero) {
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<int> dx(0, 63), dy(0, 31);
  auto h = Empty(64, 32);
  const int n = 200000;
  for (int i = 0; i < n; ++i) ++h.counts[dx(rng) * 32 + dy(rng)];
  const auto plug = ComputeMi(h, Estimator::kPlugin);
  const auto mm = ComputeMi(h, Estimator::kMillerMadow);
  // Plug-in bias ~ (64*32 - 64 - 32 + 1) / (2 N ln 2) = 0.0069 bits.
  EXPECT_GT(plug.mi_bits, 0.004);
  EXPECT_LT(mm.mi_bits, 0.001);
  EXPECT_GE(mm.mi_bits, 0.0);
}

TEST(Mi, ScaleInvarianceAtBillionCounts) {
  // Multiplying every count by 1e9 leaves every information quantity alone.
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> d(0, 50);
  auto h = Empty(32, 16), big = Empty(32, 16);
  for (size_t i = 0; i < h.counts.size(); ++i) {
    h.counts[i] = d(rng);
    big.counts[i] = h.counts[i] * 1000000000ull;
  }
  const auto a = ComputeMi(h, Estimator::kPlugin);
  const auto b = ComputeMi(big, Estimator::kPlugin);
  EXPECT_NEAR(a.mi_plugin_bits, b.mi_plugin_bits, 1e-13);
  EXPECT_NEAR(a.h_xy_bits, b.h_xy_bits, 1e-13);
  EXPECT_EQ(b.samples, a.samples * 1000000000ull);
}

TEST(Mi, CountsAbove32BitsDoNotOverflow) {
  auto h = Empty(2, 2);
  const uint64_t big = (1ull << 32) + 5;
  h.counts = {big, 0, 0, big};
  const auto r = ComputeMi(h, Estimator::kPlugin);
  EXPECT_EQ(r.samples, 2 * big);
  EXPECT_NEAR(r.mi_plugin_bits, 1.0, 1e-15);
}

TEST(Mi, SparseFormsAreBitIdenticalToDense) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> d(0, 9);
  auto h = Empty(64, 32);
  std::vector<uint32_t> cells;
  std::vector<engine::CellCount> pairs;
  for (size_t i = 0; i < h.counts.size(); ++i) {
    const int c = d(rng);
    if (c < 6) continue;  // sparse, like a real view
    h.counts[i] = static_cast<uint64_t>(c) * 1000 + i;
    cells.push_back(static_cast<uint32_t>(i));
    pairs.push_back({static_cast<uint32_t>(i), h.counts[i]});
  }
  const auto dense = ComputeMi(h, Estimator::kMillerMadow);
  const auto listed = engine::ComputeMi(h.counts.data(), 64, 32, Estimator::kMillerMadow, &cells);
  const auto paired = engine::ComputeMiFromCells(pairs, 64, 32, Estimator::kMillerMadow);
  for (const auto* r : {&listed, &paired}) {
    EXPECT_EQ(r->mi_bits, dense.mi_bits);
    EXPECT_EQ(r->mi_plugin_bits, dense.mi_plugin_bits);
    EXPECT_EQ(r->h_x_bits, dense.h_x_bits);
    EXPECT_EQ(r->h_y_bits, dense.h_y_bits);
    EXPECT_EQ(r->h_xy_bits, dense.h_xy_bits);
    EXPECT_EQ(r->occupied_cells, dense.occupied_cells);
  }
}

TEST(Mi, NeverNegative) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    auto h = Empty(8, 8);
    std::uniform_int_distribution<int> d(0, 3);
    for (auto& c : h.counts) c = d(rng);
    for (auto e : {Estimator::kPlugin, Estimator::kMillerMadow}) {
      const auto r = ComputeMi(h, e);
      EXPECT_GE(r.mi_bits, 0.0);
      EXPECT_TRUE(std::isfinite(r.mi_bits));
    }
  }
}

}  // namespace
}  // namespace vopt
