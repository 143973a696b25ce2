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
  constexpr int kB = BrickGrid::kBrickSize;
  BrickGrid& g = out->bricks;
  g.bnx = (v.nx - 2) / kB + 1;
  g.bny = (v.ny - 2) / kB + 1;
  g.bnz = (v.nz - 2) / kB + 1;
  g.min.assign(g.count(), kInf);
  g.max.assign(g.count(), -kInf);
  const size_t sy = v.nx, sz = static_cast<size_t>(v.nx) * v.ny;
  for (int k = 0; k < v.nz; ++k) {
    // A node on a brick face belongs to both bricks beside it.
    const int bz0 = std::min(k / kB, g.bnz - 1), bz1 = (k % kB == 0 && k > 0) ? k / kB - 1 : bz0;
    for (int j = 0; j < v.ny; ++j) {
      const int by0 = std::min(j / kB, g.bny - 1), by1 = (j % kB == 0 && j > 0) ? j / kB - 1 : by0;
      const float* row = v.data.data() + j * sy + k * sz;
      for (int i = 0; i < v.nx; ++i) {
        const float x = row[i];
        if (x != x) continue;
        const int bx0 = std::min(i / kB, g.bnx - 1), bx1 = (i % kB == 0 && i > 0) ? i / kB - 1 : bx0;
        for (int bz : {bz0, bz1}) {
          for (int by : {by0, by1}) {
            for (int bx : {bx0, bx1}) {
              const size_t b = (static_cast<size_t>(bz) * g.bny + by) * g.bnx + bx;
              g.min[b] = std::min(g.min[b], x);
              g.max[b] = std::max(g.max[b], x);
            }
          }
        }
      }
    }
  }
}

}  // namespace vopt::engine
