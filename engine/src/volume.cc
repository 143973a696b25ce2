#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

std::string Dims(const Volume& v) {
  return std::to_string(v.nx) + "x" + std::to_string(v.ny) + "x" + std::to_string(v.nz);
}

}  // namespace

Status ValidateVolume(const Volume& v, NanPolicy nan_policy) {
  if (v.nx < 2 || v.ny < 2 || v.nz < 2) {
    return InvalidArgument("volume dims " + Dims(v) + " invalid: every dimension must be >= 2");
  }
  size_t count = 0;
  if (__builtin_mul_overflow(static_cast<size_t>(v.nx), static_cast<size_t>(v.ny), &count) ||
      __builtin_mul_overflow(count, static_cast<size_t>(v.nz), &count)) {
    return InvalidArgument("volume dims " + Dims(v) + " invalid: voxel count overflows");
  }
  if (v.data.size() != count) {
    return InvalidArgument("volume dims " + Dims(v) + " need " + std::to_string(count) +
                           " values but " + std::to_string(v.data.size()) + " were given");
  }
  for (float s : {v.sx, v.sy, v.sz}) {
    if (!(std::isfinite(s) && s > 0.0f)) {
      return InvalidArgument("volume spacing " + std::to_string(v.sx) + "," +
                             std::to_string(v.sy) + "," + std::to_string(v.sz) +
                             " invalid: every spacing must be finite and > 0");
    }
  }
  for (size_t idx = 0; idx < count; ++idx) {
    const float x = v.data[idx];
    if (std::isfinite(x)) continue;
    const size_t i = idx % v.nx, j = (idx / v.nx) % v.ny, k = idx / (static_cast<size_t>(v.nx) * v.ny);
    const std::string where = "(" + std::to_string(i) + "," + std::to_string(j) + "," +
                              std::to_string(k) + ")";
    if (std::isinf(x)) {
      return InvalidArgument("volume value at node " + where + " is " + (x > 0 ? "+inf" : "-inf") +
                             ": infinite values are refused under every NaN policy");
    }
    if (nan_policy == NanPolicy::kReject) {
      return InvalidArgument("volume value at node " + where +
                             " is NaN: refused under nan policy reject (use nan policy empty to "
                             "mark missing data)");
    }
  }
  return Status::Ok();
}

void DescribeVolume(const Volume& v, ResidentVolume* out) {
  out->nx = v.nx;
  out->ny = v.ny;
  out->nz = v.nz;
  out->sx = v.sx;
  out->sy = v.sy;
  out->sz = v.sz;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float lo = kInf, hi = -kInf;
  uint64_t nans = 0;
  for (float x : v.data) {
    if (x != x) {
      ++nans;
      continue;
    }
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  if (lo > hi) lo = hi = 0.0f;  // every node NaN: nothing is ever visible
  out->value_min = lo;
  out->value_max = hi;
  out->nan_nodes = nans;

  // Brick (bx, by, bz) covers cells [b*B, (b+1)*B) and so nodes
  // [b*B, min((b+1)*B, n-1)] on each axis.
  BrickGrid& g = out->bricks;
  g.brick_size = BrickGrid::BrickSizeFor(v.nx, v.ny, v.nz);
  const int kB = g.brick_size;
  g.bnx = (v.nx - 2) / kB + 1;
  g.bny = (v.ny - 2) / kB + 1;
  g.bnz = (v.nz - 2) / kB + 1;
  g.min.assign(g.count(), kInf);
  g.max.assign(g.count(), -kInf);
  // Brick by brick over its node range, so each node is read about
  // (1 + 1/B)^3 times in unit-stride rows.
  const size_t sy = v.nx, sz = static_cast<size_t>(v.nx) * v.ny;
  for (int bz = 0; bz < g.bnz; ++bz) {
    const int k0 = bz * kB, k1 = std::min(k0 + kB, v.nz - 1);
    for (int by = 0; by < g.bny; ++by) {
      const int j0 = by * kB, j1 = std::min(j0 + kB, v.ny - 1);
      for (int bx = 0; bx < g.bnx; ++bx) {
        const int i0 = bx * kB, i1 = std::min(i0 + kB, v.nx - 1);
        float lo_b = kInf, hi_b = -kInf;
        for (int k = k0; k <= k1; ++k) {
          for (int j = j0; j <= j1; ++j) {
            const float* row = v.data.data() + j * sy + k * sz;
            for (int i = i0; i <= i1; ++i) {
              const float x = row[i];
              // NaN compares false both ways and so never moves lo or hi.
              lo_b = x < lo_b ? x : lo_b;
              hi_b = x > hi_b ? x : hi_b;
            }
          }
        }
        const size_t b = (static_cast<size_t>(bz) * g.bny + by) * g.bnx + bx;
        g.min[b] = lo_b;
        g.max[b] = hi_b;
      }
    }
  }
}

}  // namespace vopt::engine
