// MI on the device (mi_kernels.cu): the chunk's dense histograms reduced to
// eight sums per view, in engine/kernels/mi.h's order.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>

#include "cuda/detail/cuda_common.h"
#include "kernels/mi.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

struct MiScratch {
  unsigned long long* jx;      // views x value_bins
  unsigned long long* jy;      // views x colour_bins
  unsigned long long* totals;  // views x {N, Kxy}
  double* mi;                  // views x partials (tile * colour_bins + column)
  double* hxy;
  size_t partials;
};

// Queues MarginalsKernel, CellTermsKernel and MiSumsKernel over the `views`
// dense histograms `hist` (views x vb x cb) on `stream`; m.jx, m.jy and
// m.totals must be zeroed on that stream first. Writes one MiSums per view.
Status LaunchMi(const unsigned long long* hist, int vb, int cb, size_t views, const MiScratch& m,
                kernels::MiSums* sums, cudaStream_t stream);

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
