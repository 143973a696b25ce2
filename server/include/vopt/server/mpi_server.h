// `mpirun -n N vopt-server --mpi` as a library (docs/service.md "MPI
// service"): every rank of the communicator holds one brick of each
// timestep and one MPI engine rank; rank 0 serves every call of vopt.v1 over
// the MPI engine, each rank accepts pushes of the brick it holds (from the
// co-located simulation rank), and a step lands once every rank holds its
// brick. Built when MPI is found (target vopt_server_mpi).
#pragma once

#include <mpi.h>

#include <memory>
#include <string>
#include <vector>

#include "vopt/server/server.h"

namespace vopt::server {

class MpiServer {
 public:
  // Collective over comm, which MPI must have been initialised on with
  // MPI_THREAD_SERIALIZED or more. options.listen "HOST:PORT": rank r
  // listens on HOST:PORT+r (port 0: each rank picks a free one); unix:PATH
  // is refused. options.state_dir is refused (FAILED_PRECONDITION).
  // Errors on any rank are returned on every rank, naming it.
  static engine::StatusOr<std::unique_ptr<MpiServer>> Start(const ServerOptions& options, MPI_Comm comm);
  ~MpiServer();

  int rank() const { return rank_; }
  int size() const { return size_; }
  // This rank's address, and every rank's in rank order.
  const std::string& address() const { return addresses_[rank_]; }
  const std::vector<std::string>& addresses() const { return addresses_; }

  // Collective. Rank 0: serves until Drain() has stopped it, then tells the
  // other ranks to stop. Ranks > 0: run rank 0's engine commands until then,
  // then drain. Returns once this rank has stopped.
  engine::Status Run();
  // Rank 0: drain then stop (thread-safe, idempotent). Ranks > 0: nothing
  // (they stop when rank 0 does).
  void Drain();

  class Role;

 private:
  MpiServer() = default;
  int rank_ = 0, size_ = 1;
  std::vector<std::string> addresses_;
  std::unique_ptr<Role> role_;
  std::unique_ptr<Server> server_;  // after role_: drained and gone before it
};

}  // namespace vopt::server
