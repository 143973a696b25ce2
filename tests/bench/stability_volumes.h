// The stability benchmark's volumes (tests/bench/stability_bench.cc and
// tests/stress/stability_test.cc): synthetic fields chosen to separate what
// the data prefer from what the sampling grid prefers, and a rigid rotation
// of any volume about +y (trilinear resampling onto the same grid).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <functional>

#include "bench_volumes.h"
#include "synthetic.h"
#include "vopt/engine/types.h"

namespace vopt::bench {

// An n^3 unit-spacing volume whose node (i, j, k) holds f(x, y, z), the
// node's position as box fractions in [0, 1] (rows in parallel).
inline engine::Volume FieldOf(int n, const std::function<double(double, double, double)>& f) {
  engine::Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.resize(v.voxel_count());
  ParallelFor(n, [&](int k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        v.data[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] =
            static_cast<float>(f(double(i) / (n - 1), double(j) / (n - 1), double(k) / (n - 1)));
  });
  return v;
}

// Two Gaussian blobs of unequal size and height whose centres lie on one
// line along x (through the box centre), nothing else: the rigid two-blob
// field. Its structure is aligned with the grid.
inline engine::Volume RigidTwoBlobs(int n) {
  return testing::SumOfBlobs(n, {{0.27, 0.5, 0.5, 0.10, 1.0}, {0.73, 0.5, 0.5, 0.07, 0.8}});
}

// The same two blobs with their line along x moved off the box's centre
// line (to y = 0.53, z = 0.46, about 2 voxels at 64^3): still aligned with
// the grid, but no longer mirror-symmetric about the box's centre planes, so
// an axis view's image has no mirrored pixel pairs seeing the same samples.
inline engine::Volume RigidTwoBlobsOffCentre(int n) {
  return testing::SumOfBlobs(n, {{0.27, 0.53, 0.46, 0.10, 1.0}, {0.73, 0.53, 0.46, 0.07, 0.8}});
}

// Two wider blobs (offset in x and y) over a visible smooth background
// (a level of 0.3 with a gentle gradient along y and z): every ray sees
// the background, so the histogram is dense.
inline engine::Volume TwoBlobsBackground(int n) {
  return FieldOf(n, [](double x, double y, double z) {
    auto g = [](double d2, double r) { return std::exp(-d2 / (2 * r * r)); };
    const double a = (x - 0.3) * (x - 0.3) + (y - 0.45) * (y - 0.45) + (z - 0.5) * (z - 0.5);
    const double b = (x - 0.7) * (x - 0.7) + (y - 0.58) * (y - 0.58) + (z - 0.5) * (z - 0.5);
    return 0.3 + 0.08 * y - 0.05 * z + g(a, 0.14) + 0.75 * g(b, 0.10);
  });
}

// A ring (Gaussian tube about a circle of radius 0.28) in the xz-plane
// around the box's vertical axis: symmetric about +y, so every yaw is
// equally good to the data.
inline engine::Volume Torus(int n) {
  return FieldOf(n, [](double x, double y, double z) {
    const double rho = std::hypot(x - 0.5, z - 0.5) - 0.28, h = y - 0.5;
    return std::exp(-(rho * rho + h * h) / (2 * 0.07 * 0.07));
  });
}

// Concentric spherical shells (Gaussian profiles at radii 0.12, 0.25, 0.38
// of heights 1, 0.7, 0.5): isotropic, so no view is better than another to
// the data; whatever the metric prefers is the sampling's.
inline engine::Volume Shells(int n) {
  return FieldOf(n, [](double x, double y, double z) {
    const double r = std::sqrt((x - 0.5) * (x - 0.5) + (y - 0.5) * (y - 0.5) + (z - 0.5) * (z - 0.5));
    auto shell = [r](double at, double h) { return h * std::exp(-(r - at) * (r - at) / (2 * 0.035 * 0.035)); };
    return shell(0.12, 1.0) + shell(0.25, 0.7) + shell(0.38, 0.5);
  });
}

// A smooth field whose features are aligned with no voxel axis or plane: an
// elongated Gaussian (a tube of radius 0.08, length scale 0.25) along the
// direction (1, 0.55, 0.35) through the centre, and a smaller blob off it.
inline engine::Volume Tilted(int n) {
  return FieldOf(n, [](double x, double y, double z) {
    const double norm = std::sqrt(1 + 0.55 * 0.55 + 0.35 * 0.35);
    const double a[3] = {1 / norm, 0.55 / norm, 0.35 / norm};
    const double d[3] = {x - 0.5, y - 0.5, z - 0.5};
    const double along = d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    const double across2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - along * along;
    const double b2 = (x - 0.35) * (x - 0.35) + (y - 0.68) * (y - 0.68) + (z - 0.7) * (z - 0.7);
    return std::exp(-across2 / (2 * 0.08 * 0.08) - along * along / (2 * 0.25 * 0.25)) +
           0.6 * std::exp(-b2 / (2 * 0.06 * 0.06));
  });
}

// `src` turned by `deg` degrees about +y through the box centre (right-handed:
// +z turns towards +x, so the view (theta, phi) of src becomes the view
// (theta + deg, phi) of the result), resampled trilinearly onto the same
// grid and spacing; nodes whose source point lies outside the box are 0.
inline engine::Volume RotateAboutY(const engine::Volume& src, double deg) {
  engine::Volume v = src;
  const double a = deg * 3.14159265358979323846 / 180.0, c = std::cos(a), s = std::sin(a);
  const double sp[3] = {src.sx, src.sy, src.sz};
  const int dims[3] = {src.nx, src.ny, src.nz};
  double mid[3];
  for (int q = 0; q < 3; ++q) mid[q] = 0.5 * (dims[q] - 1) * sp[q];
  auto at = [&](int i, int j, int k) {
    return static_cast<double>(src.data[i + static_cast<size_t>(src.nx) * (j + static_cast<size_t>(src.ny) * k)]);
  };
  ParallelFor(src.nz, [&](int k) {
    for (int j = 0; j < src.ny; ++j) {
      for (int i = 0; i < src.nx; ++i) {
        // World offset from the centre, turned back by -deg: the source point.
        const double px = i * sp[0] - mid[0], pz = k * sp[2] - mid[2];
        const double w[3] = {c * px - s * pz + mid[0], j * sp[1], s * px + c * pz + mid[2]};
        double f = 0.0;
        int i0[3];
        double t[3];
        bool inside = true;
        for (int q = 0; q < 3 && inside; ++q) {
          const double g = w[q] / sp[q];
          inside = g >= -1e-9 && g <= dims[q] - 1 + 1e-9;
          i0[q] = std::clamp(static_cast<int>(std::floor(g)), 0, dims[q] - 2);
          t[q] = std::clamp(g - i0[q], 0.0, 1.0);
        }
        if (inside) {
          for (int dz = 0; dz < 2; ++dz)
            for (int dy = 0; dy < 2; ++dy)
              for (int dx = 0; dx < 2; ++dx)
                f += (dx ? t[0] : 1 - t[0]) * (dy ? t[1] : 1 - t[1]) * (dz ? t[2] : 1 - t[2]) *
                     at(i0[0] + dx, i0[1] + dy, i0[2] + dz);
        }
        v.data[i + static_cast<size_t>(src.nx) * (j + static_cast<size_t>(src.ny) * k)] = static_cast<float>(f);
      }
    }
  });
  return v;
}

}  // namespace vopt::bench
