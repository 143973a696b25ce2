// docs/spec.md §5: the sums behind mutual information, in one fixed order that both
// engines follow, so that equal histograms give equal bits on g++ and nvcc.
//
// The order: a histogram of value_bins x colour_bins cells is cut into tiles
// of kMiTileRows rows. For each (tile, column) the cell terms of that column
// are added in ascending row order, starting from 0.0; the partials, indexed
// tile * colour_bins + column, are then added by PairwiseSum. The marginal
// entropies are PairwiseSums of one term per bin (0.0 for an empty bin).
// The CUDA engine does the tiles in parallel (one thread per column of a
// tile) and the pairwise tree across a block; the CPU engine walks its
// sorted cell list. Integer marginals and counts are exact in any order.
#pragma once

#include <cstdint>
#include <cstring>

#include "hd.h"

namespace vopt::kernels {

constexpr int kMiTileRows = 32;

VOPT_HD int MiTiles(int value_bins) { return (value_bins + kMiTileRows - 1) / kMiTileRows; }

// log2(x) for finite x > 0 using only +, -, *, / (libm's and CUDA's log2
// differ in the last place). Accurate to a few ulp: the series below is
// atanh's to t^23, |t| <= 0.172.
VOPT_HD double PortableLog2d(double x) {
  uint64_t bits;
  memcpy(&bits, &x, sizeof bits);
  int e = static_cast<int>((bits >> 52) & 0x7ff) - 1023;
  if (e == -1023) {  // subnormal: scale up by 2^52 first
    x = x * 4503599627370496.0;
    memcpy(&bits, &x, sizeof bits);
    e = static_cast<int>((bits >> 52) & 0x7ff) - 1023 - 52;
  }
  const uint64_t mbits = (bits & 0x000fffffffffffffull) | 0x3ff0000000000000ull;  // [1, 2)
  double m;
  memcpy(&m, &mbits, sizeof m);
  if (m > 1.4142135623730951) {
    m = 0.5 * m;
    e += 1;
  }
  const double t = (m - 1.0) / (m + 1.0);
  const double t2 = t * t;
  double s = 1.0 / 23.0;
  s = 1.0 / 21.0 + t2 * s;
  s = 1.0 / 19.0 + t2 * s;
  s = 1.0 / 17.0 + t2 * s;
  s = 1.0 / 15.0 + t2 * s;
  s = 1.0 / 13.0 + t2 * s;
  s = 1.0 / 11.0 + t2 * s;
  s = 1.0 / 9.0 + t2 * s;
  s = 1.0 / 7.0 + t2 * s;
  s = 1.0 / 5.0 + t2 * s;
  s = 1.0 / 3.0 + t2 * s;
  s = 1.0 + t2 * s;
  return static_cast<double>(e) + 2.8853900817779268 * (t * s);  // 2 / ln 2
}

// A cell's term of I: p log2(J N / (Jx Jy)), p = J / N, the ratio as two
// ratios of numbers below 2^64 (no overflow).
VOPT_HD double MiCellTerm(uint64_t cell, uint64_t row, uint64_t column, uint64_t n) {
  const double c = static_cast<double>(cell), nd = static_cast<double>(n);
  const double p = c / nd;
  return p * PortableLog2d((c / static_cast<double>(row)) * (nd / static_cast<double>(column)));
}

// -p log2 p for p = count / n, count > 0 (0.0 - keeps p = 1 at +0).
VOPT_HD double EntropyTerm(uint64_t count, uint64_t n) {
  const double p = static_cast<double>(count) / static_cast<double>(n);
  return 0.0 - p * PortableLog2d(p);
}

// Pairwise (tree) sum of a sequence in index order: the sequence padded with
// zeros to a power of two, neighbours added level by level. Fed one term at
// a time with O(log n) state; any aligned power-of-two run of the sequence
// summed on its own gives the same partial, which is how a GPU block splits
// it (one run per thread, then a tree across threads).
struct PairwiseSum {
  double level_sum[40];
  uint64_t count = 0;  // bit l set: level_sum[l] holds a pending 2^l-term sum

  VOPT_HD void Add(double x) {
    int l = 0;
    while ((count >> l) & 1u) {
      x = level_sum[l] + x;
      ++l;
    }
    level_sum[l] = x;
    ++count;
  }
  // The padded tree: pending sums from the lowest level up (zeros added to
  // a partial leave it unchanged).
  VOPT_HD double Total() const {
    double r = 0.0;
    bool any = false;
    for (int l = 0; l < 40; ++l) {
      if (!((count >> l) & 1u)) continue;
      r = any ? level_sum[l] + r : level_sum[l];
      any = true;
    }
    return r;
  }
};

// What the sums give, before the estimator (FinishMi on the host).
struct MiSums {
  uint64_t samples;         // N
  uint64_t occupied_cells;  // Kxy
  uint64_t occupied_x;      // Kx
  uint64_t occupied_y;      // Ky
  double mi;                // sum of MiCellTerm
  double h_xy;              // sum of EntropyTerm over cells
  double h_x;               // over value bins
  double h_y;               // over colour bins
};

}  // namespace vopt::kernels
