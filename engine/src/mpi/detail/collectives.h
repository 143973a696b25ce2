// The collectives the MPI engine is built from, besides the ray-state
// exchange: agreeing on a status, checking ranks agree on a value, and the
// sparse reduction of joint histograms.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "vopt/engine/status.h"

namespace vopt::engine::mpi::detail {

// Every rank's status -> the first failing rank's (lowest rank), message
// prefixed with "rank r: ", on every rank; OK when all are OK.
Status AgreeStatus(MPI_Comm comm, const Status& local);

// INVALID_ARGUMENT on every rank when `bytes` differ between ranks: "ranks
// disagree on <what>: rank r differs from rank 0".
Status CheckSame(MPI_Comm comm, const std::string& what, const void* bytes, int size);

// A sparse histogram: ascending cells with non-zero counts.
struct SparseHistogram {
  std::vector<uint32_t> cells;
  std::vector<uint64_t> counts;
};

// One collective for a batch: every rank's per-view sparse histograms
// summed (integer sums, exact in any order) into the global ones, on every
// rank, plus the per-view sums of `extra` (marched / skipped counters).
// *bytes_sent: what this rank contributed.
void AllreduceHistograms(MPI_Comm comm, std::vector<SparseHistogram>* views,
                         std::vector<uint64_t>* extra, int extra_per_view, uint64_t* bytes_sent);

}  // namespace vopt::engine::mpi::detail
