// Shared by the MPI tests: the rank, small configurations, the
// decompositions every suite runs over, and a gtest main that initialises
// MPI and prints only rank 0's output (every rank still asserts; mpirun's
// status is the worst rank's).
#pragma once

#include <gtest/gtest.h>
#include <mpi.h>

#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "vopt/engine/metric.h"
#include "vopt/engine/mpi.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/types.h"

namespace vopt::testing {

inline int MpiRank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
inline int MpiSize() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

inline engine::mpi::GlobalGrid GridOf(const engine::Volume& v) {
  return {v.nx, v.ny, v.nz, v.sx, v.sy, v.sz};
}

// A small view: 64 value bins, L = 8, a small image.
inline engine::ViewConfig SmallConfig(int width = 24, int height = 20) {
  engine::ViewConfig c;
  c.camera.width = width;
  c.camera.height = height;
  c.metric.value_bins = 64;
  c.metric.colour_levels = 8;
  auto tf = engine::BuildTransferFunction(engine::DefaultTransferFunctionSpec());
  c.tf = *tf;
  return c;
}

inline bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A short search: a small scan, two starts, a small budget.
inline engine::OptimiserOptions SmallSearch() {
  return {.coarse_views = 24, .plane_views = 8, .starts = 2, .max_evals = 30, .evals_per_start = 12,
          .polish_evals = 6};
}

struct NamedDecomposition {
  std::string name;
  std::vector<engine::mpi::Box> boxes;
};

// Strictly increasing cuts 0 = c_0 < ... < c_p = n, skewed towards 0
// (uneven sizes), or even where the skew would repeat a cut.
inline std::vector<int> SkewedCuts(int n, int p) {
  std::vector<int> c(p + 1);
  for (int i = 0; i <= p; ++i) {
    const double f = static_cast<double>(i) / p;
    c[i] = static_cast<int>(n * f * f * 0.5 + n * f * 0.5);
  }
  c[p] = n;
  for (int i = 1; i <= p; ++i) {
    if (c[i] <= c[i - 1]) return {};
  }
  return c;
}

// Every decomposition of the grid over `ranks` the suites check: even and
// uneven grids, slabs with a one-node brick at the front and a brick on the
// far face that owns no cell (no ray enters it), and a decomposition that is
// no grid product.
inline std::vector<NamedDecomposition> Decompositions(const engine::mpi::GlobalGrid& g, int ranks) {
  using engine::mpi::Box;
  std::vector<NamedDecomposition> out;
  int dims[3] = {0, 0, 0};
  MPI_Dims_create(ranks, 3, dims);
  out.push_back({"even", *engine::mpi::EvenDecomposition(g, dims[0], dims[1], dims[2])});
  if (ranks == 1) return out;
  const int n[3] = {g.nx, g.ny, g.nz};
  std::vector<int> cuts[3];
  bool ok = true;
  for (int a = 0; a < 3; ++a) {
    cuts[a] = SkewedCuts(n[a], dims[a]);
    ok = ok && !cuts[a].empty();
  }
  if (ok) out.push_back({"uneven", *engine::mpi::GridDecomposition(g, cuts[0], cuts[1], cuts[2])});
  // Slabs in x: [0,1) one node thick, the middle even, [nx-1, nx) no cell.
  std::vector<Box> slabs;
  std::vector<int> xc = {0};
  if (ranks >= 3) {
    xc.push_back(1);
    for (int i = 1; i < ranks - 1; ++i) xc.push_back(1 + (g.nx - 2) * i / (ranks - 2));
    xc.back() = g.nx - 1;
  } else {
    xc.push_back(g.nx - 1);
  }
  xc.push_back(g.nx);
  const std::vector<int> all_y = {0, g.ny}, all_z = {0, g.nz};
  out.push_back({"degenerate slabs", *engine::mpi::GridDecomposition(g, xc, all_y, all_z)});
  if (ranks >= 3) {
    // Rank 0: x in [0, a); the others split x in [a, nx) along y.
    std::vector<Box> b;
    const int a = g.nx / 3;
    b.push_back({0, 0, 0, a, g.ny, g.nz});
    for (int r = 1; r < ranks; ++r) {
      const int y0 = g.ny * (r - 1) / (ranks - 1), y1 = g.ny * r / (ranks - 1);
      b.push_back({a, y0, 0, g.nx - a, y1 - y0, g.nz});
    }
    out.push_back({"not a grid", b});
  }
  return out;
}

// This rank's owned nodes of a whole volume.
inline std::vector<float> OwnedNodes(const engine::Volume& v, const engine::mpi::Box& b) {
  std::vector<float> out;
  out.reserve(b.count());
  for (int k = b.z0; k < b.z0 + b.nz; ++k)
    for (int j = b.y0; j < b.y0 + b.ny; ++j)
      for (int i = b.x0; i < b.x0 + b.nx; ++i)
        out.push_back(v.data[i + static_cast<size_t>(v.nx) * (j + static_cast<size_t>(v.ny) * k)]);
  return out;
}

// On ranks other than 0: each failure, prefixed with the rank.
class RankFailurePrinter : public ::testing::EmptyTestEventListener {
  void OnTestPartResult(const ::testing::TestPartResult& r) override {
    if (!r.failed()) return;
    fprintf(stderr, "rank %d: %s:%d: %s\n", MpiRank(), r.file_name() ? r.file_name() : "?", r.line_number(),
            r.summary());
  }
};

}  // namespace vopt::testing

// gtest main for the MPI tests.
#define VOPT_MPI_TEST_MAIN()                                                      \
  int main(int argc, char** argv) {                                               \
    MPI_Init(&argc, &argv);                                                       \
    ::testing::InitGoogleTest(&argc, argv);                                       \
    if (vopt::testing::MpiRank() != 0) {                                          \
      auto& listeners = ::testing::UnitTest::GetInstance()->listeners();          \
      delete listeners.Release(listeners.default_result_printer());               \
      listeners.Append(new vopt::testing::RankFailurePrinter);                    \
    }                                                                             \
    const int rc = RUN_ALL_TESTS();                                               \
    int worst = rc;                                                               \
    MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);              \
    if (worst != 0 && rc == 0 && vopt::testing::MpiRank() == 0) {                 \
      fprintf(stderr, "a test failed on another rank\n");                         \
    }                                                                             \
    MPI_Finalize();                                                               \
    return worst;                                                                 \
  }
