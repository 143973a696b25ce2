// The variants build's part of the engine (variants.cu): the march shape
// by environment and the kernel timer. Compiled into
// vopt_engine_cuda_variants only (VOPT_CUDA_VARIANTS=1); the production
// engine launches MarchShape's defaults and times nothing.
#pragma once

#include <cuda_runtime.h>

#include "cuda/detail/cuda_common.h"
#include "cuda/detail/march_kernel.h"
#include "kernels/march.h"

#if !VOPT_CUDA_VARIANTS
#error "cuda/detail/variants.h belongs to the variants build (VOPT_CUDA_VARIANTS=1) only"
#endif

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

// The shape from VOPT_CUDA_HIST, VOPT_CUDA_BLOCK and VOPT_CUDA_ORDER
// (cuda_variants.h), read on every call. `shared` falls back to `run` where
// a block's counts could overflow its 32-bit slots (`params` bounds them).
Status ShapeFromEnv(const kernels::MarchParams& params, MarchShape* shape);

// Events around each chunk's march launch, on the engine's stream. Destroy
// with the engine's device current.
class KernelTimer {
 public:
  KernelTimer() = default;
  KernelTimer(const KernelTimer&) = delete;
  KernelTimer& operator=(const KernelTimer&) = delete;
  ~KernelTimer();
  Status Init();
  Status Start(cudaStream_t stream);
  Status Stop(cudaStream_t stream);
  // The last Start..Stop's time; call once the stream has synchronised.
  Status ElapsedMs(float* ms);

 private:
  cudaEvent_t start_ = nullptr, stop_ = nullptr;
};

// What cuda_variants::LastKernelMs() reports next.
void RecordBatchKernelMs(double ms);

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
