// Rank 0's record of the bricks every rank holds (docs/service.md "MPI
// service"): from each poll of the ranks' staged bricks it accepts or
// refuses the new ones (a brick on another global grid than the step's
// first, or overlapping one already accepted, is refused naming the rank,
// the box and the grid; nothing accepted is lost), and finds the steps
// whose every rank holds its brick (the boxes then checked to partition
// the grid). Not thread-safe: MpiServer guards it.
#pragma once

#include <functional>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "mpi/brick_stage.h"

namespace vopt::server::mpi {

class BrickLedger {
 public:
  explicit BrickLedger(int ranks) : ranks_(ranks) {}

  // A step every rank holds a brick of: to land.
  struct Complete {
    std::string scene;
    int64_t step = 0;
    BrickDesc first;     // the grid and origin
    uint64_t bytes = 0;  // every brick's
  };
  struct Update {
    std::vector<BrickOutcome> refused;
    std::vector<Complete> complete;
  };
  // all: every rank's bricks not yet taken. scene_ok: the scene's status
  // (NOT_FOUND refuses its bricks).
  Update Add(const std::vector<BrickDesc>& all, const std::function<engine::Status(const std::string&)>& scene_ok);
  // The landing of (scene, step) ended: its record goes, and when it
  // landed, so do the scene's older steps (refused ABORTED, superseded).
  std::vector<BrickOutcome> Landed(const std::string& scene, int64_t step, bool ok);

 private:
  struct Step {
    std::map<int, BrickDesc> accepted;  // by rank
    bool landing = false;
  };
  // Bricks whose outcome is decided (refused, landed, superseded) but that
  // a poll may still report, its gather having come before the outcome
  // reached their rank: (rank, id), dropped once no poll reports them.
  void Decided(const Step& s);
  const int ranks_;
  std::map<std::pair<std::string, int64_t>, Step> steps_;
  std::set<std::pair<int, uint64_t>> decided_;
};

}  // namespace vopt::server::mpi
