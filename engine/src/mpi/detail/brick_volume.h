// One rank's resident part of a timestep: the nodes it samples (its own and
// the ghost layer), the cells it owns, the global value range, and the
// empty-space skipping bricks over its cells.
#pragma once

#include <mpi.h>

#include <memory>
#include <vector>

#include "mpi/detail/cells.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/mpi.h"

namespace vopt::engine::mpi::detail {

// nx, ny, nz, spacing, value range and NaN count are the GLOBAL volume's
// (MakeMarchParams and MakeCameraFrame see the single engine's box); the
// BrickGrid `bricks` holds only the skip bricks of the global brick grid
// that meet this rank's cells, the first at brick index (bx0, by0, bz0).
class BrickVolume : public ResidentVolume {
 public:
  GlobalGrid grid;
  std::vector<Box> boxes;   // every rank's owned nodes
  Box owned;                // this rank's
  Box stored;               // the nodes held in data (owned + ghost layer)
  CellBox cells;            // the cells it owns
  std::vector<float> data;  // stored.count() values, x fastest
  int bx0 = 0, by0 = 0, bz0 = 0;
  std::shared_ptr<const CellOwners> owners;
};

// Fills the stored nodes of `out` from a whole volume (every rank holds it).
void CopyFromWhole(const Volume& whole, BrickVolume* out);

// Fills the stored nodes of `out` from this rank's owned nodes and the ghost
// layer received from the ranks owning it (collective over comm).
Status ExchangeGhosts(MPI_Comm comm, int rank, std::span<const float> owned_data, BrickVolume* out);

// Validates the owned nodes under the NaN policy (messages name the global
// node), then the global value range, NaN count and the skip bricks
// (collective: every rank's Status is agreed first).
Status Describe(MPI_Comm comm, NanPolicy nan_policy, BrickVolume* out);

}  // namespace vopt::engine::mpi::detail
