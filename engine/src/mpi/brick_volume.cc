// A rank's resident brick: filling it (from a whole volume, or from owned
// nodes plus a ghost-layer exchange), validating it and describing it.
#include "mpi/detail/brick_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "mpi/detail/collectives.h"

namespace vopt::engine::mpi::detail {
namespace {

size_t At(const Box& layout, int i, int j, int k) {
  return static_cast<size_t>(i - layout.x0) +
         static_cast<size_t>(layout.nx) * (static_cast<size_t>(j - layout.y0) +
                                           static_cast<size_t>(layout.ny) * (k - layout.z0));
}

// Copies the nodes of `region` from src (laid out as src_box) into dst
// (laid out as dst_box), one x row at a time.
void CopyRegion(const float* src, const Box& src_box, float* dst, const Box& dst_box, const Box& region) {
  for (int k = region.z0; k < region.z0 + region.nz; ++k) {
    for (int j = region.y0; j < region.y0 + region.ny; ++j) {
      std::copy_n(src + At(src_box, region.x0, j, k), region.nx, dst + At(dst_box, region.x0, j, k));
    }
  }
}

std::string Node(int i, int j, int k) {
  return "(" + std::to_string(i) + "," + std::to_string(j) + "," + std::to_string(k) + ")";
}

}  // namespace

void CopyFromWhole(const Volume& whole, BrickVolume* out) {
  out->stored = NodesNeeded(out->grid, out->owned);
  out->data.assign(out->stored.count(), 0.0f);
  const Box whole_box{0, 0, 0, whole.nx, whole.ny, whole.nz};
  CopyRegion(whole.data.data(), whole_box, out->data.data(), out->stored, out->stored);
}

Status ExchangeGhosts(MPI_Comm comm, int rank, std::span<const float> owned_data, BrickVolume* out) {
  out->stored = NodesNeeded(out->grid, out->owned);
  out->data.assign(out->stored.count(), 0.0f);
  CopyRegion(owned_data.data(), out->owned, out->data.data(), out->stored, out->owned);
  const int ranks = static_cast<int>(out->boxes.size());
  std::vector<std::vector<float>> send(ranks), recv(ranks);
  std::vector<Box> recv_region(ranks);
  std::vector<MPI_Request> requests;
  constexpr int kGhostTag = 11;
  for (int q = 0; q < ranks; ++q) {
    if (q == rank) continue;
    recv_region[q] = Intersect(out->stored, out->boxes[q]);
    if (recv_region[q].count() != 0) {
      recv[q].resize(recv_region[q].count());
      requests.emplace_back();
      MPI_Irecv(recv[q].data(), static_cast<int>(recv[q].size()), MPI_FLOAT, q, kGhostTag, comm,
                &requests.back());
    }
    const Box give = Intersect(NodesNeeded(out->grid, out->boxes[q]), out->owned);
    if (give.count() != 0) {
      send[q].resize(give.count());
      CopyRegion(owned_data.data(), out->owned, send[q].data(), give, give);
      requests.emplace_back();
      MPI_Isend(send[q].data(), static_cast<int>(send[q].size()), MPI_FLOAT, q, kGhostTag, comm,
                &requests.back());
    }
  }
  MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  for (int q = 0; q < ranks; ++q) {
    if (recv[q].empty()) continue;
    CopyRegion(recv[q].data(), recv_region[q], out->data.data(), out->stored, recv_region[q]);
  }
  return Status::Ok();
}

Status Describe(MPI_Comm comm, NanPolicy nan_policy, BrickVolume* v) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const Box& o = v->owned;
  float lo = kInf, hi = -kInf;
  uint64_t nans = 0;
  Status local;
  for (int k = o.z0; k < o.z0 + o.nz && local.ok(); ++k) {
    for (int j = o.y0; j < o.y0 + o.ny && local.ok(); ++j) {
      const float* row = v->data.data() + At(v->stored, o.x0, j, k);
      for (int i = 0; i < o.nx; ++i) {
        const float x = row[i];
        if (std::isinf(x)) {
          local = InvalidArgument("volume value at node " + Node(o.x0 + i, j, k) + " is " +
                                  (x > 0 ? "+inf" : "-inf") +
                                  ": infinite values are refused under every NaN policy");
          break;
        }
        if (x != x) {
          if (nan_policy != NanPolicy::kEmpty) {
            local = InvalidArgument("volume value at node " + Node(o.x0 + i, j, k) +
                                    " is NaN: refused under nan policy reject (use nan policy "
                                    "empty to mark missing data)");
            break;
          }
          ++nans;
          continue;
        }
        lo = x < lo ? x : lo;
        hi = x > hi ? x : hi;
      }
    }
  }
  VOPT_RETURN_IF_ERROR(AgreeStatus(comm, local));
  MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_FLOAT, MPI_MIN, comm);
  MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_FLOAT, MPI_MAX, comm);
  MPI_Allreduce(MPI_IN_PLACE, &nans, 1, MPI_UINT64_T, MPI_SUM, comm);
  if (lo > hi) lo = hi = 0.0f;  // every node NaN: nothing is ever visible
  v->nx = v->grid.nx;
  v->ny = v->grid.ny;
  v->nz = v->grid.nz;
  v->sx = v->grid.sx;
  v->sy = v->grid.sy;
  v->sz = v->grid.sz;
  v->value_min = lo;
  v->value_max = hi;
  v->nan_nodes = nans;
  v->cells = CellsOf(v->grid, v->owned);

  // The global grid's skip bricks (DescribeVolume's: brick b covers cells
  // [b B, (b + 1) B)) that meet this rank's cells, each over the nodes of
  // its cells that are this rank's.
  BrickGrid& g = v->bricks;
  g.brick_size = BrickGrid::BrickSizeFor(v->nx, v->ny, v->nz);
  const int kB = g.brick_size;
  const CellBox& c = v->cells;
  if (c.empty()) {
    g.bnx = g.bny = g.bnz = 0;
  } else {
    v->bx0 = c.x0 / kB;
    v->by0 = c.y0 / kB;
    v->bz0 = c.z0 / kB;
    g.bnx = (c.x1 - 1) / kB - v->bx0 + 1;
    g.bny = (c.y1 - 1) / kB - v->by0 + 1;
    g.bnz = (c.z1 - 1) / kB - v->bz0 + 1;
  }
  g.min.assign(g.count(), kInf);
  g.max.assign(g.count(), -kInf);
  for (int bz = 0; bz < g.bnz; ++bz) {
    const int k0 = std::max((v->bz0 + bz) * kB, c.z0), k1 = std::min((v->bz0 + bz + 1) * kB, c.z1);
    for (int by = 0; by < g.bny; ++by) {
      const int j0 = std::max((v->by0 + by) * kB, c.y0), j1 = std::min((v->by0 + by + 1) * kB, c.y1);
      for (int bx = 0; bx < g.bnx; ++bx) {
        const int i0 = std::max((v->bx0 + bx) * kB, c.x0), i1 = std::min((v->bx0 + bx + 1) * kB, c.x1);
        float lo_b = kInf, hi_b = -kInf;
        for (int k = k0; k <= k1; ++k) {
          for (int j = j0; j <= j1; ++j) {
            const float* row = v->data.data() + At(v->stored, 0 + v->stored.x0, j, k);
            for (int i = i0; i <= i1; ++i) {
              const float x = row[i - v->stored.x0];
              lo_b = x < lo_b ? x : lo_b;  // NaN compares false: never taken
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
  v->device_bytes = v->data.size() * sizeof(float) + 2 * g.count() * sizeof(float);
  return Status::Ok();
}

}  // namespace vopt::engine::mpi::detail
