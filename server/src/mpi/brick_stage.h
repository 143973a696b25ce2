// The bricks one rank of the MPI service holds (docs/service.md "MPI
// service"): each push of a brick waits here, data and all, until its step
// lands (every rank holds its brick and rank 0 made them resident in one
// collective upload), it is refused, or a newer step of its scene lands.
// Thread-safe: pushes add bricks on gRPC threads, the rank's MPI thread
// describes, takes and resolves them.
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "vopt/core/scene_core.h"
#include "vopt/engine/mpi.h"
#include "vopt/engine/status.h"

namespace vopt::server::mpi {

// A brick as every rank reports it to rank 0 (no data).
struct BrickDesc {
  std::string scene;
  int64_t step = 0;
  int rank = 0;
  uint64_t id = 0;  // this rank's number for it (never reused)
  engine::mpi::Box box;
  engine::mpi::GlobalGrid grid;
  double ox = 0, oy = 0, oz = 0;  // the global grid's origin
  uint64_t bytes = 0;             // raw bytes pushed
  engine::DataType dtype = engine::DataType::kF32;
};

// What became of the bricks of (scene, step): on one rank, or every rank's
// (rank -1). OK carries the landed timestep.
struct BrickOutcome {
  std::string scene;
  int64_t step = 0;
  int rank = -1;
  engine::Status status;
  core::TimestepInfo info;
};

using BrickDone = std::function<void(engine::StatusOr<core::LandReply>)>;

class BrickStage {
 public:
  // max_bytes: the bricks' values this rank holds at once, all steps.
  BrickStage(int rank, uint64_t max_bytes) : rank_(rank), max_bytes_(max_bytes) {}

  // ALREADY_EXISTS when this rank already holds a brick of that step of the
  // scene (one brick per rank and step); RESOURCE_EXHAUSTED past max_bytes;
  // UNAVAILABLE once stopped.
  engine::Status Add(BrickDesc desc, std::vector<float> data, BrickDone done);
  // The bricks not yet taken, to report to rank 0.
  std::vector<BrickDesc> Describe() const;
  // The data of this rank's brick of (scene, step), moved out (empty when
  // there is none); the push keeps waiting for its outcome.
  std::pair<BrickDesc, std::vector<float>> Take(const std::string& scene, int64_t step);
  // Finishes this rank's pushes the outcome is for (its rank or every rank).
  void Resolve(const BrickOutcome& outcome);
  // Finishes every push with `status`; later Adds are refused with it.
  void Stop(const engine::Status& status);

 private:
  struct Held {
    BrickDesc desc;
    std::vector<float> data;
    BrickDone done;
    bool taken = false;
  };
  const int rank_;
  const uint64_t max_bytes_;
  mutable std::mutex mu_;
  uint64_t bytes_ = 0;  // of the data held
  uint64_t next_id_ = 1;
  std::map<std::pair<std::string, int64_t>, Held> held_;
  engine::Status stopped_;
};

}  // namespace vopt::server::mpi
