// The histogram sinks of the measurement variants (docs/gpu.md, "Variants"):
// `global` (one atomic per counted sample) and `shared` (a per-block
// shared-memory table). MarchKernel names them in branches the production
// engine never instantiates; only the variants build (VOPT_CUDA_VARIANTS)
// launches them.
#pragma once

#include "cuda/detail/cuda_common.h"
#include "kernels/march.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

constexpr int kHashSlots = 2048;    // per block: 16 KiB of keys + counts
constexpr int kHashProbes = 32;

struct GlobalSink {
  unsigned long long* counts;
  int colour_bins;
  __device__ void Count(int x, int y) {
    atomicAdd(counts + static_cast<size_t>(x) * colour_bins + y, 1ull);
  }
  __device__ void CountLinear(const kernels::LinearBins& l) {
    kernels::ForEachCorner(l, [&](int c, uint32_t w) {
      atomicAdd(counts + kernels::CornerCell(l, c, colour_bins), static_cast<unsigned long long>(w));
    });
  }
};

// Open-addressing table of (cell + 1 -> count) in shared memory, a
// RunLengthSink target. Keys only ever go from 0 to a cell, so a stale read
// of 0 is settled by the CAS.
struct SharedTable {
  unsigned* keys;
  unsigned* vals;
  unsigned long long* counts;  // the view's global histogram (overflow, flush)

  __device__ void Add(unsigned cell, unsigned n) {
    const unsigned key = cell + 1u;
    unsigned h = (cell * 2654435761u) >> (32 - 11);  // log2(kHashSlots) = 11
    for (int probe = 0; probe < kHashProbes; ++probe) {
      unsigned k = reinterpret_cast<volatile unsigned*>(keys)[h];
      if (k == 0u) {
        k = atomicCAS(keys + h, 0u, key);
        if (k == 0u) k = key;
      }
      if (k == key) {
        atomicAdd(vals + h, n);
        return;
      }
      h = (h + 1u) & (kHashSlots - 1);
    }
    atomicAdd(counts + cell, static_cast<unsigned long long>(n));  // table full here
  }
};

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
