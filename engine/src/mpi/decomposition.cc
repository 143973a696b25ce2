// Decompositions of the global grid into per-rank boxes: validation, grid
// and even splits, and the cell ownership of mpi/detail/cells.h.
#include <algorithm>
#include <string>

#include "mpi/detail/cells.h"

namespace vopt::engine::mpi {

std::string ToString(const Box& b) {
  auto axis = [](int a, int n) { return "[" + std::to_string(a) + "," + std::to_string(a + n) + ")"; };
  return axis(b.x0, b.nx) + "x" + axis(b.y0, b.ny) + "x" + axis(b.z0, b.nz);
}

namespace {

std::string GridText(const GlobalGrid& g) {
  return std::to_string(g.nx) + "x" + std::to_string(g.ny) + "x" + std::to_string(g.nz);
}

}  // namespace

Status ValidateDecomposition(const GlobalGrid& grid, std::span<const Box> boxes) {
  if (grid.nx < 2 || grid.ny < 2 || grid.nz < 2) {
    return InvalidArgument("global grid " + GridText(grid) + " invalid: every dimension must be >= 2");
  }
  if (boxes.empty()) return InvalidArgument("decomposition has no boxes");
  const size_t total = static_cast<size_t>(grid.nx) * grid.ny * grid.nz;
  size_t sum = 0;
  for (size_t r = 0; r < boxes.size(); ++r) {
    const Box& b = boxes[r];
    const std::string who = "brick of rank " + std::to_string(r) + " " + ToString(b);
    if (b.nx < 1 || b.ny < 1 || b.nz < 1) {
      return InvalidArgument(who + " invalid: nx, ny and nz must be >= 1 (got " + std::to_string(b.nx) +
                             ", " + std::to_string(b.ny) + ", " + std::to_string(b.nz) + ")");
    }
    if (b.x0 < 0 || b.y0 < 0 || b.z0 < 0 || b.x0 + b.nx > grid.nx || b.y0 + b.ny > grid.ny ||
        b.z0 + b.nz > grid.nz) {
      return InvalidArgument(who + " lies outside the global grid " + GridText(grid));
    }
    sum += b.count();
  }
  for (size_t r = 0; r < boxes.size(); ++r) {
    for (size_t q = r + 1; q < boxes.size(); ++q) {
      const Box o = detail::Intersect(boxes[r], boxes[q]);
      if (o.count() != 0) {
        return InvalidArgument("bricks of ranks " + std::to_string(r) + " " + ToString(boxes[r]) +
                               " and " + std::to_string(q) + " " + ToString(boxes[q]) +
                               " overlap in " + ToString(o));
      }
    }
  }
  if (sum != total) {
    return InvalidArgument("the " + std::to_string(boxes.size()) + " bricks hold " + std::to_string(sum) +
                           " nodes but the global grid " + GridText(grid) + " has " +
                           std::to_string(total) + ": some nodes belong to no brick");
  }
  return Status::Ok();
}

StatusOr<std::vector<Box>> GridDecomposition(const GlobalGrid& grid, std::span<const int> cuts_x,
                                             std::span<const int> cuts_y,
                                             std::span<const int> cuts_z) {
  const std::span<const int> cuts[3] = {cuts_x, cuts_y, cuts_z};
  const int dims[3] = {grid.nx, grid.ny, grid.nz};
  const char* names[3] = {"cuts_x", "cuts_y", "cuts_z"};
  for (int a = 0; a < 3; ++a) {
    const auto c = cuts[a];
    if (c.size() < 2 || c.front() != 0 || c.back() != dims[a]) {
      return InvalidArgument(std::string(names[a]) + " must run from 0 to " + std::to_string(dims[a]) +
                             " with at least two values (got " + std::to_string(c.size()) + " values)");
    }
    for (size_t i = 1; i < c.size(); ++i) {
      if (c[i] <= c[i - 1]) {
        return InvalidArgument(std::string(names[a]) + "[" + std::to_string(i) + "] = " +
                               std::to_string(c[i]) + " is not above the cut before it (" +
                               std::to_string(c[i - 1]) + ")");
      }
    }
  }
  std::vector<Box> boxes;
  for (size_t z = 0; z + 1 < cuts_z.size(); ++z) {
    for (size_t y = 0; y + 1 < cuts_y.size(); ++y) {
      for (size_t x = 0; x + 1 < cuts_x.size(); ++x) {
        boxes.push_back({cuts_x[x], cuts_y[y], cuts_z[z], cuts_x[x + 1] - cuts_x[x],
                         cuts_y[y + 1] - cuts_y[y], cuts_z[z + 1] - cuts_z[z]});
      }
    }
  }
  return boxes;
}

StatusOr<std::vector<Box>> EvenDecomposition(const GlobalGrid& grid, int px, int py, int pz) {
  const int parts[3] = {px, py, pz};
  const int dims[3] = {grid.nx, grid.ny, grid.nz};
  std::vector<int> cuts[3];
  for (int a = 0; a < 3; ++a) {
    if (parts[a] < 1 || parts[a] > dims[a]) {
      return InvalidArgument("even decomposition: " + std::string(1, "xyz"[a]) + " parts " +
                             std::to_string(parts[a]) + " invalid: must be in [1, " +
                             std::to_string(dims[a]) + "]");
    }
    for (int i = 0; i <= parts[a]; ++i) {
      cuts[a].push_back(static_cast<int>(static_cast<long long>(dims[a]) * i / parts[a]));
    }
  }
  return GridDecomposition(grid, cuts[0], cuts[1], cuts[2]);
}

namespace detail {

CellBox CellsOf(const GlobalGrid& g, const Box& b) {
  return {b.x0, b.y0, b.z0, std::min(b.x0 + b.nx, g.nx - 1), std::min(b.y0 + b.ny, g.ny - 1),
          std::min(b.z0 + b.nz, g.nz - 1)};
}

Box NodesNeeded(const GlobalGrid& g, const Box& b) {
  return {b.x0, b.y0, b.z0, std::min(b.x0 + b.nx + 1, g.nx) - b.x0,
          std::min(b.y0 + b.ny + 1, g.ny) - b.y0, std::min(b.z0 + b.nz + 1, g.nz) - b.z0};
}

Box Intersect(const Box& a, const Box& b) {
  Box o;
  o.x0 = std::max(a.x0, b.x0);
  o.y0 = std::max(a.y0, b.y0);
  o.z0 = std::max(a.z0, b.z0);
  o.nx = std::max(0, std::min(a.x0 + a.nx, b.x0 + b.nx) - o.x0);
  o.ny = std::max(0, std::min(a.y0 + a.ny, b.y0 + b.ny) - o.y0);
  o.nz = std::max(0, std::min(a.z0 + a.nz, b.z0 + b.nz) - o.z0);
  if (o.nx == 0 || o.ny == 0 || o.nz == 0) o.nx = o.ny = o.nz = 0;
  return o;
}

CellOwners::CellOwners(const GlobalGrid& grid, std::span<const Box> boxes) {
  cells_.reserve(boxes.size());
  for (const Box& b : boxes) cells_.push_back(CellsOf(grid, b));
}

int CellOwners::Owner(int i, int j, int k) const {
  if (cells_[last_].Contains(i, j, k)) return last_;
  for (int r = 0; r < size(); ++r) {
    if (cells_[r].Contains(i, j, k)) {
      last_ = r;
      return r;
    }
  }
  return -1;
}

}  // namespace detail
}  // namespace vopt::engine::mpi
