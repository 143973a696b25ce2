// docs/spec.md §3's rendered pixel, shared by the engines' Render.
#include <algorithm>
#include <cmath>

#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

uint8_t Byte(float x) { return static_cast<uint8_t>(std::lround(std::clamp(x, 0.0f, 1.0f) * 255.0f)); }

}  // namespace

void PixelRgba8(float r, float g, float b, float a, bool transparent, uint8_t* px) {
  if (!transparent) {
    px[0] = Byte(r);
    px[1] = Byte(g);
    px[2] = Byte(b);
    px[3] = 255;
    return;
  }
  const float inv = a > 0.0f ? 1.0f / a : 0.0f;
  px[0] = Byte(r * inv);
  px[1] = Byte(g * inv);
  px[2] = Byte(b * inv);
  px[3] = Byte(a);
}

}  // namespace vopt::engine
