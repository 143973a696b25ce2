// A timestep's finite values binned over a range (values outside fall in
// the end bins), and the total-variation distance between two such
// histograms: the `min_change` trigger's measure of how much the data moved.
#pragma once

#include <vector>

#include "vopt/engine/types.h"

namespace vopt::core::detail {

inline constexpr int kChangeBins = 64;

struct ValueHistogram {
  double lo = 0, hi = 0;
  std::vector<double> p;  // kChangeBins normalised bins; empty: no finite value
};

ValueHistogram HistogramOf(const engine::Volume& v, double lo, double hi);
// In [0, 1]; 1 when either is empty or the ranges differ.
double TotalVariation(const ValueHistogram& a, const ValueHistogram& b);

}  // namespace vopt::core::detail
