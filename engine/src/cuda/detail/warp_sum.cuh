// A warp's sum of one 64-bit value per lane (in lane 0), for the march and
// the MI kernels.
#pragma once

#include "cuda/detail/cuda_common.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

__device__ __forceinline__ unsigned long long WarpSum(unsigned long long v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  return v;
}

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
