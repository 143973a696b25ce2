// The remote-only commands: push a volume file as a timestep (creating the
// scene with the given scene options when it does not exist), list scenes,
// watch a scene's steering poses. Each returns the exit code.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "flags.h"
#include "vopt/engine/limits.h"
#include "output.h"

namespace vopt::cli {

struct PushFlags {
  std::optional<int64_t> timestep;  // --timestep N; none: the scene's next step (or 0)
  int history = engine::kDefaultHistorySize;
  std::string auto_search = "watched";  // --auto-search (when created)
  bool no_auto_best = false;            // --no-auto-best: auto_search never
  std::optional<double> auto_budget_ms;  // --auto-budget (when created; none: the server engine's)
  bool replace = false;                 // --replace: a step lower than the scene's latest replaces it
  // --brick X0,Y0,Z0 --global-dims NXxNYxNZ: one brick, to a rank of
  // `vopt-server --mpi` (empty: a whole timestep).
  std::string brick, global_dims;
};

int RunPush(const RemoteFlags& remote, const Output& out, const VolumeFlags& volume, const SceneFlags& scene,
            const OptimiserFlags& optimiser, const PushFlags& push);
int RunScenes(const RemoteFlags& remote, const Output& out);
// count 0: until the stream ends; latest: start with the scene's latest pose.
// rate_hz > 0: the display track's interpolated poses too (not counted in count).
int RunWatch(const RemoteFlags& remote, const Output& out, int count, bool latest, double rate_hz);

// vopt follow ARGS: runs `python3 -m vopt.follow ARGS --vopt SELF` ($VOPT_PYTHON
// names another interpreter); the Python package must be importable. Returns
// only on failure.
int RunFollow(const char* self, const std::vector<std::string>& args);

}  // namespace vopt::cli
