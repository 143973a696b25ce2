// SPEC §5: mutual information from exact integer counts, computed once on
// the host in double for both engines.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

// Neumaier-compensated sum: a 512x512 histogram has up to 262144 terms.
class Sum {
 public:
  void Add(double x) {
    const double t = s_ + x;
    c_ += std::fabs(s_) >= std::fabs(x) ? (s_ - t) + x : (x - t) + s_;
    s_ = t;
  }
  double value() const { return s_ + c_; }

 private:
  double s_ = 0.0, c_ = 0.0;
};

// -sum p log2 p over the non-zero counts, with p = count / n.
double Entropy(const std::vector<uint64_t>& counts, double n) {
  Sum h;
  for (uint64_t c : counts) {
    if (c == 0) continue;
    const double p = static_cast<double>(c) / n;
    h.Add(-p * std::log2(p));
  }
  return h.value();
}

// for_each_cell(f) calls f(x, y, count) for every non-zero cell in ascending
// cell order; every entry point below feeds this one body, so they all add
// the same terms in the same order.
template <class ForEachCell>
MiResult MiFromCells(ForEachCell&& for_each_cell, int value_bins, int colour_bins, Estimator estimator) {
  MiResult r;
  std::vector<uint64_t> jx(value_bins, 0), jy(colour_bins, 0);
  uint64_t n = 0, kxy = 0;
  for_each_cell([&](int x, int y, uint64_t c) {
    jx[x] += c;
    jy[y] += c;
    n += c;
    ++kxy;
  });
  r.samples = n;
  r.occupied_cells = kxy;
  if (n == 0) {
    r.empty = true;
    return r;
  }
  r.empty = false;
  for (uint64_t c : jx) r.occupied_x += c != 0;
  for (uint64_t c : jy) r.occupied_y += c != 0;
  const double nd = static_cast<double>(n);
  Sum mi, hxy;
  for_each_cell([&](int x, int y, uint64_t c) {
    const double cd = static_cast<double>(c);
    const double p = cd / nd;
    // J N / (Jx Jy) as two ratios of numbers below 2^64: no overflow.
    mi.Add(p * std::log2((cd / static_cast<double>(jx[x])) * (nd / static_cast<double>(jy[y]))));
    hxy.Add(-p * std::log2(p));
  });
  r.h_x_bits = Entropy(jx, nd);
  r.h_y_bits = Entropy(jy, nd);
  r.h_xy_bits = hxy.value();
  r.mi_plugin_bits = std::max(0.0, mi.value());
  const double bias = (static_cast<double>(kxy) - static_cast<double>(r.occupied_x) -
                       static_cast<double>(r.occupied_y) + 1.0) /
                      (2.0 * nd * std::numbers::ln2);
  r.mi_mm_bits = std::max(0.0, mi.value() - bias);
  r.mi_bits = estimator == Estimator::kPlugin ? r.mi_plugin_bits : r.mi_mm_bits;
  return r;
}

}  // namespace

MiResult ComputeMi(const uint64_t* counts, int value_bins, int colour_bins, Estimator estimator,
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
  return MiFromCells(for_each_cell, value_bins, colour_bins, estimator);
}

MiResult ComputeMiFromCells(const std::vector<CellCount>& sorted_cells, int value_bins,
                            int colour_bins, Estimator estimator) {
  auto for_each_cell = [&](auto&& f) {
    for (const auto& [cell, count] : sorted_cells) f(cell / colour_bins, cell % colour_bins, count);
  };
  return MiFromCells(for_each_cell, value_bins, colour_bins, estimator);
}

MiResult ComputeMi(const JointHistogram& h, Estimator estimator) {
  return ComputeMi(h.counts.data(), h.value_bins, h.colour_bins, estimator);
}

}  // namespace vopt::engine
