// docs/spec.md §3-4: marching one ray, front-to-back compositing and the counted
// samples of the joint histogram. The CPU engine calls MarchRay per pixel;
// the CUDA kernel is a thin wrapper around it. The sampler (exact trilinear or
// a hardware texture) and the histogram sink are template parameters.
#pragma once

#include <cstdint>

#include "camera.h"
#include "hd.h"
#include "optics.h"

namespace vopt::kernels {

struct MarchParams {
  int nx, ny, nz;
  Vec3 spacing;
  Vec3 inv_spacing;  // 1 / spacing, per axis
  Vec3 box_hi;       // ((nx-1) sx, (ny-1) sy, (nz-1) sz); the box starts at 0
  float step;        // Delta = step_factor * min(spacing)

  ValueScale range;  // the value range in use (NormaliseValue)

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

  // Empty-space skipping, one byte per brick of 2^brick_shift cells a side: 0 when a
  // sample in it may be visible; s > 0 when no sample is visible in any brick
  // within Chebyshev distance s - 1 of it (so a ray may jump out of that
  // cube of bricks at once). nullptr disables skipping.
  const uint8_t* brick_skip;
  int brick_shift;
  int bnx, bny, bnz;
  // Index of the table's first brick in the volume's brick grid (0 for a
  // whole volume; an MPI rank's table covers only the bricks of its part).
  int bx0, by0, bz0;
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

// Merges consecutive counted samples of one cell into runs handed to
// target.Add(cell, run): one histogram update per run instead of per sample
// (the CPU engine's sparse counts, the CUDA engine's atomics).
template <class Target, class Run>
struct RunLengthSink {
  Target target;
  int colour_bins;
  int last = -1;
  Run run = 0;
  VOPT_HD void Count(int x, int y) {
    const int cell = x * colour_bins + y;
    if (cell == last) {
      ++run;
      return;
    }
    Flush();
    last = cell;
    run = 1;
  }
  VOPT_HD void Flush() {
    if (run != 0) target.Add(static_cast<uint32_t>(last), run);
    run = 0;
    last = -1;
  }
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

// Distance along the ray to where it leaves the cube of bricks within
// Chebyshev distance `reach` of brick (bx, by, bz); inv_dir is 1 / ray.dir
// per axis (used only where that component is non-zero).
VOPT_HD float BrickExit(const MarchParams& p, const Ray& r, Vec3 inv_dir, int bx, int by, int bz,
                        int reach) {
  const int b = 1 << p.brick_shift;
  float t = 3.402823466e38f;
  const float d[3] = {r.dir.x, r.dir.y, r.dir.z};
  const float inv[3] = {inv_dir.x, inv_dir.y, inv_dir.z};
  const float o[3] = {r.origin.x, r.origin.y, r.origin.z};
  const float s[3] = {p.spacing.x, p.spacing.y, p.spacing.z};
  const int brick[3] = {bx, by, bz};
  const int last[3] = {p.nx - 1, p.ny - 1, p.nz - 1};
  for (int a = 0; a < 3; ++a) {
    float face;
    if (d[a] > 0.0f) {
      face = static_cast<float>(MinI((brick[a] + reach + 1) * b, last[a])) * s[a];
    } else if (d[a] < 0.0f) {
      face = static_cast<float>(MaxI(brick[a] - reach, 0) * b) * s[a];
    } else {
      continue;
    }
    const float ta = (face - o[a]) * inv[a];
    if (ta < t) t = ta;
  }
  return t;
}

// ceil(x) without libm (x86-64's baseline has no rounding instruction).
VOPT_HD int CeilToInt(float x) {
  x = ClampF(x, -2.0e9f, 2.0e9f);
  const int i = static_cast<int>(x);  // truncates toward zero
  return i + (static_cast<float>(i) < x ? 1 : 0);
}

// Continuous index (docs/spec.md §1) of sample k of a ray entering the box
// at t0: the one expression both the march and an MPI rank's ownership test
// (engine/src/mpi) evaluate, so both see the same cell.
VOPT_HD Vec3 SampleIndex(const MarchParams& p, const Ray& ray, float t0, int k) {
  const float t = t0 + (static_cast<float>(k) + 0.5f) * p.step;
  const Vec3 pos = ray.origin + t * ray.dir;
  return {pos.x * p.inv_spacing.x, pos.y * p.inv_spacing.y, pos.z * p.inv_spacing.z};
}

// Samples [k_begin, k_end) of a ray entering the box at t0,
// composited on top of `in` (the state after sample k_begin - 1; zero at the
// front). MarchRay is the whole ray; an MPI rank marches the segment inside
// its brick from the exact state the rank in front hands it, so the chain
// of segments performs the same float operations in the same order.
// Returns the state after the segment (r, g, b, a) and its sample counts.
template <class Sampler, class Sink>
VOPT_HD RayOutcome MarchSegment(const MarchParams& p, const Sampler& sample, const Ray& ray,
                                float t0, int k_begin, int k_end, RayOutcome in,
                                Sink& sink) {
  RayOutcome out{in.r, in.g, in.b, in.a, 0u, 0u};
  if (in.a >= p.ert) {  // terminated in front: the sequential march stopped there
    out.skipped = static_cast<uint32_t>(k_end - k_begin);
    return out;
  }
  float cr = in.r, cg = in.g, cb = in.b, ca = in.a;
  const Vec3 inv_dir{1.0f / ray.dir.x, 1.0f / ray.dir.y, 1.0f / ray.dir.z};
  // Samples before this t lie in a brick already found visible: no lookup.
  float visible_until = -1.0f;
  int k = k_begin;
  while (k < k_end) {
    const float t = t0 + (static_cast<float>(k) + 0.5f) * p.step;
    const Vec3 g = SampleIndex(p, ray, t0, k);
    const float gx = g.x, gy = g.y, gz = g.z;
    if (p.brick_skip != nullptr && !(t < visible_until)) {
      const int bx = CellIndex(gx, p.nx) >> p.brick_shift;
      const int by = CellIndex(gy, p.ny) >> p.brick_shift;
      const int bz = CellIndex(gz, p.nz) >> p.brick_shift;
      const int skip = p.brick_skip[(static_cast<size_t>(bz - p.bz0) * p.bny + (by - p.by0)) * p.bnx +
                                    (bx - p.bx0)];
      if (skip != 0) {
        // Every sample before the exit of the empty cube of bricks (less a
        // margin for rounding) has its cell in that cube, so it is invisible
        // or empty and would neither composite nor count.
        const float exit = BrickExit(p, ray, inv_dir, bx, by, bz, skip - 1) - p.skip_margin;
        int next = CeilToInt((exit - t0) / p.step - 0.5f);
        next = MaxI(next, k + 1);
        next = MinI(next, k_end);
        out.skipped += static_cast<uint32_t>(next - k);
        k = next;
        continue;
      }
      // Checking again inside a visible brick could only say "visible".
      visible_until = BrickExit(p, ray, inv_dir, bx, by, bz, 0) - p.skip_margin;
    }
    const float value = sample(gx, gy, gz);
    ++out.marched;
    ++k;
    if (value != value) continue;  // a NaN node: empty, neither composited nor counted
    const float v = NormaliseValue(value, p.range);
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
      // The rest of the ray is skipped: this segment's here, the segments
      // behind it see a >= ert and skip theirs.
      out.skipped += static_cast<uint32_t>(k_end - k);
      break;
    }
  }
  out.r = cr;
  out.g = cg;
  out.b = cb;
  out.a = ca;
  return out;
}

template <class Sampler, class Sink>
VOPT_HD RayOutcome MarchRay(const MarchParams& p, const Sampler& sample, const Ray& ray,
                            Sink& sink) {
  const RayOutcome zero_state{0.0f, 0.0f, 0.0f, 0.0f, 0u, 0u};
  float t0, t1;
  const Vec3 zero{0.0f, 0.0f, 0.0f};
  if (!IntersectBox(ray, zero, p.box_hi, &t0, &t1)) return zero_state;
  const int n = SampleCount(t0, t1, p.step);
  return MarchSegment(p, sample, ray, t0, 0, n, zero_state, sink);
}

// The exact sampler: software trilinear, identical in both engines.
struct TrilinearSampler {
  VolumeView volume;
  VOPT_HD float operator()(float gx, float gy, float gz) const {
    return SampleTrilinear(volume, gx, gy, gz);
  }
};

}  // namespace vopt::kernels
