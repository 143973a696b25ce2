// The MPI service's engine protocol (docs/design.md "The MPI service").
// Rank 0's service runs on a LeaderEngine: an Engine whose every call is
// serialized under one mutex and first broadcast as a command (opcode and
// packed arguments) to the other ranks, which run RunFollower: the same
// collective call of the MPI engine with the same arguments. Resident
// volumes have ids; a volume's release is queued when rank 0 lets it go and
// sent with the next command (never MPI from a destructor), as are the
// outcomes of brick pushes that other ranks wait on. Only the thread that
// holds the mutex makes MPI calls on rank 0 (MPI_THREAD_SERIALIZED), and one
// thread per follower.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "mpi/brick_stage.h"
#include "vopt/engine/mpi.h"

namespace vopt::server::mpi {

class LeaderEngine : public engine::Engine {
 public:
  // engine: rank 0's MPI engine; stage: rank 0's bricks.
  LeaderEngine(std::unique_ptr<engine::mpi::MpiEngine> engine, BrickStage* stage);
  ~LeaderEngine() override;

  engine::EngineKind kind() const override { return engine::EngineKind::kCpu; }
  std::string description() const override { return description_; }
  engine::MemoryInfo Memory() const override { return {}; }

  // A whole volume: broadcast to every rank, each keeping its box.
  engine::StatusOr<std::shared_ptr<const engine::ResidentVolume>> Upload(const engine::Volume& volume,
                                                                         engine::NanPolicy nan_policy) override;
  engine::StatusOr<std::vector<engine::ViewResult>> EvaluateViews(const engine::ResidentVolume& volume,
                                                                  const engine::ViewConfig& config,
                                                                  std::span<const engine::Pose> poses,
                                                                  const engine::EvalControl& control) override;
  engine::StatusOr<engine::JointHistogram> ViewHistogram(const engine::ResidentVolume& volume,
                                                         const engine::ViewConfig& config, engine::Pose pose,
                                                         engine::ViewResult* result) override;
  engine::StatusOr<engine::Image> Render(const engine::ResidentVolume& volume, const engine::ViewConfig& config,
                                         engine::Pose pose, const engine::EvalControl& control) override;

  // Every rank's brick of (scene, step) made resident in one collective
  // upload (each rank takes its own from its stage).
  engine::StatusOr<std::shared_ptr<const engine::ResidentVolume>> UploadBricks(const std::string& scene,
                                                                               int64_t step,
                                                                               engine::NanPolicy nan_policy);
  // Every rank's staged bricks (rank 0's included), gathered.
  std::vector<BrickDesc> PollBricks();
  // Sent with the next command; rank 0's own pushes are finished now.
  void Queue(BrickOutcome outcome);
  // Every rank has started and the followers will run RunFollower: until
  // then Stop() sends nothing (a failed start has no followers to stop).
  void Follow();
  // Tells the followers to return; later calls are UNAVAILABLE. Idempotent.
  void Stop();

  struct Releases;

 private:
  // Under mu_: the command (with the queued releases and outcomes) to every rank.
  engine::Status Send(int op, std::string args);
  engine::StatusOr<const engine::ResidentVolume*> Inner(const engine::ResidentVolume& v) const;
  engine::StatusOr<std::shared_ptr<const engine::ResidentVolume>> Wrap(
      engine::StatusOr<std::shared_ptr<const engine::ResidentVolume>> inner, uint64_t id);

  std::unique_ptr<engine::mpi::MpiEngine> engine_;
  BrickStage* stage_;
  std::string description_;
  std::mutex mu_;
  bool stopped_ = false, following_ = false;
  uint64_t next_id_ = 1;
  std::shared_ptr<Releases> releases_;
};

// Ranks > 0: executes rank 0's commands on this rank's MPI engine until
// rank 0 stops (then returns OK).
engine::Status RunFollower(engine::mpi::MpiEngine* engine, BrickStage* stage);

}  // namespace vopt::server::mpi
