// Host/device qualifiers so the one definition of docs/spec.md compiles under g++
// (CPU engine) and nvcc (CUDA engine).
#pragma once

#include <cmath>

#if defined(__CUDACC__)
#define VOPT_HD __host__ __device__ __forceinline__
#elif defined(__GNUC__)
// The CPU engine's hot loop is these functions; g++ otherwise keeps some
// (the opacity switch) out of line.
#define VOPT_HD inline __attribute__((always_inline))
#else
#define VOPT_HD inline
#endif

namespace vopt::kernels {

struct Vec3 {
  float x, y, z;
};

VOPT_HD Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
VOPT_HD Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
VOPT_HD Vec3 operator*(float s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
VOPT_HD float Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
VOPT_HD Vec3 Normalize(Vec3 a) {
  // sqrt and division are correctly rounded on both compilers (no fast math),
  // so this is bit-equal between engines.
  float inv_len = 1.0f / sqrtf(Dot(a, a));
  return inv_len * a;
}
VOPT_HD float MinF(float a, float b) { return a < b ? a : b; }
VOPT_HD float MaxF(float a, float b) { return a > b ? a : b; }
VOPT_HD float ClampF(float v, float lo, float hi) { return MinF(MaxF(v, lo), hi); }
// floor for x >= 0 (every caller clamps first): a plain truncation, which
// x86-64's baseline SSE2 does in one instruction where floorf is a libm call.
VOPT_HD int FloorNonNegative(float x) { return static_cast<int>(x); }
VOPT_HD int MinI(int a, int b) { return a < b ? a : b; }
VOPT_HD int MaxI(int a, int b) { return a > b ? a : b; }

}  // namespace vopt::kernels
