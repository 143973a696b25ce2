// Order statistics of timings and losses for the tests and benchmarks: one
// definition each, so a "median" or a "p99" means the same in every table.
// Each takes its samples by value (sorts a copy); thread-compatible.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace vopt::testing {

// The q-quantile, q in [0, 1], interpolated linearly between the order
// statistics around q·(n−1); NaN when there are no samples.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double x = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(x));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (x - static_cast<double>(i)) * (v[j] - v[i]);
}

// The median: the middle sample, or the mean of the two middle ones.
inline double Median(std::vector<double> v) { return Percentile(std::move(v), 0.5); }

// The nearest-rank percentile, p in [0, 100]: the smallest sample with at
// least p % of the samples at or below it (a latency's p99 is a latency that
// happened). NaN when there are no samples.
inline double NearestRank(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}

}  // namespace vopt::testing
