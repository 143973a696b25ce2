// gpu_bench's build of the CUDA engine: vopt_engine_cuda_variants, the same
// sources compiled with VOPT_CUDA_VARIANTS=1 (docs/gpu.md, "Variants"). Only
// the benchmark and the variants' conformance binary link it; the production
// engine (vopt_engine, CreateEngine) has neither the variants nor the timer.
#pragma once

#include <memory>

#include "vopt/engine/engine.h"

namespace vopt::engine::cuda_variants {

// The CUDA engine with the kernel variant read from the environment on
// every EvaluateViews, ViewHistogram and Render: VOPT_CUDA_HIST
// (run|shared|global|none), VOPT_CUDA_BLOCK (64|32|256), VOPT_CUDA_ORDER
// (centre|row) and VOPT_CUDA_LINEAR (run128|run|noflush: binning = LINEAR's
// kernel under `run`; noflush writes no counts); unset or empty is the production engine's default (the
// first of each), any other value INVALID_ARGUMENT naming the variable.
// UNAVAILABLE as CreateEngine(EngineKind::kCuda).
StatusOr<std::unique_ptr<Engine>> MakeCudaEngine(const EngineOptions& options = {});

// Kernel time (ms) of the last EvaluateViews batch, all chunks' march
// launches, of any engine made by MakeCudaEngine above.
double LastKernelMs();

}  // namespace vopt::engine::cuda_variants
