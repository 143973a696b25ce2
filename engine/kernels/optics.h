// docs/spec.md §3-4: trilinear sampling, the transfer function, opacity correction
// and the two bins of a counted sample.
#pragma once

#include <cstdint>
#include <cstring>

#include "hd.h"

namespace vopt::kernels {

// 16-byte aligned so that nvcc loads a table entry with one vector load.
struct alignas(16) Rgba {
  float r, g, b, a;
};

// A node-centred float volume, x fastest. NaN nodes mark missing data.
struct VolumeView {
  const float* data;
  int nx, ny, nz;
};

VOPT_HD float Lerp(float a, float b, float w) { return a + w * (b - a); }

// One axis of docs/spec.md §1's continuous index: clamp into the box, cell
// i0 = min(floor(g), n-2), weight g - i0.
VOPT_HD void CellAndWeight(float g, int n, int* i0, float* w) {
  g = ClampF(g, 0.0f, static_cast<float>(n - 1));
  int i = MinI(FloorNonNegative(g), n - 2);
  *i0 = i;
  *w = g - static_cast<float>(i);
}

// The trilinear blend of the cell whose node (i0, j0, k0) is at p, with
// row stride sy and slice stride sz, at weights (wx, wy, wz).
VOPT_HD float BlendCell(const float* p, size_t sy, size_t sz, float wx, float wy, float wz) {
  const size_t sx = 1;
  const float c00 = Lerp(p[0], p[sx], wx);
  const float c10 = Lerp(p[sy], p[sy + sx], wx);
  const float c01 = Lerp(p[sz], p[sz + sx], wx);
  const float c11 = Lerp(p[sz + sy], p[sz + sy + sx], wx);
  const float c0 = Lerp(c00, c10, wy);
  const float c1 = Lerp(c01, c11, wy);
  return Lerp(c0, c1, wz);
}

// Software trilinear at continuous index (gx, gy, gz). NaN when any of the
// eight nodes is NaN (IEEE propagation: NaN * 0 is NaN), which is how the
// EMPTY policy's masked samples are recognised.
VOPT_HD float SampleTrilinear(const VolumeView& v, float gx, float gy, float gz) {
  int i, j, k;
  float wx, wy, wz;
  CellAndWeight(gx, v.nx, &i, &wx);
  CellAndWeight(gy, v.ny, &j, &wy);
  CellAndWeight(gz, v.nz, &k, &wz);
  const size_t sy = static_cast<size_t>(v.nx), sz = static_cast<size_t>(v.nx) * static_cast<size_t>(v.ny);
  return BlendCell(v.data + i + j * sy + k * sz, sy, sz, wx, wy, wz);
}

// Normalised value v = clamp((value - lo) / (hi - lo), 0, 1), written as
// multiplies by factors precomputed on the host (MakeValueScale): inv =
// 1/(hi - lo), or 0 when hi == lo (v = 0 everywhere). pre is 1, or 2^64 when
// 1/(hi - lo) would overflow a float (a range narrower than ~2.9e-39): a
// power of two first leaves the rounded product as it was.
struct ValueScale {
  float lo = 0.0f;
  float pre = 1.0f;
  float inv = 0.0f;
};

VOPT_HD float NormaliseValue(float value, const ValueScale& s) {
  return ClampF((value - s.lo) * s.pre * s.inv, 0.0f, 1.0f);
}

inline ValueScale MakeValueScale(double lo, double hi) {
  ValueScale s;
  s.lo = static_cast<float>(lo);
  if (!(hi > lo)) return s;
  const double width = hi - lo;
  if (1.0 / width > 3.0e38) s.pre = 18446744073709551616.0f;  // 2^64
  s.inv = static_cast<float>(1.0 / (width * s.pre));
  return s;
}

// docs/spec.md §3 lookup at v in [0, 1] into a table of t >= 2 entries.
VOPT_HD Rgba LookupTf(const Rgba* table, int t, float v) {
  const float f = v * static_cast<float>(t - 1);
  const int m = MinI(FloorNonNegative(f), t - 2);
  const float w = f - static_cast<float>(m);
  const Rgba a = table[m];
  const Rgba b = table[m + 1];
  const float u = 1.0f - w;
  return {u * a.r + w * b.r, u * a.g + w * b.g, u * a.b + w * b.b, u * a.a + w * b.a};
}

VOPT_HD float BitsToFloat(uint32_t u) {
  float f;
  memcpy(&f, &u, sizeof f);
  return f;
}
VOPT_HD uint32_t FloatToBits(float f) {
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  return u;
}

// log2(x) for finite x > 0 using only +, -, *, / so that g++ and nvcc give
// the same bits (libm's and CUDA's logf differ in the last place).
VOPT_HD float PortableLog2(float x) {
  uint32_t bits = FloatToBits(x);
  int e = static_cast<int>((bits >> 23) & 0xff) - 127;
  if (e == -127) {  // subnormal: scale up by 2^23 first
    x = x * 8388608.0f;
    bits = FloatToBits(x);
    e = static_cast<int>((bits >> 23) & 0xff) - 127 - 23;
  }
  float m = BitsToFloat((bits & 0x007fffffu) | 0x3f800000u);  // [1, 2)
  if (m > 1.41421356f) {
    m = 0.5f * m;
    e += 1;
  }
  // log2(m) = (2 / ln 2) * atanh(t), t = (m - 1) / (m + 1), |t| <= 0.172.
  const float t = (m - 1.0f) / (m + 1.0f);
  const float t2 = t * t;
  const float series =
      t * (1.0f + t2 * (1.0f / 3.0f + t2 * (1.0f / 5.0f + t2 * (1.0f / 7.0f + t2 * (1.0f / 9.0f)))));
  return static_cast<float>(e) + 2.88539008f * series;
}

// 2^y for y <= 0 (enough for opacity correction), same rule as above.
VOPT_HD float PortableExp2(float y) {
  if (y < -126.0f) return 0.0f;
  const float n = floorf(y + 0.5f);
  const float f = y - n;  // [-0.5, 0.5]
  const float z = f * 0.693147181f;
  const float p =
      1.0f +
      z * (1.0f +
           z * (0.5f + z * (1.0f / 6.0f + z * (1.0f / 24.0f + z * (1.0f / 120.0f +
                                                                   z * (1.0f / 720.0f + z * (1.0f / 5040.0f)))))));
  const uint32_t scale = static_cast<uint32_t>(static_cast<int>(n) + 127) << 23;
  return p * BitsToFloat(scale);
}

// How the opacity-correction exponent e = step / min(spacing) is applied:
// common exponents get exact IEEE forms, the rest the portable power.
enum class ExponentForm : int { kOne = 0, kHalf = 1, kTwo = 2, kGeneral = 3 };

// docs/spec.md §3: alpha = 1 - (1 - min(1, rho * a))^e.
VOPT_HD float CorrectedOpacity(float a, float density, float e, ExponentForm form) {
  const float ac = MinF(1.0f, density * a);
  const float keep = 1.0f - ac;
  switch (form) {
    case ExponentForm::kOne:
      return ac;
    case ExponentForm::kHalf:
      return 1.0f - sqrtf(keep);
    case ExponentForm::kTwo:
      return 1.0f - keep * keep;
    default:
      if (keep <= 0.0f) return 1.0f;
      return 1.0f - PortableExp2(e * PortableLog2(keep));
  }
}

// Value bin x = min(Bx - 1, floor(v * Bx)).
VOPT_HD int ValueBin(float v, int bins) {
  return MinI(bins - 1, FloorNonNegative(v * static_cast<float>(bins)));
}

// One channel quantised to L levels: min(L - 1, floor(L * clamp(c, 0, 1))).
VOPT_HD int QuantiseChannel(float c, int levels) {
  return MinI(levels - 1, FloorNonNegative(static_cast<float>(levels) * ClampF(c, 0.0f, 1.0f)));
}

// Colour bin y = (q(r) * L + q(g)) * L + q(b).
VOPT_HD int ColourBin(float r, float g, float b, int levels) {
  return (QuantiseChannel(r, levels) * levels + QuantiseChannel(g, levels)) * levels +
         QuantiseChannel(b, levels);
}

}  // namespace vopt::kernels
