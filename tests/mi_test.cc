// docs/spec.md §5: mutual information from integer counts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "kernels/mi.h"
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

TEST(Mi, CellListIsBitIdenticalToDense) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> d(0, 9);
  auto h = Empty(64, 32);
  std::vector<uint32_t> cells;
  for (size_t i = 0; i < h.counts.size(); ++i) {
    const int c = d(rng);
    if (c < 6) continue;  // sparse, like a real view
    h.counts[i] = static_cast<uint64_t>(c) * 1000 + i;
    cells.push_back(static_cast<uint32_t>(i));
  }
  const auto dense = ComputeMi(h, Estimator::kMillerMadow);
  const auto listed = engine::ComputeMi(h.counts.data(), 64, 32, Estimator::kMillerMadow, &cells);
  EXPECT_EQ(listed.mi_bits, dense.mi_bits);
  EXPECT_EQ(listed.mi_plugin_bits, dense.mi_plugin_bits);
  EXPECT_EQ(listed.h_x_bits, dense.h_x_bits);
  EXPECT_EQ(listed.h_y_bits, dense.h_y_bits);
  EXPECT_EQ(listed.h_xy_bits, dense.h_xy_bits);
  EXPECT_EQ(listed.occupied_cells, dense.occupied_cells);
}

TEST(Mi, PortableLog2IsWithinFourUlpOfLibm) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> mant(1.0, 2.0);
  std::uniform_int_distribution<int> ex(-1074, 1023);
  for (int i = 0; i < 200000; ++i) {
    const double x = std::ldexp(mant(rng), ex(rng));
    if (!(x > 0.0) || !std::isfinite(x)) continue;
    const double got = kernels::PortableLog2d(x), want = std::log2(x);
    const double ulp = std::nextafter(std::fabs(want), INFINITY) - std::fabs(want);
    ASSERT_LE(std::fabs(got - want), 4 * ulp + 1e-300) << "x = " << x;
  }
  for (int e = -1074; e <= 1023; ++e) EXPECT_EQ(kernels::PortableLog2d(std::ldexp(1.0, e)), e);
  EXPECT_EQ(kernels::PortableLog2d(1.0), 0.0);
  EXPECT_FALSE(std::signbit(kernels::PortableLog2d(1.0)));
}

// The tree PairwiseSum promises, written out: pad to a power of two, add
// neighbours level by level.
double PaddedTree(std::vector<double> a) {
  size_t n = 1;
  while (n < a.size()) n *= 2;
  a.resize(n, 0.0);
  for (size_t s = 1; s < n; s *= 2) {
    for (size_t i = 0; i + s < n; i += 2 * s) a[i] = a[i] + a[i + s];
  }
  return a.empty() ? 0.0 : a[0];
}

double PairwiseTotal(const std::vector<double>& a) {
  kernels::PairwiseSum s;
  for (double x : a) s.Add(x);
  return s.Total();
}

// a split as a GPU block splits it: `runs` aligned runs of `run` terms each
// (past the end: nothing), each summed alone, then a tree across the runs.
double SplitSum(const std::vector<double>& a, size_t run, size_t runs) {
  std::vector<double> per_run(runs, 0.0);
  for (size_t r = 0; r < runs; ++r) {
    kernels::PairwiseSum part;
    for (size_t i = r * run; i < r * run + run && i < a.size(); ++i) part.Add(a[i]);
    per_run[r] = part.Total();
  }
  return PaddedTree(per_run);
}

TEST(Mi, PairwiseSumIsThePaddedTreeAndSplitsIntoAlignedRuns) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (size_t n : {0u, 1u, 2u, 3u, 5u, 8u, 31u, 64u, 100u, 1000u, 4097u}) {
    std::vector<double> a(n);
    for (auto& x : a) x = d(rng) * std::pow(10.0, d(rng) * 8);
    EXPECT_EQ(PairwiseTotal(a), PaddedTree(a)) << n;
    EXPECT_EQ(SplitSum(a, 8, (n + 7) / 8), PairwiseTotal(a)) << n;
  }
}

TEST(Mi, PairwiseSumSplitLikeTheCudaSumsKernel) {
  // MiSumsKernel (engine/src/cuda/mi_kernels.cu): 256 threads, each sums
  // one aligned run of max(1, padded / 256) terms, then a tree across the
  // threads; lengths as in real histograms (tile partials, bins, levels^3).
  constexpr size_t kThreads = 256;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (size_t len : {2u, 8u, 100u, 255u, 256u, 257u, 512u, 4096u, 8192u, 12345u, 786432u}) {
    std::vector<double> a(len);
    for (auto& x : a) x = d(rng) * std::pow(2.0, d(rng) * 30);
    size_t padded = 1;
    while (padded < len) padded <<= 1;
    const size_t run = padded > kThreads ? padded / kThreads : 1;
    EXPECT_EQ(SplitSum(a, run, kThreads), PairwiseTotal(a)) << len;
  }
}

// An independent, direct evaluation of docs/spec.md §5 in long double.
struct Direct {
  long double mi = 0, hx = 0, hy = 0, hxy = 0;
};
Direct DirectMi(const JointHistogram& h) {
  std::vector<long double> jx(h.value_bins, 0), jy(h.colour_bins, 0);
  long double n = 0;
  for (int x = 0; x < h.value_bins; ++x) {
    for (int y = 0; y < h.colour_bins; ++y) {
      const long double c = h.counts[static_cast<size_t>(x) * h.colour_bins + y];
      jx[x] += c;
      jy[y] += c;
      n += c;
    }
  }
  Direct r;
  for (int x = 0; x < h.value_bins; ++x) {
    for (int y = 0; y < h.colour_bins; ++y) {
      const long double c = h.counts[static_cast<size_t>(x) * h.colour_bins + y];
      if (c == 0) continue;
      r.mi += c / n * std::log2(c * n / (jx[x] * jy[y]));
      r.hxy -= c / n * std::log2(c / n);
    }
  }
  for (auto c : jx) if (c != 0) r.hx -= c / n * std::log2(c / n);
  for (auto c : jy) if (c != 0) r.hy -= c / n * std::log2(c / n);
  return r;
}

TEST(Mi, TiledPairwiseOrderAgreesWithDirectLongDouble) {
  std::mt19937_64 rng(13);
  // Shapes with partial row tiles (kMiTileRows = 32) and one-tile histograms.
  for (auto [bx, by] : {std::pair{512, 512}, {37, 64}, {2, 4096}, {100, 8}, {4096, 2}}) {
    auto h = Empty(bx, by);
    std::uniform_int_distribution<uint64_t> d(0, 1u << 20);
    for (auto& c : h.counts) c = (d(rng) % 4 == 0) ? d(rng) * (1 + d(rng) % 1000) : 0;
    const auto r = ComputeMi(h, Estimator::kPlugin);
    const Direct want = DirectMi(h);
    const double tol = 1e-12;
    EXPECT_NEAR(r.mi_plugin_bits, static_cast<double>(want.mi), tol) << bx << "x" << by;
    EXPECT_NEAR(r.h_x_bits, static_cast<double>(want.hx), tol);
    EXPECT_NEAR(r.h_y_bits, static_cast<double>(want.hy), tol);
    EXPECT_NEAR(r.h_xy_bits, static_cast<double>(want.hxy), tol);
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
