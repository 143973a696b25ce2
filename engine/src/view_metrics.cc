// docs/spec.md §5 "Other metrics" from the per-view counts of
// kernels/view_metrics.h, in double, bins in ascending order: the same
// host code finishes both engines' (identical) counts.
#include <algorithm>
#include <cmath>

#include "kernels/view_metrics.h"
#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

kernels::MetricLayout LayoutOf(const MetricOptions& m) {
  const int l = m.colour_levels;
  return {l * l * l, m.value_bins};
}

// Plug-in entropy in bits of counts[0, n).
double Entropy(const uint64_t* counts, int n) {
  uint64_t total = 0;
  for (int i = 0; i < n; ++i) total += counts[i];
  if (total == 0) return 0.0;
  const double t = static_cast<double>(total);
  double h = 0.0;
  for (int i = 0; i < n; ++i) {
    if (counts[i] == 0) continue;
    const double p = static_cast<double>(counts[i]) / t;
    h -= p * std::log2(p);
  }
  return h;
}

// KL divergence, in bits, of the contributions `seen` from the visible
// samples met `met` (both over n value bins); 0 when nothing contributed.
double Divergence(const uint64_t* seen, const uint64_t* met, int n) {
  uint64_t s = 0, m = 0;
  for (int i = 0; i < n; ++i) {
    s += seen[i];
    m += met[i];
  }
  if (s == 0 || m == 0) return 0.0;
  double d = 0.0;
  for (int i = 0; i < n; ++i) {
    if (seen[i] == 0) continue;
    const double ps = static_cast<double>(seen[i]) / static_cast<double>(s);
    const double pm = static_cast<double>(met[i]) / static_cast<double>(m);
    d += ps * std::log2(ps / pm);
  }
  return std::max(0.0, d);
}

double ValueOf(ViewMetric metric, const MiResult& r) {
  switch (metric) {
    case ViewMetric::kViewpointEntropy: return r.viewpoint_entropy_bits;
    case ViewMetric::kDepthEntropy: return r.depth_entropy_bits;
    case ViewMetric::kDataEntropy: return r.h_x_bits;
    case ViewMetric::kDds: return r.dds;
    case ViewMetric::kVmi: return r.vmi_bits;
    case ViewMetric::kDataColourMi: break;
  }
  return r.mi_bits;
}

}  // namespace

size_t MetricCountsSize(const MetricOptions& metric) {
  if (metric.view_metric == ViewMetric::kDataColourMi) return 0;
  return static_cast<size_t>(LayoutOf(metric).size());
}

void FinishViewMetrics(const uint64_t* counts, const MetricOptions& metric, MiResult* r) {
  if (metric.view_metric == ViewMetric::kDataColourMi) return;
  const kernels::MetricLayout m = LayoutOf(metric);
  r->viewpoint_entropy_bits = Entropy(counts, m.colour_bins);
  r->lightness_entropy_bits = Entropy(counts + m.lightness(), kernels::kLightnessBins);
  r->depth_entropy_bits = Entropy(counts + m.depth(), kernels::kDepthBins + 1);
  r->vmi_bits = Divergence(counts + m.seen(), counts + m.met(), m.value_bins);
  r->dds = (r->depth_entropy_bits / std::log2(kernels::kDepthBins + 1.0) +
            r->h_x_bits / std::log2(static_cast<double>(m.value_bins)) +
            r->lightness_entropy_bits / std::log2(static_cast<double>(kernels::kLightnessBins))) /
           3.0;
  r->mi_bits = ValueOf(metric.view_metric, *r);
}

}  // namespace vopt::engine
