// The CUDA engine (compiled only when VOPT_HAVE_CUDA). Only factory.cc sees
// this header, so nothing else depends on whether CUDA was compiled in.
#pragma once

#include <memory>

#include "vopt/engine/engine.h"

namespace vopt::engine {

// UNAVAILABLE when no CUDA device is present (or the index is out of range).
StatusOr<std::unique_ptr<Engine>> MakeCudaEngine(const EngineOptions& options);

}  // namespace vopt::engine
