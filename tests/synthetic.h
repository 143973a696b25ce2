// Synthetic volumes for tests and benchmarks.
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <random>

#include "vopt/engine/types.h"

namespace vopt::testing {

struct Blob {
  double x, y, z, r, h;  // centre (box fractions), radius, height
};

// The sum of Gaussian blobs over an n^3 box, node (i, j, k) at (i, j, k) / (n - 1).
inline engine::Volume SumOfBlobs(int n, std::initializer_list<Blob> blobs, float spacing = 1.0f) {
  engine::Volume v;
  v.nx = v.ny = v.nz = n;
  v.sx = v.sy = v.sz = spacing;
  v.data.resize(v.voxel_count());
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double x = double(i) / (n - 1), y = double(j) / (n - 1), z = double(k) / (n - 1);
        double f = 0;
        for (const auto& b : blobs) {
          const double d2 = (x - b.x) * (x - b.x) + (y - b.y) * (y - b.y) + (z - b.z) * (z - b.z);
          f += b.h * std::exp(-d2 / (2 * b.r * b.r));
        }
        v.data[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] = static_cast<float>(f);
      }
    }
  }
  return v;
}

// A few Gaussian blobs of different heights in an otherwise empty box: a
// smooth field with one dominant structure and empty space around it.
inline engine::Volume MakeBlobs(int n, float spacing = 1.0f) {
  return SumOfBlobs(n, {{0.35, 0.4, 0.5, 0.12, 1.0}, {0.65, 0.6, 0.45, 0.08, 0.7}, {0.5, 0.3, 0.7, 0.06, 0.5}},
                    spacing);
}

// A noisy multimodal field: sum of sines plus uniform noise.
inline engine::Volume MakeNoisy(int n, uint64_t seed = 1) {
  engine::Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.resize(v.voxel_count());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> noise(-0.15f, 0.15f);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double x = double(i) / (n - 1), y = double(j) / (n - 1), z = double(k) / (n - 1);
        const double f = std::sin(7 * x) * std::cos(5 * y) + 0.5 * std::sin(11 * z + 3 * x);
        v.data[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] =
            static_cast<float>(f) + noise(rng);
      }
  return v;
}

// Nodes with x index below mask_below set to NaN (missing data).
inline void MaskBelowX(engine::Volume* v, int mask_below) {
  for (int k = 0; k < v->nz; ++k)
    for (int j = 0; j < v->ny; ++j)
      for (int i = 0; i < std::min(mask_below, v->nx); ++i)
        v->data[i + static_cast<size_t>(v->nx) * (j + static_cast<size_t>(v->ny) * k)] = std::nanf("");
}

// Two Gaussian blobs orbiting the box's vertical axis: at `step` they have
// turned step * deg_per_step degrees about +y (the steering benchmark's
// field). The second is smaller and higher, so no view is exactly
// symmetric, but the front and back views are close in MI.
inline engine::Volume MakeOrbitingBlobs(int n, int step, double deg_per_step = 36.0) {
  const double a = step * deg_per_step * 3.14159265358979323846 / 180.0;
  return SumOfBlobs(n, {{0.5 + 0.25 * std::cos(a), 0.45, 0.5 + 0.25 * std::sin(a), 0.11, 1.0},
                        {0.5 - 0.25 * std::cos(a), 0.58, 0.5 - 0.25 * std::sin(a), 0.08, 0.8}});
}

// Two Gaussian blobs alone (no background) turning rigidly about the box's
// vertical axis: at step 0 the line between them runs along x, both at the
// same height and of the same radius, at the centre +- 0.25 along the x axis
// turned step * deg_per_step degrees about +y (a point at angle a in the
// xz-plane, x = cos a, z = sin a, is seen head-on from yaw theta =
// atan2(x, z) = 90 deg - a, so the field's views turn by -deg_per_step in
// theta a step). Heights 1.0 and 0.8, so the two ends differ.
inline engine::Volume MakeRigidBlobs(int n, int step, double deg_per_step = 36.0) {
  const double a = step * deg_per_step * 3.14159265358979323846 / 180.0;
  return SumOfBlobs(n, {{0.5 + 0.25 * std::cos(a), 0.5, 0.5 + 0.25 * std::sin(a), 0.1, 1.0},
                        {0.5 - 0.25 * std::cos(a), 0.5, 0.5 - 0.25 * std::sin(a), 0.1, 0.8}});
}

}  // namespace vopt::testing
