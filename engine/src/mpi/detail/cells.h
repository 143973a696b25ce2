// Which rank owns which cells, and so which samples (docs/design.md "The MPI
// engine"): a rank owning nodes [a, b) on an axis owns cells [a, min(b, n-1))
// (cell i spans nodes i and i + 1), so the cells, like the nodes, are an
// exact partition. A sample belongs to the rank owning its cell
// (kernels::CellIndex): every sample has exactly one owner.
#pragma once

#include <span>
#include <vector>

#include "vopt/engine/mpi.h"

namespace vopt::engine::mpi::detail {

// Cells [c0, c1) per axis (half-open; empty when c1 == c0).
struct CellBox {
  int x0 = 0, y0 = 0, z0 = 0;
  int x1 = 0, y1 = 0, z1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0 || z1 <= z0; }
  bool Contains(int i, int j, int k) const {
    return i >= x0 && i < x1 && j >= y0 && j < y1 && k >= z0 && k < z1;
  }
};

CellBox CellsOf(const GlobalGrid& grid, const Box& nodes);

// The nodes a rank needs to sample its cells: its own and the one-node ghost
// layer on each upper face (clipped to the grid).
Box NodesNeeded(const GlobalGrid& grid, const Box& nodes);

// The intersection of two node boxes (count() == 0 when they do not meet).
Box Intersect(const Box& a, const Box& b);

// Cell -> owning rank over a validated decomposition.
class CellOwners {
 public:
  CellOwners(const GlobalGrid& grid, std::span<const Box> boxes);
  // The rank owning cell (i, j, k); -1 outside the grid.
  int Owner(int i, int j, int k) const;
  const CellBox& cells(int rank) const { return cells_[rank]; }
  int size() const { return static_cast<int>(cells_.size()); }

 private:
  std::vector<CellBox> cells_;
  mutable int last_ = 0;  // the last hit: neighbouring rays hit the same rank
};

}  // namespace vopt::engine::mpi::detail
