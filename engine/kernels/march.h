// SPEC §3-4: marching one ray, front-to-back compositing and the counted
// samples of the joint histogram. The CPU engine calls MarchRay per pixel;
// the CUDA kernel is a thin wrapper around it. The sampler (exact trilinear or
// a hardware texture) and the histogram sink are template parameters.
#pragma once

#include <cstdint>

#include "camera.h"
#include "hd.h"
#include "optics.h"

namespace vopt::kernels {

// Bricks of empty-space skipping are kBrickCells^3 cells (BrickGrid matches).
constexpr int kBrickCells = 8;

struct MarchParams {
  int nx, ny, nz;
  Vec3 spacing;
  Vec3 inv_spacing;  // 1 / spacing, per axis
  Vec3 box_hi;       // ((nx-1) sx, (ny-1) sy, (nz-1) sz); the box starts at 0
  float step;        // Delta = step_factor * min(spacing)

  float lo;          // value range in use
  float inv_range;   // 1 / (hi - lo), or 0 when hi == lo

  const Rgba* tf;    // tf_size entries
  int tf_size;
  float density;
  float exponent;    // Delta / min(spacing)
  ExponentForm exponent_form;

  int value_bins;
  int colour_levels;
  bool count_all;      // count = ALL
  bool colour_sample;  // colour = SAMPLE
  float ert;           // early termination threshold; > 1 when off

  // Empty-space skipping: one flag per brick of kBrickCells^3 cells, 1 when a
  // sample in it may be visible. nullptr disables skipping.
  const uint8_t* brick_visible;
  int bnx, bny, bnz;
  float skip_margin;   // in t, keeps a jump clear of the brick's far face
};

struct RayOutcome {
  float r, g, b, a;    // composited, premultiplied, over black
  uint32_t marched;    // samples whose value was computed
  uint32_t skipped;    // samples jumped over (empty space or termination)
};

// Sinks receive every counted sample.
struct NullSink {
  VOPT_HD void Count(int /*x*/, int /*y*/) {}
};

// Number of k >= 0 with t0 + (k + 0.5) * step < t1, evaluated in the same
// float arithmetic as the sample positions.
VOPT_HD int SampleCount(float t0, float t1, float step) {
  int n = static_cast<int>(ceilf((t1 - t0) / step - 0.5f));
  if (n < 0) n = 0;
  while (n > 0 && !(t0 + (static_cast<float>(n - 1) + 0.5f) * step < t1)) --n;
  while (t0 + (static_cast<float>(n) + 0.5f) * step < t1) ++n;
  return n;
}

VOPT_HD int CellIndex(float g, int n) {
  return MinI(FloorNonNegative(ClampF(g, 0.0f, static_cast<float>(n - 1))), n - 2);
}

// Distance along the ray to where it leaves brick (bx, by, bz).
VOPT_HD float BrickExit(const MarchParams& p, const Ray& r, int bx, int by, int bz) {
  const float inf = 3.402823466e38f;
  const int b = kBrickCells;
  const float lo[3] = {static_cast<float>(bx * b) * p.spacing.x,
                       static_cast<float>(by * b) * p.spacing.y,
                       static_cast<float>(bz * b) * p.spacing.z};
  const float hi[3] = {static_cast<float>(MinI((bx + 1) * b, p.nx - 1)) * p.spacing.x,
                       static_cast<float>(MinI((by + 1) * b, p.ny - 1)) * p.spacing.y,
                       static_cast<float>(MinI((bz + 1) * b, p.nz - 1)) * p.spacing.z};
  const float o[3] = {r.origin.x, r.origin.y, r.origin.z};
  const float d[3] = {r.dir.x, r.dir.y, r.dir.z};
  float t = inf;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 0.0f) t = MinF(t, (hi[a] - o[a]) / d[a]);
    if (d[a] < 0.0f) t = MinF(t, (lo[a] - o[a]) / d[a]);
  }
  return t;
}

template <class Sampler, class Sink>
VOPT_HD RayOutcome MarchRay(const MarchParams& p, const Sampler& sample, const Ray& ray,
                            Sink& sink) {
  RayOutcome out{0.0f, 0.0f, 0.0f, 0.0f, 0u, 0u};
  float t0, t1;
  const Vec3 zero{0.0f, 0.0f, 0.0f};
  if (!IntersectBox(ray, zero, p.box_hi, &t0, &t1)) return out;
  const int n = SampleCount(t0, t1, p.step);
  float cr = 0.0f, cg = 0.0f, cb = 0.0f, ca = 0.0f;
  int k = 0;
  while (k < n) {
    const float t = t0 + (static_cast<float>(k) + 0.5f) * p.step;
    const Vec3 pos = ray.origin + t * ray.dir;
    const float gx = pos.x * p.inv_spacing.x;
    const float gy = pos.y * p.inv_spacing.y;
    const float gz = pos.z * p.inv_spacing.z;
    if (p.brick_visible != nullptr) {
      const int bx = CellIndex(gx, p.nx) / kBrickCells;
      const int by = CellIndex(gy, p.ny) / kBrickCells;
      const int bz = CellIndex(gz, p.nz) / kBrickCells;
      if (!p.brick_visible[(static_cast<size_t>(bz) * p.bny + by) * p.bnx + bx]) {
        // Every sample before the brick's exit (less a margin for rounding)
        // has its cell in this brick, so it is invisible or empty and would
        // neither composite nor count.
        const float exit = BrickExit(p, ray, bx, by, bz) - p.skip_margin;
        int next = static_cast<int>(ceilf((exit - t0) / p.step - 0.5f));
        next = MaxI(next, k + 1);
        next = MinI(next, n);
        out.skipped += static_cast<uint32_t>(next - k);
        k = next;
        continue;
      }
    }
    const float value = sample(gx, gy, gz);
    ++out.marched;
    ++k;
    if (value != value) continue;  // a NaN node: empty, neither composited nor counted
    const float v = NormaliseValue(value, p.lo, p.inv_range);
    const Rgba c = LookupTf(p.tf, p.tf_size, v);
    const bool visible = c.a > 0.0f;
    if (!visible && !p.count_all) continue;
    float alpha = 0.0f;
    if (visible) {
      alpha = CorrectedOpacity(c.a, p.density, p.exponent, p.exponent_form);
      const float weight = (1.0f - ca) * alpha;
      cr += weight * c.r;
      cg += weight * c.g;
      cb += weight * c.b;
      ca += weight;
    }
    const int x = ValueBin(v, p.value_bins);
    const int y = p.colour_sample
                      ? ColourBin(alpha * c.r, alpha * c.g, alpha * c.b, p.colour_levels)
                      : ColourBin(cr, cg, cb, p.colour_levels);
    sink.Count(x, y);
    if (ca >= p.ert) {
      out.skipped += static_cast<uint32_t>(n - k);
      break;
    }
  }
  out.r = cr;
  out.g = cg;
  out.b = cb;
  out.a = ca;
  return out;
}

// The exact sampler: software trilinear, identical in both engines.
struct TrilinearSampler {
  VolumeView volume;
  VOPT_HD float operator()(float gx, float gy, float gz) const {
    return SampleTrilinear(volume, gx, gy, gz);
  }
};

}  // namespace vopt::kernels
