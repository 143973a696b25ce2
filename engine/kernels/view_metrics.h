// docs/spec.md §5 "Other metrics": the counts behind the metrics besides
// data_colour_mi, made in the same march as the joint histogram. Per view
// they are one array of 64-bit counts (MetricLayout): each pixel adds 1 to
// its colour, lightness and depth bins, and each visible sample adds 1 to
// its value bin's "met" count and its quantised contribution to "seen".
// Integer counts: both engines give the same array, so the same bits.
#pragma once

#include <cstdint>

#include "hd.h"
#include "march.h"
#include "optics.h"

namespace vopt::kernels {

inline constexpr int kLightnessBins = 256;
inline constexpr int kDepthBins = 256;  // plus one for pixels whose opacity never reaches 1/2
// A contribution w in [0, 1] counts floor(w * kContributionScale + 0.5).
inline constexpr float kContributionScale = 65536.0f;

// Where each histogram starts in a view's array.
struct MetricLayout {
  int colour_bins = 0, value_bins = 0;
  VOPT_HD int lightness() const { return colour_bins; }
  VOPT_HD int depth() const { return colour_bins + kLightnessBins; }
  VOPT_HD int met() const { return depth() + kDepthBins + 1; }
  VOPT_HD int seen() const { return met() + value_bins; }
  VOPT_HD int size() const { return seen() + value_bins; }
};

// Lightness of a composited colour clamped to [0, 1]: Rec. 709 luma in float,
// summed left to right.
VOPT_HD float Lightness(float r, float g, float b) {
  const float cr = ClampF(r, 0.0f, 1.0f), cg = ClampF(g, 0.0f, 1.0f), cb = ClampF(b, 0.0f, 1.0f);
  return 0.2126f * cr + 0.7152f * cg + 0.0722f * cb;
}

// The pixel's bin of the depth histogram: kDepthBins when its opacity never
// reached 1/2, else floor((depth - near) * scale) clamped to [0, kDepthBins - 1].
VOPT_HD int DepthBin(const MarchParams& p, float depth) {
  if (depth < 0.0f) return kDepthBins;
  const float f = ClampF((depth - p.depth_near) * p.depth_scale, 0.0f, static_cast<float>(kDepthBins - 1));
  return MinI(FloorNonNegative(f), kDepthBins - 1);
}

// Calls add(index, 1) for the pixel's three bins in the view's array.
template <class Add>
VOPT_HD void CountPixel(const MarchParams& p, const MetricLayout& m, const RayOutcome& o, Add&& add) {
  add(ColourBin(o.r, o.g, o.b, p.colour_levels), 1u);
  const float l = Lightness(o.r, o.g, o.b);
  add(m.lightness() + MinI(kLightnessBins - 1, FloorNonNegative(static_cast<float>(kLightnessBins) * l)), 1u);
  add(m.depth() + DepthBin(p, o.depth), 1u);
}

// One ray's visible samples in runs of equal value bin: target.Add(index, n)
// once per run for its met count and its summed contribution.
template <class Target>
struct ContributionRun {
  Target target;
  MetricLayout layout;
  int last = -1;
  uint32_t met = 0;
  uint64_t seen = 0;
  VOPT_HD void Add(int x, float weight) {
    if (x != last) {
      Flush();
      last = x;
    }
    ++met;
    seen += static_cast<uint64_t>(FloorNonNegative(weight * kContributionScale + 0.5f));
  }
  VOPT_HD void Flush() {
    if (met != 0u) {
      target.Add(static_cast<uint32_t>(layout.met() + last), static_cast<uint64_t>(met));
      if (seen != 0u) target.Add(static_cast<uint32_t>(layout.seen() + last), seen);
    }
    met = 0u;
    seen = 0u;
    last = -1;
  }
};

}  // namespace vopt::kernels
