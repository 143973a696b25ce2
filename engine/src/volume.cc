#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "vopt/engine/metric.h"

namespace vopt::engine {
namespace {

std::string Dims(const Volume& v) {
  return std::to_string(v.nx) + "x" + std::to_string(v.ny) + "x" + std::to_string(v.nz);
}

// Runs body(chunk, begin, end) over [0, n) split into chunks, one thread
// each: a 1024^3 timestep is scanned three times on upload.
template <class Body>
void RunChunks(int chunks, size_t n, Body&& body) {
  if (chunks <= 1) {
    body(0, size_t{0}, n);
    return;
  }
  std::vector<std::thread> pool;
  for (int c = 0; c < chunks; ++c) {
    pool.emplace_back([&, c] { body(c, n * c / chunks, n * (c + 1) / chunks); });
  }
  for (auto& t : pool) t.join();
}

// One chunk per hardware thread (at most kMaxChunks) for volumes of more than
// 4 M voxels, else one.
constexpr int kMaxChunks = 64;
int ChunksFor(size_t voxels) {
  if (voxels < (size_t{1} << 22)) return 1;
  return std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, kMaxChunks);
}

}  // namespace

Status ValidateVolume(const Volume& v, NanPolicy nan_policy) {
  if (v.nx < 2 || v.ny < 2 || v.nz < 2) {
    return InvalidArgument("volume dims " + Dims(v) + " invalid: every dimension must be >= 2");
  }
  size_t count = 0;
  if (__builtin_mul_overflow(static_cast<size_t>(v.nx), static_cast<size_t>(v.ny), &count) ||
      __builtin_mul_overflow(count, static_cast<size_t>(v.nz), &count)) {
    // Named in full: three int dims multiply to at most 93 bits.
    std::string n;
    for (unsigned __int128 x = static_cast<unsigned __int128>(v.nx) * v.ny * v.nz; x != 0; x /= 10) {
      n.insert(n.begin(), static_cast<char>('0' + static_cast<int>(x % 10)));
    }
    return InvalidArgument("volume dims " + Dims(v) + " invalid: the voxel count " + n +
                           " overflows 64 bits");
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
  // The first node that is not finite (NaN allowed under EMPTY), found in
  // parallel; the lowest index wins so the message does not depend on timing.
  const bool nan_ok = nan_policy == NanPolicy::kEmpty;
  std::vector<size_t> first(kMaxChunks, count);
  RunChunks(ChunksFor(count), count, [&](int c, size_t begin, size_t end) {
    for (size_t idx = begin; idx < end; ++idx) {
      const float x = v.data[idx];
      if (!std::isfinite(x) && !(nan_ok && x != x)) {
        first[c] = idx;
        return;
      }
    }
  });
  const size_t bad = *std::min_element(first.begin(), first.end());
  if (bad < count) {
    const size_t idx = bad;
    const float x = v.data[idx];
    const size_t i = idx % v.nx, j = (idx / v.nx) % v.ny, k = idx / (static_cast<size_t>(v.nx) * v.ny);
    const std::string where = "(" + std::to_string(i) + "," + std::to_string(j) + "," +
                              std::to_string(k) + ")";
    if (std::isinf(x)) {
      return InvalidArgument("volume value at node " + where + " is " + (x > 0 ? "+inf" : "-inf") +
                             " (or, in f64 data, beyond float's range of +-3.4e38): infinite values are "
                             "refused under every NaN policy");
    }
    return InvalidArgument("volume value at node " + where +
                           " is NaN: refused under nan policy reject (use nan policy empty to "
                           "mark missing data)");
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
  std::vector<float> lo_c(kMaxChunks, kInf), hi_c(kMaxChunks, -kInf);
  std::vector<uint64_t> nan_c(kMaxChunks, 0);
  RunChunks(ChunksFor(v.data.size()), v.data.size(), [&](int c, size_t begin, size_t end) {
    float lo_l = kInf, hi_l = -kInf;
    uint64_t nans_l = 0;
    for (size_t idx = begin; idx < end; ++idx) {
      const float x = v.data[idx];
      nans_l += x != x;
      lo_l = x < lo_l ? x : lo_l;  // NaN compares false: never taken
      hi_l = x > hi_l ? x : hi_l;
    }
    lo_c[c] = lo_l;
    hi_c[c] = hi_l;
    nan_c[c] = nans_l;
  });
  const float lo_init = *std::min_element(lo_c.begin(), lo_c.end());
  const float hi_init = *std::max_element(hi_c.begin(), hi_c.end());
  float lo = lo_init, hi = hi_init;
  uint64_t nans = 0;
  for (uint64_t n : nan_c) nans += n;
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
  // Slabs of bricks in parallel; each brick is written by one thread.
  RunChunks(std::min(ChunksFor(v.data.size()), g.bnz), static_cast<size_t>(g.bnz),
            [&](int, size_t begin, size_t end) {
  for (int bz = static_cast<int>(begin); bz < static_cast<int>(end); ++bz) {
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
  });
}

}  // namespace vopt::engine
