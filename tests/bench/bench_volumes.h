// Benchmark volumes shared by gpu_bench and launch_model: a synthetic float
// field and trilinear upsampling of a real volume, built in parallel.
#pragma once

#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include "vopt/engine/types.h"

namespace vopt::bench {

using engine::Volume;

template <class F>
void ParallelFor(int n, F&& f) {
  const int t = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (int w = 0; w < t; ++w) {
    pool.emplace_back([&, w] {
      for (int k = w; k < n; k += t) f(k);
    });
  }
  for (auto& th : pool) th.join();
}

// A smooth field: separable Gaussian blobs plus a low-amplitude wave, so
// generating 1024^3 takes seconds (per-axis tables, products per voxel).
inline Volume Synthetic(int n) {
  Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.resize(v.voxel_count());
  struct Blob {
    double cx, cy, cz, width, amp;
  };
  const Blob blobs[] = {{0.35, 0.45, 0.5, 0.16, 1.0}, {0.65, 0.55, 0.4, 0.11, 0.8},
                        {0.5, 0.3, 0.7, 0.08, 0.6},   {0.55, 0.7, 0.55, 0.2, 0.4}};
  const int nb = 4;
  std::vector<double> tab(static_cast<size_t>(nb) * 3 * n), wave(3 * static_cast<size_t>(n));
  for (int b = 0; b < nb; ++b) {
    for (int i = 0; i < n; ++i) {
      const double x = static_cast<double>(i) / (n - 1);
      const double c[3] = {blobs[b].cx, blobs[b].cy, blobs[b].cz};
      for (int a = 0; a < 3; ++a) {
        const double d = (x - c[a]) / blobs[b].width;
        tab[(static_cast<size_t>(b) * 3 + a) * n + i] = std::exp(-0.5 * d * d);
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    const double x = static_cast<double>(i) / (n - 1);
    for (int a = 0; a < 3; ++a) wave[a * static_cast<size_t>(n) + i] = std::sin((7.0 + 2 * a) * x);
  }
  ParallelFor(n, [&](int k) {
    for (int j = 0; j < n; ++j) {
      float* row = v.data.data() + (static_cast<size_t>(k) * n + j) * n;
      for (int i = 0; i < n; ++i) {
        double f = 0.0;
        for (int b = 0; b < nb; ++b) {
          f += blobs[b].amp * tab[(b * 3 + 0) * static_cast<size_t>(n) + i] *
               tab[(b * 3 + 1) * static_cast<size_t>(n) + j] * tab[(b * 3 + 2) * static_cast<size_t>(n) + k];
        }
        f += 0.05 * wave[i] * wave[n + j] * wave[2 * static_cast<size_t>(n) + k];
        row[i] = static_cast<float>(f);
      }
    }
  });
  return v;
}

// Trilinear upsampling of a real volume to n^3 (node-centred).
inline Volume Upsample(const Volume& src, int n) {
  Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.resize(v.voxel_count());
  auto at = [&](int i, int j, int k) {
    return src.data[i + static_cast<size_t>(src.nx) * (j + static_cast<size_t>(src.ny) * k)];
  };
  ParallelFor(n, [&](int k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double g[3] = {static_cast<double>(i) * (src.nx - 1) / (n - 1),
                             static_cast<double>(j) * (src.ny - 1) / (n - 1),
                             static_cast<double>(k) * (src.nz - 1) / (n - 1)};
        const int dims[3] = {src.nx, src.ny, src.nz};
        int c[3];
        double w[3];
        for (int a = 0; a < 3; ++a) {
          c[a] = std::min(static_cast<int>(g[a]), dims[a] - 2);
          w[a] = g[a] - c[a];
        }
        double f = 0.0;
        for (int dz = 0; dz < 2; ++dz)
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx)
              f += (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) * (dz ? w[2] : 1 - w[2]) *
                   at(c[0] + dx, c[1] + dy, c[2] + dz);
        v.data[i + static_cast<size_t>(n) * (j + static_cast<size_t>(n) * k)] = static_cast<float>(f);
      }
    }
  });
  return v;
}

}  // namespace vopt::bench
