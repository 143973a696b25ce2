// The CPU engine: the reference implementation of docs/spec.md, multithreaded
// and deterministic (integer histograms merged in any order give the same
// counts).
#pragma once

#include <memory>

#include "vopt/engine/engine.h"

namespace vopt::engine {

std::unique_ptr<Engine> MakeCpuEngine(const EngineOptions& options);

}  // namespace vopt::engine
