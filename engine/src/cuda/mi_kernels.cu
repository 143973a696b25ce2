// MI on the device, in kernels/mi.h's order (so the bits equal the CPU
// engine's): three launches over the chunk's dense histograms, grid
// (column blocks, row tiles, views) for the first two. See docs/gpu.md,
// "The joint histogram".
#include "cuda/detail/mi_kernels.h"

#include "cuda/detail/warp_sum.cuh"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {
namespace {

constexpr int kMiColumns = 256;   // columns per block of the tile kernels
constexpr int kMiThreads = 256;   // threads of the per-view sums kernel
using kernels::kMiTileRows;

// Integer marginals, N and Kxy: exact, so atomics in any order are fine.
__global__ void __launch_bounds__(kMiColumns)
    MarginalsKernel(const unsigned long long* __restrict__ hist, int vb, int cb, MiScratch m) {
  const int view = blockIdx.z, x0 = blockIdx.y * kMiTileRows;
  const int y = blockIdx.x * kMiColumns + threadIdx.x;
  const unsigned long long* h = hist + static_cast<size_t>(view) * vb * cb;
  const int warp = threadIdx.x >> 5, lane = threadIdx.x & 31;
  __shared__ unsigned long long row_part[kMiColumns / 32][kMiTileRows];
  unsigned long long column = 0, occupied = 0;
  for (int r = 0; r < kMiTileRows; ++r) {
    const int x = x0 + r;
    const unsigned long long c = (x < vb && y < cb) ? h[static_cast<size_t>(x) * cb + y] : 0ull;
    column += c;
    occupied += c != 0ull;
    unsigned long long row = 0;
    if (__any_sync(0xffffffffu, c != 0ull)) row = WarpSum(c);
    if (lane == 0) row_part[warp][r] = row;
  }
  __syncthreads();
  if (threadIdx.x < kMiTileRows && x0 + static_cast<int>(threadIdx.x) < vb) {
    unsigned long long row = 0;
    for (int w = 0; w < kMiColumns / 32; ++w) row += row_part[w][threadIdx.x];
    if (row != 0ull) atomicAdd(m.jx + static_cast<size_t>(view) * vb + x0 + threadIdx.x, row);
  }
  if (y < cb && column != 0ull) atomicAdd(m.jy + static_cast<size_t>(view) * cb + y, column);
  column = WarpSum(column);
  occupied = WarpSum(occupied);
  if (lane == 0 && column != 0ull) {
    atomicAdd(m.totals + 2 * view, column);
    atomicAdd(m.totals + 2 * view + 1, occupied);
  }
}

// One thread per (tile, column): that column's cell terms in ascending row.
__global__ void __launch_bounds__(kMiColumns)
    CellTermsKernel(const unsigned long long* __restrict__ hist, int vb, int cb, MiScratch m) {
  const int view = blockIdx.z, tile = blockIdx.y, x0 = tile * kMiTileRows;
  const int y = blockIdx.x * kMiColumns + threadIdx.x;
  __shared__ unsigned long long s_jx[kMiTileRows];
  if (threadIdx.x < kMiTileRows) {
    const int x = x0 + threadIdx.x;
    s_jx[threadIdx.x] = x < vb ? m.jx[static_cast<size_t>(view) * vb + x] : 0ull;
  }
  __syncthreads();
  const unsigned long long n = m.totals[2 * view];
  if (y >= cb || n == 0ull) return;
  const unsigned long long* h = hist + static_cast<size_t>(view) * vb * cb;
  const unsigned long long column = m.jy[static_cast<size_t>(view) * cb + y];
  double mi = 0.0, hxy = 0.0;
  if (column != 0ull) {
    const int rows = min(kMiTileRows, vb - x0);
    for (int r = 0; r < rows; ++r) {
      const unsigned long long c = h[static_cast<size_t>(x0 + r) * cb + y];
      if (c == 0ull) continue;
      mi = mi + kernels::MiCellTerm(c, s_jx[r], column, n);
      hxy = hxy + kernels::EntropyTerm(c, n);
    }
  }
  const size_t i = static_cast<size_t>(view) * m.partials + static_cast<size_t>(tile) * cb + y;
  m.mi[i] = mi;
  m.hxy[i] = hxy;
}

// kernels::PairwiseSum of term(0..len-1) across the block: one aligned
// power-of-two run per thread, then a tree across threads.
template <class Term>
__device__ double BlockPairwiseSum(size_t len, Term term, double* red) {
  size_t padded = 1;
  while (padded < len) padded <<= 1;
  const size_t run = padded > kMiThreads ? padded / kMiThreads : 1;
  kernels::PairwiseSum s;
  const size_t first = threadIdx.x * run;
  for (size_t i = first; i < first + run && i < len; ++i) s.Add(term(i));
  red[threadIdx.x] = s.Total();
  __syncthreads();
  for (int stride = 1; stride < kMiThreads; stride *= 2) {
    if ((threadIdx.x & (2 * stride - 1)) == 0) red[threadIdx.x] = red[threadIdx.x] + red[threadIdx.x + stride];
    __syncthreads();
  }
  const double total = red[0];
  __syncthreads();  // red is reused by the next sum
  return total;
}

template <class Pred>
__device__ unsigned long long BlockCount(size_t len, Pred pred, unsigned long long* shared_count) {
  if (threadIdx.x == 0) *shared_count = 0;
  __syncthreads();
  unsigned long long mine = 0;
  for (size_t i = threadIdx.x; i < len; i += kMiThreads) mine += pred(i) ? 1 : 0;
  atomicAdd(shared_count, mine);
  __syncthreads();
  const unsigned long long total = *shared_count;
  __syncthreads();
  return total;
}

// One block per view: the four pairwise sums and Kx, Ky.
__global__ void __launch_bounds__(kMiThreads)
    MiSumsKernel(int vb, int cb, MiScratch m, kernels::MiSums* out) {
  const int view = blockIdx.x;
  __shared__ double red[kMiThreads];
  __shared__ unsigned long long count;
  kernels::MiSums r{};
  r.samples = m.totals[2 * view];
  r.occupied_cells = m.totals[2 * view + 1];
  if (r.samples != 0ull) {
    const unsigned long long n = r.samples;
    const unsigned long long* jx = m.jx + static_cast<size_t>(view) * vb;
    const unsigned long long* jy = m.jy + static_cast<size_t>(view) * cb;
    const double* mi = m.mi + static_cast<size_t>(view) * m.partials;
    const double* hxy = m.hxy + static_cast<size_t>(view) * m.partials;
    r.mi = BlockPairwiseSum(m.partials, [&](size_t i) { return mi[i]; }, red);
    r.h_xy = BlockPairwiseSum(m.partials, [&](size_t i) { return hxy[i]; }, red);
    r.h_x = BlockPairwiseSum(static_cast<size_t>(vb), [&](size_t i) {
      return jx[i] != 0ull ? kernels::EntropyTerm(jx[i], n) : 0.0;
    }, red);
    r.h_y = BlockPairwiseSum(static_cast<size_t>(cb), [&](size_t i) {
      return jy[i] != 0ull ? kernels::EntropyTerm(jy[i], n) : 0.0;
    }, red);
    r.occupied_x = BlockCount(static_cast<size_t>(vb), [&](size_t i) { return jx[i] != 0ull; }, &count);
    r.occupied_y = BlockCount(static_cast<size_t>(cb), [&](size_t i) { return jy[i] != 0ull; }, &count);
  }
  if (threadIdx.x == 0) out[view] = r;
}

}  // namespace

Status LaunchMi(const unsigned long long* hist, int vb, int cb, size_t views, const MiScratch& m,
                kernels::MiSums* sums, cudaStream_t stream) {
  const dim3 tiles((cb + kMiColumns - 1) / kMiColumns, kernels::MiTiles(vb), static_cast<unsigned>(views));
  MarginalsKernel<<<tiles, kMiColumns, 0, stream>>>(hist, vb, cb, m);
  VOPT_CUDA(cudaGetLastError());
  CellTermsKernel<<<tiles, kMiColumns, 0, stream>>>(hist, vb, cb, m);
  VOPT_CUDA(cudaGetLastError());
  MiSumsKernel<<<static_cast<unsigned>(views), kMiThreads, 0, stream>>>(vb, cb, m, sums);
  VOPT_CUDA(cudaGetLastError());
  return Status::Ok();
}

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
