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

// LINEAR binning's targets (LinearSink): a run's sum, up to 255 samples x
// 2^24 < 2^32.
struct GlobalTarget {
  unsigned long long* counts;
  __device__ void Add(unsigned cell, unsigned long long n) { atomicAdd(counts + cell, n); }
};

// The diagnostic kNoFlush: the sums are made and tested, never written
// (n is never 2^31 - 1 in practice; the compiler cannot know).
struct InertTarget {
  unsigned long long* counts;
  __device__ void Add(unsigned cell, unsigned long long n) {
    if (n == 0x7fffffffull) atomicAdd(counts + cell, 1ull);
  }
};

// The diagnostic kNoFlush's sink: kernels::LinearRunSink's runs (the same
// sums, the same flushes) for the LINEAR kernel instance only (Count,
// NEAREST's path, is never called there), the run's lower corner kept as its
// cell (x0, (r0 L + g0) L + b0), which names the corner one to one.
template <class Target>
struct LeanLinearRunSink {
  static constexpr uint32_t kMaxRun = 255u;
  Target target;
  int colour_bins;
  unsigned base = 0xffffffffu;  // no run
  uint32_t samples = 0;
  unsigned sum[16] = {};
  int levels = 0;
  __device__ void Count(int /*x*/, int /*y*/) {}
  __device__ void CountLinear(const kernels::LinearBins& l) {
    const unsigned cell = kernels::CornerCell(l, 0, colour_bins);
    if (cell != base || samples == kMaxRun) {
      Flush();
      base = cell;
      levels = l.levels;
    }
    ++samples;
    kernels::ForEachCorner(l, [&](int c, uint32_t w) { sum[c] += w; });
  }
  __device__ unsigned Cell(int c) const {
    return base + static_cast<unsigned>((c >> 3) * colour_bins + ((c >> 2) & 1) * levels * levels +
                                        ((c >> 1) & 1) * levels + (c & 1));
  }
  __device__ void Flush() {
    if (samples == 0) return;
#pragma unroll
    for (int c = 0; c < 16; ++c) {
      if (sum[c] != 0) target.Add(Cell(c), sum[c]);
      sum[c] = 0;
    }
    samples = 0;
    base = 0xffffffffu;
  }
};

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
