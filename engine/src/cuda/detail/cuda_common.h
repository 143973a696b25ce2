// What every source of the CUDA engine shares: the namespace that keeps its
// two builds apart, and CUDA errors as a Status.
#pragma once

#include <cuda_runtime.h>

#include <cstdio>
#include <string>

#include "vopt/engine/status.h"

// The sources under engine/src/cuda/ are compiled twice: into vopt_engine
// (the production engine) and, with VOPT_CUDA_VARIANTS=1, into
// vopt_engine_cuda_variants (gpu_bench's measurement build: the kernel
// variants chosen by environment and the kernel timer; docs/gpu.md,
// "Variants"). Each build puts what it defines in an inline namespace of its
// own, so a binary that links both holds two distinct sets of symbols, never
// two definitions of one.
#ifndef VOPT_CUDA_VARIANTS
#define VOPT_CUDA_VARIANTS 0
#endif
#if VOPT_CUDA_VARIANTS
#define VOPT_CUDA_BUILD variants
#else
#define VOPT_CUDA_BUILD production
#endif

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

inline Status CudaError(cudaError_t e, const char* what) {
  const StatusCode code = e == cudaErrorMemoryAllocation ? StatusCode::kResourceExhausted
                                                         : StatusCode::kInternal;
  return Status(code, std::string("cuda: ") + what + ": " + cudaGetErrorName(e) + " (" +
                          cudaGetErrorString(e) + ")");
}

#define VOPT_CUDA(expr)                                  \
  do {                                                   \
    const cudaError_t vopt_e_ = (expr);                  \
    if (vopt_e_ != cudaSuccess) return CudaError(vopt_e_, #expr); \
  } while (0)

inline std::string Gib(double bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f GiB", bytes / (1024.0 * 1024.0 * 1024.0));
  return buf;
}

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
