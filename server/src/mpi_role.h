// What a rank of `vopt-server --mpi` is to its service (docs/service.md "MPI
// service"), without MPI (the implementation is mpi_server.cc's): rank 0's
// service runs on the role's engine; every rank hands brick pushes to it;
// ranks > 0 serve nothing else.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "vopt/core/scene_core.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/status.h"

namespace vopt::server {

// A brick push as staged: its values (nx x ny x nz, the brick's), where it
// lies, its step.
struct BrickPush {
  std::string scene;
  int64_t step = 0;
  int x0 = 0, y0 = 0, z0 = 0;     // offset in the global grid
  int gnx = 0, gny = 0, gnz = 0;  // the global grid's dims
  engine::Volume brick;           // spacing and origin: the global grid's
  core::TimestepMeta meta;        // of this brick's bytes
};

class MpiRole {
 public:
  virtual ~MpiRole() = default;
  virtual int rank() const = 0;
  // Rank 0's address once every rank serves (empty before).
  virtual std::string leader_address() const = 0;
  // Rank 0: the engine the service runs on (once), and its core once built.
  virtual std::unique_ptr<engine::Engine> TakeEngine() = 0;
  virtual void SetCore(core::SceneCore* core) = 0;
  // Holds the brick until its step lands on every rank (done: the landed
  // timestep), it is refused, or a newer step lands (done: the error).
  // Errors now: a second brick of the step on this rank, or stopped.
  virtual engine::Status AddBrick(BrickPush push, core::Done<core::LandReply> done) = 0;
  // The service drains: every waiting brick push ends with `status`.
  virtual void Stop(const engine::Status& status) = 0;
};

// FAILED_PRECONDITION for a call a rank > 0 refuses (all but brick pushes),
// naming rank 0's address.
inline engine::Status NotLeaderStatus(const MpiRole& role) {
  const std::string leader = role.leader_address();
  return engine::FailedPrecondition("this is rank " + std::to_string(role.rank()) +
                                    " of an MPI service (vopt-server --mpi), which takes only brick pushes "
                                    "(header.brick): send every other call to rank 0 at " +
                                    (leader.empty() ? std::string("its address") : leader));
}

}  // namespace vopt::server
