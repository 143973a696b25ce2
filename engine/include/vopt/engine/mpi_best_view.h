// The in situ call (C++): every simulation rank passes its brick and
// communicator, and every rank gets the single-engine best view back, with
// no server and no gather of the field.
#pragma once

#include <mpi.h>

#include "vopt/engine/mpi.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/types.h"

namespace vopt::engine::mpi {

// Collective over comm: every rank calls it with its own brick (the boxes
// a valid decomposition of brick.grid, ValidateDecomposition) and the same
// config and options. Uploads the bricks (exchanging ghost layers), then
// runs FindBestView redundantly on every rank over the MPI engine: every
// evaluation batch is one collective round, and the MI of the reduced
// histograms, hence every decision of the search, is the same on every rank
// and the same as the single CPU engine's on the whole volume. A scan at
// options.scan_width x scan_height evaluates at that resolution.
// Errors: those of UploadBrick, ValidateViewConfig, ValidateOptimiserOptions,
// on every rank.
StatusOr<BestViewResult> BestView(MPI_Comm comm, const Brick& brick, const ViewConfig& config,
                                  const OptimiserOptions& options,
                                  NanPolicy nan_policy = NanPolicy::kReject);

}  // namespace vopt::engine::mpi
