// vopt report FILE... --out DIR: a markdown page (DIR/index.md) with the
// sphere map of the first FILE (the search's path drawn), its best, median
// and worst views and the search's answer rendered, and with several FILEs
// (timesteps, in order) the best-view MI per timestep as a plot. Local mode
// only.
#pragma once

#include <string>

#include "backend.h"
#include "flags.h"
#include "local_backend.h"
#include "output.h"

namespace vopt::cli {

int RunReport(LocalBackend& backend, const Output& out, const VolumeFlags& volumes, const SceneArgs& scene,
              const ViewSetSpec& set, const BestQuery& search, const std::string& out_dir);

}  // namespace vopt::cli
