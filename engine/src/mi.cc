// docs/spec.md §5: mutual information from exact integer counts, in double, in the
// order of kernels/mi.h (the CUDA engine computes the same sums on the device).
#include <algorithm>
#include <numbers>
#include <vector>

#include "kernels/mi.h"
#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

using kernels::MiSums;

// for_each_cell(f) calls f(x, y, count) for every non-zero cell in ascending
// cell order; every entry point below feeds this one body. The sums follow
// kernels/mi.h's order, which the CUDA engine's MI kernels follow too.
template <class ForEachCell>
MiSums SumsFromCells(ForEachCell&& for_each_cell, int value_bins, int colour_bins) {
  MiSums s{};
  std::vector<uint64_t> jx(value_bins, 0), jy(colour_bins, 0);
  for_each_cell([&](int x, int y, uint64_t c) {
    jx[x] += c;
    jy[y] += c;
    s.samples += c;
    ++s.occupied_cells;
  });
  if (s.samples == 0) return s;
  const uint64_t n = s.samples;
  const size_t partials = static_cast<size_t>(kernels::MiTiles(value_bins)) * colour_bins;
  std::vector<double> mi(partials, 0.0), hxy(partials, 0.0);
  for_each_cell([&](int x, int y, uint64_t c) {
    const size_t i = static_cast<size_t>(x / kernels::kMiTileRows) * colour_bins + y;
    mi[i] = mi[i] + kernels::MiCellTerm(c, jx[x], jy[y], n);
    hxy[i] = hxy[i] + kernels::EntropyTerm(c, n);
  });
  kernels::PairwiseSum mi_sum, hxy_sum, hx_sum, hy_sum;
  for (size_t i = 0; i < partials; ++i) {
    mi_sum.Add(mi[i]);
    hxy_sum.Add(hxy[i]);
  }
  for (uint64_t c : jx) {
    s.occupied_x += c != 0;
    hx_sum.Add(c != 0 ? kernels::EntropyTerm(c, n) : 0.0);
  }
  for (uint64_t c : jy) {
    s.occupied_y += c != 0;
    hy_sum.Add(c != 0 ? kernels::EntropyTerm(c, n) : 0.0);
  }
  s.mi = mi_sum.Total();
  s.h_xy = hxy_sum.Total();
  s.h_x = hx_sum.Total();
  s.h_y = hy_sum.Total();
  return s;
}

// `weight`: what one counted sample adds to N (1, or 2^24 under LINEAR).
MiResult Finish(const kernels::MiSums& s, Estimator estimator, uint64_t weight) {
  MiResult r;
  r.samples = s.samples / weight;
  r.occupied_cells = s.occupied_cells;
  if (s.samples == 0) {
    r.empty = true;
    return r;
  }
  r.empty = false;
  r.occupied_x = s.occupied_x;
  r.occupied_y = s.occupied_y;
  r.h_x_bits = s.h_x;
  r.h_y_bits = s.h_y;
  r.h_xy_bits = s.h_xy;
  const double nd = static_cast<double>(r.samples);
  // One non-empty row or column: independent by construction, I = 0 exactly
  // (the cell terms' ratios need not round to exactly 1).
  const bool one_line = s.occupied_x <= 1 || s.occupied_y <= 1;
  r.mi_plugin_bits = one_line ? 0.0 : std::max(0.0, s.mi);
  const double bias = (static_cast<double>(s.occupied_cells) - static_cast<double>(s.occupied_x) -
                       static_cast<double>(s.occupied_y) + 1.0) /
                      (2.0 * nd * std::numbers::ln2);
  r.mi_mm_bits = one_line ? 0.0 : std::max(0.0, s.mi - bias);
  r.mi_bits = estimator == Estimator::kPlugin ? r.mi_plugin_bits : r.mi_mm_bits;
  return r;
}

uint64_t SampleWeight(const MetricOptions& m) {
  return m.binning == Binning::kLinear ? kLinearSampleWeight : 1;
}

kernels::MiSums SumsOf(const uint64_t* counts, int value_bins, int colour_bins,
                       const std::vector<uint32_t>* cells) {
  auto for_each_cell = [&](auto&& f) {
    if (cells != nullptr) {
      for (uint32_t cell : *cells) f(cell / colour_bins, cell % colour_bins, counts[cell]);
      return;
    }
    for (int x = 0; x < value_bins; ++x) {
      const uint64_t* row = counts + static_cast<size_t>(x) * colour_bins;
      for (int y = 0; y < colour_bins; ++y) {
        if (row[y] != 0) f(x, y, row[y]);
      }
    }
  };
  return SumsFromCells(for_each_cell, value_bins, colour_bins);
}

}  // namespace

MiResult FinishMi(const kernels::MiSums& s, Estimator estimator) { return Finish(s, estimator, 1); }

MiResult FinishMi(const kernels::MiSums& s, const MetricOptions& m) {
  return Finish(s, EffectiveEstimator(m), SampleWeight(m));
}

MiResult ComputeMi(const uint64_t* counts, int value_bins, int colour_bins, Estimator estimator,
                   const std::vector<uint32_t>* cells) {
  return FinishMi(SumsOf(counts, value_bins, colour_bins, cells), estimator);
}

MiResult ComputeMi(const uint64_t* counts, int value_bins, int colour_bins, const MetricOptions& metric,
                   const std::vector<uint32_t>* cells) {
  return FinishMi(SumsOf(counts, value_bins, colour_bins, cells), metric);
}

MiResult ComputeMi(const JointHistogram& h, Estimator estimator) {
  return ComputeMi(h.counts.data(), h.value_bins, h.colour_bins, estimator);
}

}  // namespace vopt::engine
