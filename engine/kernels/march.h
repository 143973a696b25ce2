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
  bool linear_bins;    // binning = LINEAR (sinks' CountLinear), else Count
  bool r2_offset;      // sample_offset = R2 (SampleOffset), else u = 0.5
  float ert;           // early termination threshold; > 1 when off

  // docs/spec.md §5 "Other metrics": the depth bins' near end and scale
  // (kDepthBins / (far - near)). The other metrics' march is chosen by the
  // sink's type, not here: a Contributes sink is handed each visible
  // sample's weight and the ray's depth is tracked; any other sink's march
  // has neither (the data_colour_mi path).
  float depth_near, depth_scale;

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
  // With a Contributes sink: t of the first counted sample after which a >= 1/2
  // (docs/spec.md §5 "Other metrics"); negative while there is none.
  float depth = -1.0f;
};

// A sink that also takes each visible sample's contribution (1 - A) alpha
// to its pixel, with the sample's NEAREST value bin (the vmi metric).
template <class S>
concept Contributes = requires(S& s) { s.Contribute(0, 0.0f); };

// docs/spec.md §4's LINEAR binning of one counted sample: the lower bin of
// each axis (value, r, g, b) and the integer weight a (0..64) of the upper
// bin; the lower bin gets 64 - a.
struct LinearBins {
  int x0, r0, g0, b0;
  uint32_t ax, ar, ag, ab;
  int levels;  // L
};

// Lower bin and upper weight of c in [0, 1] over n bins: f = c n - 0.5
// clamped to [0, n - 1], x0 = min(floor(f), n - 2), a = floor(64 (f - x0) + 0.5).
VOPT_HD void LinearBin(float c, int n, int* lower, uint32_t* upper) {
  const float f = ClampF(c * static_cast<float>(n) - 0.5f, 0.0f, static_cast<float>(n - 1));
  const int x0 = MinI(FloorNonNegative(f), n - 2);
  *lower = x0;
  *upper = static_cast<uint32_t>(FloorNonNegative(64.0f * (f - static_cast<float>(x0)) + 0.5f));
}

VOPT_HD LinearBins MakeLinearBins(float v, float r, float g, float b, int value_bins, int levels) {
  LinearBins l;
  l.levels = levels;
  LinearBin(v, value_bins, &l.x0, &l.ax);
  LinearBin(ClampF(r, 0.0f, 1.0f), levels, &l.r0, &l.ar);
  LinearBin(ClampF(g, 0.0f, 1.0f), levels, &l.g0, &l.ag);
  LinearBin(ClampF(b, 0.0f, 1.0f), levels, &l.b0, &l.ab);
  return l;
}

// Calls f(corner, weight) for the 2 x 8 cells of a LINEAR sample with a
// non-zero weight, corner = dx * 8 + dr * 4 + dg * 2 + db (the cell is
// CornerCell(l, corner, ...)). The weights of one sample add up to 2^24.
template <class F>
VOPT_HD void ForEachCorner(const LinearBins& l, F&& f) {
  const uint32_t wx[2] = {64u - l.ax, l.ax}, wr[2] = {64u - l.ar, l.ar};
  const uint32_t wg[2] = {64u - l.ag, l.ag}, wb[2] = {64u - l.ab, l.ab};
  for (int dx = 0; dx < 2; ++dx) {
    for (int dr = 0; dr < 2; ++dr) {
      const uint32_t xr = wx[dx] * wr[dr];
      if (xr == 0u) continue;
      for (int dg = 0; dg < 2; ++dg) {
        for (int db = 0; db < 2; ++db) {
          const uint32_t w = xr * wg[dg] * wb[db];
          if (w != 0u) f(dx * 8 + dr * 4 + dg * 2 + db, w);
        }
      }
    }
  }
}

// The histogram cell of corner c of a LINEAR sample whose lower corner is
// cell (x0, (r0 L + g0) L + b0).
VOPT_HD uint32_t CornerCell(const LinearBins& l, int c, int colour_bins) {
  const int x = l.x0 + (c >> 3), r = l.r0 + ((c >> 2) & 1), g = l.g0 + ((c >> 1) & 1),
            b = l.b0 + (c & 1);
  return static_cast<uint32_t>(x * colour_bins + (r * l.levels + g) * l.levels + b);
}

// Sinks receive every counted sample: Count(x, y) under NEAREST binning,
// CountLinear under LINEAR.
struct NullSink {
  VOPT_HD void Count(int /*x*/, int /*y*/) {}
  VOPT_HD void CountLinear(const LinearBins& /*l*/) {}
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
  // LINEAR samples go straight to the target, one Add per weighted cell
  // (correct; the engines use LinearRunSink for them, which merges runs).
  VOPT_HD void CountLinear(const LinearBins& l) {
    Flush();
    ForEachCorner(l, [&](int c, uint32_t w) {
      target.Add(CornerCell(l, c, colour_bins), static_cast<Run>(w));
    });
  }
  VOPT_HD void Flush() {
    if (run != 0) target.Add(static_cast<uint32_t>(last), run);
    run = 0;
    last = -1;
  }
};

// LINEAR binning's sink: consecutive counted samples with the same lower
// corner (a run along the ray) add their 16 corner weights up in registers;
// Flush hands target.Add each non-zero sum. Acc holds at most
// kMaxRun * 2^24 (uint32_t: 255 samples a run; uint64_t: no practical limit).
template <class Target, class Acc>
struct LinearRunSink {
  static constexpr uint32_t kMaxRun = sizeof(Acc) >= 8 ? 0xffffffffu : 255u;
  Target target;
  int colour_bins;
  LinearBins corner{-1, 0, 0, 0, 0u, 0u, 0u, 0u, 0};
  uint32_t samples = 0;
  Acc sum[16] = {};
  VOPT_HD void Count(int x, int y) {  // NEAREST: one cell, weight 1
    Flush();
    target.Add(static_cast<uint32_t>(x * colour_bins + y), static_cast<Acc>(1));
  }
  VOPT_HD void CountLinear(const LinearBins& l) {
    if (l.x0 != corner.x0 || l.r0 != corner.r0 || l.g0 != corner.g0 || l.b0 != corner.b0 ||
        samples == kMaxRun) {
      Flush();
      corner = l;
    }
    ++samples;
    ForEachCorner(l, [&](int c, uint32_t w) { sum[c] += static_cast<Acc>(w); });
  }
  VOPT_HD void Flush() {
    if (samples == 0) return;
    for (int c = 0; c < 16; ++c) {
      if (sum[c] != 0) target.Add(CornerCell(corner, c, colour_bins), sum[c]);
      sum[c] = 0;
    }
    samples = 0;
    corner.x0 = -1;
  }
};

// Calls march(sink) with the binning's run-merging sink over `target`
// (LinearRunSink under LINEAR, RunLengthSink under NEAREST; Acc their run
// type), flushes it, and returns what march returned. The host engines'
// one choice of sink; the CUDA kernel makes it at compile time instead.
template <class Acc, class Target, class March>
auto WithCountingSink(const MarchParams& p, Target target, int colour_bins, March&& march) {
  if (p.linear_bins) {
    LinearRunSink<Target, Acc> sink{target, colour_bins};
    auto out = march(sink);
    sink.Flush();
    return out;
  }
  RunLengthSink<Target, Acc> sink{target, colour_bins};
  auto out = march(sink);
  sink.Flush();
  return out;
}

// docs/spec.md §3's sample offset u of pixel (i, j): 0.5, or under R2
// h = 2^31 + i 3242174889 + j 2447445414 (mod 2^32) and u = h 2^-32 in float.
VOPT_HD float SampleOffset(bool r2, int i, int j) {
  if (!r2) return 0.5f;
  const uint32_t h = 2147483648u + static_cast<uint32_t>(i) * 3242174889u +
                     static_cast<uint32_t>(j) * 2447445414u;
  return static_cast<float>(h) * 2.3283064365386963e-10f;  // 2^-32, exact
}

// The ray of pixel (i, j) with its sample offset.
VOPT_HD Ray PixelSampleRay(const CameraFrame& f, const MarchParams& p, int i, int j) {
  Ray r = PixelRay(f, i, j);
  r.offset = SampleOffset(p.r2_offset, i, j);
  return r;
}

// Number of k >= 0 with t0 + (k + u) * step < t1, evaluated in the same
// float arithmetic as the sample positions.
VOPT_HD int SampleCount(float t0, float t1, float step, float u = 0.5f) {
  int n = static_cast<int>(ceilf((t1 - t0) / step - u));
  if (n < 0) n = 0;
  while (n > 0 && !(t0 + (static_cast<float>(n - 1) + u) * step < t1)) --n;
  while (t0 + (static_cast<float>(n) + u) * step < t1) ++n;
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
  const float t = t0 + (static_cast<float>(k) + ray.offset) * p.step;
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
  RayOutcome out{in.r, in.g, in.b, in.a, 0u, 0u, in.depth};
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
    const float t = t0 + (static_cast<float>(k) + ray.offset) * p.step;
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
        int next = CeilToInt((exit - t0) / p.step - ray.offset);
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
      if constexpr (Contributes<Sink>) sink.Contribute(ValueBin(v, p.value_bins), weight);
    }
    if constexpr (Contributes<Sink>) {
      if (out.depth < 0.0f && ca >= 0.5f) out.depth = t;
    }
    const float br = p.colour_sample ? alpha * c.r : cr;
    const float bg = p.colour_sample ? alpha * c.g : cg;
    const float bb = p.colour_sample ? alpha * c.b : cb;
    if (p.linear_bins) {
      sink.CountLinear(MakeLinearBins(v, br, bg, bb, p.value_bins, p.colour_levels));
    } else {
      sink.Count(ValueBin(v, p.value_bins), ColourBin(br, bg, bb, p.colour_levels));
    }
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

// NEAREST and LINEAR sinks with a contribution run beside them: counted
// samples go to `inner`, visible samples' contributions to `run`
// (kernels/view_metrics.h's ContributionRun).
template <class Inner, class Run>
struct ContributingSink {
  Inner& inner;
  Run& run;
  VOPT_HD void Count(int x, int y) { inner.Count(x, y); }
  VOPT_HD void CountLinear(const LinearBins& l) { inner.CountLinear(l); }
  VOPT_HD void Contribute(int x, float weight) { run.Add(x, weight); }
};

template <class Sampler, class Sink>
VOPT_HD RayOutcome MarchRay(const MarchParams& p, const Sampler& sample, const Ray& ray,
                            Sink& sink) {
  const RayOutcome zero_state{0.0f, 0.0f, 0.0f, 0.0f, 0u, 0u, -1.0f};
  float t0, t1;
  const Vec3 zero{0.0f, 0.0f, 0.0f};
  if (!IntersectBox(ray, zero, p.box_hi, &t0, &t1)) return zero_state;
  const int n = SampleCount(t0, t1, p.step, ray.offset);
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
