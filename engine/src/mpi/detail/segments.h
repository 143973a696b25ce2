// A rank's share of one ray: the samples t_k of the GLOBAL sample grid whose
// cell it owns. Cell indices are monotone along a ray (t_k, the position and
// the index are rounded monotone functions of k), so the samples of one
// axis-aligned box of cells are one run [k_begin, k_end): a convex brick is
// entered at most once.
#pragma once

#include <algorithm>
#include <cmath>

#include "kernels/march.h"
#include "mpi/detail/cells.h"

namespace vopt::engine::mpi::detail {

// The exact sampler over a rank's stored nodes: the cell and weights come
// from the GLOBAL index (kernels::CellAndWeight over the global grid, as the
// single engine computes them), the nodes from the local copy.
struct BrickSampler {
  const float* data;
  int gnx, gny, gnz;  // global grid
  int ox, oy, oz;     // global index of the first stored node
  size_t sy, sz;      // strides of the stored nodes

  float operator()(float gx, float gy, float gz) const {
    int i, j, k;
    float wx, wy, wz;
    kernels::CellAndWeight(gx, gnx, &i, &wx);
    kernels::CellAndWeight(gy, gny, &j, &wy);
    kernels::CellAndWeight(gz, gnz, &k, &wz);
    const float* p = data + static_cast<size_t>(i - ox) + static_cast<size_t>(j - oy) * sy +
                     static_cast<size_t>(k - oz) * sz;
    return kernels::BlendCell(p, sy, sz, wx, wy, wz);
  }
};

struct SampleCell {
  int i, j, k;
};

inline SampleCell CellOfSample(const kernels::MarchParams& p, const kernels::Ray& ray, float t0, int k) {
  const kernels::Vec3 g = kernels::SampleIndex(p, ray, t0, k);
  return {kernels::CellIndex(g.x, p.nx), kernels::CellIndex(g.y, p.ny), kernels::CellIndex(g.z, p.nz)};
}

// Samples [*k_begin, *k_end) of the ray (entering the global box at t0, n
// samples) whose cell lies in `cells`; false when there are none. The run
// is found from the ray's t range through the box grown by one cell (a
// superset: every owned sample lies in it whatever the rounding), then
// trimmed at both ends by the exact ownership test.
inline bool FindSegment(const kernels::MarchParams& p, const kernels::Ray& ray, float t0, int n,
                        const CellBox& cells, int* k_begin, int* k_end) {
  if (cells.empty() || n == 0) return false;
  const kernels::Vec3 lo{static_cast<float>(cells.x0 - 1) * p.spacing.x,
                         static_cast<float>(cells.y0 - 1) * p.spacing.y,
                         static_cast<float>(cells.z0 - 1) * p.spacing.z};
  const kernels::Vec3 hi{static_cast<float>(cells.x1 + 1) * p.spacing.x,
                         static_cast<float>(cells.y1 + 1) * p.spacing.y,
                         static_cast<float>(cells.z1 + 1) * p.spacing.z};
  float ta, tb;
  if (!kernels::IntersectBox(ray, lo, hi, &ta, &tb)) return false;
  const double first = std::floor((static_cast<double>(ta) - t0) / p.step - ray.offset) - 1.0;
  const double last = std::ceil((static_cast<double>(tb) - t0) / p.step) + 1.0;
  int kb = static_cast<int>(std::clamp(first, 0.0, static_cast<double>(n)));
  int ke = static_cast<int>(std::clamp(last, 0.0, static_cast<double>(n)));
  auto owned = [&](int k) {
    const SampleCell c = CellOfSample(p, ray, t0, k);
    return cells.Contains(c.i, c.j, c.k);
  };
  while (kb < ke && !owned(kb)) ++kb;
  while (ke > kb && !owned(ke - 1)) --ke;
  *k_begin = kb;
  *k_end = ke;
  return kb < ke;
}

}  // namespace vopt::engine::mpi::detail
