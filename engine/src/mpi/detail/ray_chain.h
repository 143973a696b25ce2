// The march of a batch of views over the ranks (docs/design.md "The MPI
// engine"): every rank marches the segments of every ray inside its brick.
// Where a sample's bin depends on what lies in front of it (colour =
// COMPOSITE, or ERT on), a segment starts from the exact state (r, g, b, a)
// the segment in front ended with, sent by the rank that marched it: a
// data-driven chain in visibility order per ray, so the floats composited
// are the single engine's, operation for operation. Otherwise (colour =
// SAMPLE without ERT, and not rendering) the segments are independent and
// nothing is sent.
#pragma once

#include <mpi.h>

#include <array>
#include <span>
#include <vector>

#include "kernels/camera.h"
#include "kernels/march.h"
#include "mpi/detail/brick_volume.h"
#include "mpi/detail/collectives.h"

namespace vopt::engine::mpi::detail {

struct ChainOutput {
  std::vector<SparseHistogram> hist;           // per view, this rank's counts
  std::vector<uint64_t> marched, skipped;      // per view, this rank's
  // With keep_final: per ray (view * pixels + pixel) the composited colour
  // where this rank marched the ray's last segment, else zero.
  std::vector<std::array<float, 3>> final_rgb;
  ExchangeStats stats;
};

// Collective over comm. tag keeps the messages of one call apart from the
// next call's (a rank may start the next while another still receives).
void RunChain(MPI_Comm comm, int tag, const BrickVolume& volume, const kernels::MarchParams& params,
              std::span<const kernels::CameraFrame> frames, bool keep_final, ChainOutput* out);

}  // namespace vopt::engine::mpi::detail
