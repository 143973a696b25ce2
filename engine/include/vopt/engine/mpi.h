// The MPI engine (docs/design.md "The MPI engine"): every rank of a
// communicator holds one axis-aligned brick of the global grid and marches
// only the samples whose cell lies in its brick; the joint histograms it
// returns are the single CPU engine's cell by cell, for every colour and
// count mode, ERT on or off, NaN masks and empty-space skipping.
//
// Built only when CMake finds MPI (target vopt_engine_mpi). Every call below
// marked "collective" must be made by every rank of the engine's
// communicator, in the same order, with the same configuration and poses;
// results (and errors) are then the same on every rank. An engine is not
// thread-safe: one thread per rank calls it (MPI_THREAD_SINGLE suffices).
#pragma once

#include <mpi.h>

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "vopt/engine/engine.h"

namespace vopt::engine::mpi {

// Nodes [x0, x0 + nx) x [y0, y0 + ny) x [z0, z0 + nz) of the global grid.
struct Box {
  int x0 = 0, y0 = 0, z0 = 0;
  int nx = 0, ny = 0, nz = 0;
  size_t count() const { return static_cast<size_t>(nx) * ny * nz; }
};
std::string ToString(const Box& b);  // "[x0,x1)x[y0,y1)x[z0,z1)"

struct GlobalGrid {
  int nx = 0, ny = 0, nz = 0;        // nodes, each >= 2
  float sx = 1.0f, sy = 1.0f, sz = 1.0f;
};

// A decomposition: boxes[r] is the nodes rank r owns. Valid when the boxes
// lie inside the grid, each has nx, ny, nz >= 1, and they partition its
// nodes (no overlap, none missing). Sizes may be uneven; a box one node
// thick is allowed, and one at the far face of an axis (x0 = nx - 1) owns
// no cell, so no sample (a brick no ray enters).
// Errors (INVALID_ARGUMENT) name the rank, the box and the grid.
Status ValidateDecomposition(const GlobalGrid& grid, std::span<const Box> boxes);

// A px x py x pz grid of boxes split at the given node cuts (cuts_x holds
// px + 1 increasing values from 0 to nx; rank = (iz * py + iy) * px + ix).
StatusOr<std::vector<Box>> GridDecomposition(const GlobalGrid& grid, std::span<const int> cuts_x,
                                             std::span<const int> cuts_y,
                                             std::span<const int> cuts_z);
// An even split into px x py x pz boxes (sizes differ by at most one node).
StatusOr<std::vector<Box>> EvenDecomposition(const GlobalGrid& grid, int px, int py, int pz);

// One rank's part of a timestep as a simulation holds it: the nodes it
// owns, x fastest, no ghost layer (the engine exchanges the one-node ghost
// layer it needs with the neighbouring ranks).
struct Brick {
  GlobalGrid grid;
  Box box;
  std::span<const float> data;  // box.count() values
};

struct MpiEngineOptions {
  // The decomposition Upload() splits a whole volume by, one box per rank
  // (empty: an even split over MPI_Dims_create's grid). UploadBrick() takes
  // each rank's box from its brick instead.
  std::vector<Box> decomposition;
};

// What the last collective evaluation moved and spent on this rank (the
// bench's figures). Each rank marches on one thread: ranks are the
// parallelism.
struct ExchangeStats {
  uint64_t segments = 0;        // ray segments this rank marched
  uint64_t state_messages = 0;  // MPI messages of ray states sent
  uint64_t state_bytes = 0;     // bytes of ray states sent
  uint64_t reduce_bytes = 0;    // bytes this rank contributed to the histogram reduction
  int rounds = 0;               // times this rank waited for states
  double march_ms = 0.0;        // marching its segments
  double exchange_ms = 0.0;     // waiting for and sending states
  double reduce_ms = 0.0;       // the histogram reduction
};

class MpiEngine : public Engine {
 public:
  // Collective. Every rank passes its own brick; the grids must agree, the
  // boxes form a valid decomposition (ValidateDecomposition), and data
  // holds box.count() finite values (NaN too under NanPolicy::kEmpty).
  // Errors on any rank are returned on every rank, naming that rank.
  virtual StatusOr<std::shared_ptr<const ResidentVolume>> UploadBrick(const Brick& brick,
                                                                      NanPolicy nan_policy) = 0;
  virtual MPI_Comm comm() const = 0;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  virtual ExchangeStats last_exchange() const = 0;
};

// Upload(volume) is collective: every rank passes the same whole volume and
// keeps its box of options.decomposition (plus the ghost layer).
// EvaluateViews, ViewHistogram and Render are collective; each holds per
// rank about 4 bytes per ray of the batch (views x pixels, at most 2^26 rays
// per exchange: larger batches go in several) plus its segments, and Render
// 12 bytes per pixel more. EvalControl::cancelled is polled once, before a
// batch (every rank's answer is agreed); progress is reported at its end. The communicator
// is duplicated (the caller's traffic never mixes with the engine's) and
// must outlive the engine. Create is collective too.
// Collective: every rank's status -> the lowest failing rank's, message
// prefixed "rank r: ", on every rank (OK when all are OK). For callers that
// must fail together (the MPI service's start).
Status AgreeStatus(MPI_Comm comm, const Status& local);

StatusOr<std::unique_ptr<MpiEngine>> CreateMpiEngine(MPI_Comm comm,
                                                     const MpiEngineOptions& options = {});

}  // namespace vopt::engine::mpi
