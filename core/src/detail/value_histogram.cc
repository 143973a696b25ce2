#include "detail/value_histogram.h"

#include <algorithm>
#include <cmath>

namespace vopt::core::detail {

ValueHistogram HistogramOf(const engine::Volume& v, double lo, double hi) {
  ValueHistogram h;
  h.lo = lo;
  h.hi = hi;
  std::vector<uint64_t> counts(kChangeBins, 0);
  const double scale = hi > lo ? kChangeBins / (hi - lo) : 0.0;
  uint64_t n = 0;
  for (float x : v.data) {
    if (!std::isfinite(x)) continue;
    const double b = (x - lo) * scale;
    const int i = b <= 0 ? 0 : b >= kChangeBins - 1 ? kChangeBins - 1 : static_cast<int>(b);
    ++counts[i];
    ++n;
  }
  if (n == 0) return h;
  h.p.resize(kChangeBins);
  for (int i = 0; i < kChangeBins; ++i) h.p[i] = static_cast<double>(counts[i]) / static_cast<double>(n);
  return h;
}

double TotalVariation(const ValueHistogram& a, const ValueHistogram& b) {
  if (a.p.empty() || b.p.empty() || a.p.size() != b.p.size() || a.lo != b.lo || a.hi != b.hi) return 1.0;
  double d = 0;
  for (size_t i = 0; i < a.p.size(); ++i) d += std::abs(a.p[i] - b.p[i]);
  return 0.5 * d;
}

}  // namespace vopt::core::detail
