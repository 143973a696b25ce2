// The outside yardstick for the march kernel (issue 17, docs/benchmarks.md
// "March against a minimal caster"): a minimal texture ray caster of the
// kind every volume renderer starts from, on the same volumes, image and
// step as gpu_bench, so the engine's G samples/s can be read against it in
// the same run. One thread a pixel, 16 views a launch, hardware-filtered
// 3-D texture, a 256-entry TF texture, front-to-back compositing, no empty
// space skipping and no early termination (every sample of every ray is
// marched), optionally with a run-length joint histogram in global memory
// (value bin x colour bin, atomics only when the cell changes).
//
//   texture_caster [--size N (256)] [--image W (512)] [--views V (16)] [--reps R (7)]
//
// Prints, per volume (synth, ironprot-up) and mode (render, +histogram): ms per
// launch (median of R), samples per launch and G samples/s.
#include <cuda_runtime.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_volumes.h"
#include "sample_stats.h"
#include "test_util.h"
#include "vopt/engine/io.h"

namespace {

using vopt::testing::Median;

#define CHECK(x)                                                                        \
  do {                                                                                  \
    const cudaError_t e_ = (x);                                                         \
    if (e_ != cudaSuccess) {                                                            \
      std::fprintf(stderr, "texture_caster: %s: %s\n", #x, cudaGetErrorString(e_));     \
      std::exit(1);                                                                     \
    }                                                                                   \
  } while (0)

constexpr int kValueBins = 512, kLevels = 8, kColourBins = kLevels * kLevels * kLevels;

struct Args {
  cudaTextureObject_t vol, tf;
  int n, width, height, views;
  float lo, inv_range, step;
  unsigned long long* samples;
  unsigned long long* hist;  // null: render only
  float4* image;
};

__device__ void FlushRun(unsigned long long* hist, unsigned cell, unsigned count) {
  if (count > 0) atomicAdd(hist + cell, static_cast<unsigned long long>(count));
}

__global__ void Cast(Args a) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x, y = blockIdx.y * blockDim.y + threadIdx.y;
  const int view = blockIdx.z;
  if (x >= a.width || y >= a.height) return;
  // Orthographic camera orbiting the box's centre, image side = the diagonal.
  const float theta = 6.2831853f * view / a.views, phi = 0.3f;
  const float3 d = make_float3(cosf(phi) * sinf(theta), sinf(phi), cosf(phi) * cosf(theta));
  const float3 right = make_float3(cosf(theta), 0.0f, -sinf(theta));
  const float3 up = make_float3(d.y * right.z - d.z * right.y, d.z * right.x - d.x * right.z,
                                d.x * right.y - d.y * right.x);
  const float half = 0.5f * (a.n - 1), diag = 1.7320508f * (a.n - 1);
  const float u = ((x + 0.5f) / a.width - 0.5f) * diag, v = ((y + 0.5f) / a.height - 0.5f) * diag;
  const float3 o = make_float3(half + u * right.x + v * up.x - d.x * diag, half + u * right.y + v * up.y - d.y * diag,
                               half + u * right.z + v * up.z - d.z * diag);
  // Slab test against [0, n-1]^3.
  float t0 = 0.0f, t1 = 1e30f;
  const float oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z};
  for (int k = 0; k < 3; ++k) {
    const float inv = 1.0f / dd[k];
    float ta = (0.0f - oo[k]) * inv, tb = (a.n - 1 - oo[k]) * inv;
    if (ta > tb) { const float s = ta; ta = tb; tb = s; }
    t0 = fmaxf(t0, ta);
    t1 = fminf(t1, tb);
  }
  float4 c = make_float4(0, 0, 0, 0);
  unsigned marched = 0, run_cell = 0, run_len = 0;
  for (float t = t0; t <= t1; t += a.step) {
    const float gx = o.x + t * d.x, gy = o.y + t * d.y, gz = o.z + t * d.z;
    const float s = tex3D<float>(a.vol, gx + 0.5f, gy + 0.5f, gz + 0.5f);
    const float vn = fminf(fmaxf((s - a.lo) * a.inv_range, 0.0f), 1.0f);
    const float4 rgba = tex1D<float4>(a.tf, vn * 255.0f + 0.5f);
    const float w = (1.0f - c.w) * rgba.w;
    c.x += w * rgba.x;
    c.y += w * rgba.y;
    c.z += w * rgba.z;
    c.w += w;
    ++marched;
    if (a.hist != nullptr) {
      const unsigned vb = min(static_cast<unsigned>(vn * kValueBins), kValueBins - 1u);
      const float inv = c.w > 0.0f ? 1.0f / c.w : 0.0f;
      const unsigned r = min(static_cast<unsigned>(c.x * inv * kLevels), kLevels - 1u);
      const unsigned g = min(static_cast<unsigned>(c.y * inv * kLevels), kLevels - 1u);
      const unsigned b = min(static_cast<unsigned>(c.z * inv * kLevels), kLevels - 1u);
      const unsigned cell = vb * kColourBins + (r * kLevels + g) * kLevels + b;
      if (cell != run_cell) {
        FlushRun(a.hist + static_cast<size_t>(view) * kValueBins * kColourBins, run_cell, run_len);
        run_cell = cell;
        run_len = 0;
      }
      ++run_len;
    }
  }
  if (a.hist != nullptr) FlushRun(a.hist + static_cast<size_t>(view) * kValueBins * kColourBins, run_cell, run_len);
  // One atomic a warp for the sample count.
  for (int off = 16; off > 0; off /= 2) marched += __shfl_down_sync(__activemask(), marched, off);
  if ((threadIdx.x + threadIdx.y * blockDim.x) % 32 == 0) atomicAdd(a.samples, static_cast<unsigned long long>(marched));
  if (view == 0) a.image[y * a.width + x] = c;
}

}  // namespace

int main(int argc, char** argv) {
  int n = 256, width = 512, views = 16, reps = 7;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string f = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (f == "--size") n = v;
    else if (f == "--image") width = v;
    else if (f == "--views") views = v;
    else if (f == "--reps") reps = v;
    else {
      std::fprintf(stderr, "texture_caster: unknown flag %s\n", f.c_str());
      return 2;
    }
  }
  cudaDeviceProp prop{};
  CHECK(cudaGetDeviceProperties(&prop, 0));
  std::printf("texture_caster: %s, %d^3, %d^2, %d views a launch, step 0.5, median of %d\n", prop.name, n, width,
              views, reps);
  // The TF: a rainbow ramp of opacity 0.05..0.3 (the engine's default TF is
  // similar in shape; the caster's cost does not depend on its colours).
  std::vector<float4> tf(256);
  for (int i = 0; i < 256; ++i) {
    const float t = i / 255.0f;
    tf[i] = make_float4(t, 1.0f - std::fabs(2 * t - 1), 1.0f - t, 0.05f + 0.25f * t);
  }
  cudaArray_t tf_array;
  const cudaChannelFormatDesc f4 = cudaCreateChannelDesc<float4>();
  CHECK(cudaMallocArray(&tf_array, &f4, 256));
  CHECK(cudaMemcpy2DToArray(tf_array, 0, 0, tf.data(), 256 * sizeof(float4), 256 * sizeof(float4), 1,
                            cudaMemcpyHostToDevice));
  cudaResourceDesc tres{};
  tres.resType = cudaResourceTypeArray;
  tres.res.array.array = tf_array;
  cudaTextureDesc tdesc{};
  tdesc.addressMode[0] = cudaAddressModeClamp;
  tdesc.filterMode = cudaFilterModeLinear;
  tdesc.readMode = cudaReadModeElementType;
  cudaTextureObject_t tf_tex;
  CHECK(cudaCreateTextureObject(&tf_tex, &tres, &tdesc, nullptr));
  unsigned long long *samples, *hist;
  float4* image;
  CHECK(cudaMalloc(&samples, sizeof(unsigned long long)));
  CHECK(cudaMalloc(&hist, static_cast<size_t>(views) * kValueBins * kColourBins * sizeof(unsigned long long)));
  CHECK(cudaMalloc(&image, static_cast<size_t>(width) * width * sizeof(float4)));
  for (const char* kind : {"synth", "ironprot-up"}) {
    vopt::engine::Volume host;
    if (std::strcmp(kind, "synth") == 0) {
      host = vopt::bench::Synthetic(n);
    } else {
      auto src = vopt::engine::ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
      if (!src.ok()) {
        std::fprintf(stderr, "texture_caster: %s\n", src.status().ToString().c_str());
        return 1;
      }
      host = vopt::bench::Upsample(src.value(), n);
    }
    const auto [lo, hi] = std::minmax_element(host.data.begin(), host.data.end());
    cudaArray_t arr;
    const cudaChannelFormatDesc f1 = cudaCreateChannelDesc<float>();
    const cudaExtent ext = make_cudaExtent(n, n, n);
    CHECK(cudaMalloc3DArray(&arr, &f1, ext));
    cudaMemcpy3DParms cp{};
    cp.srcPtr = make_cudaPitchedPtr(host.data.data(), n * sizeof(float), n, n);
    cp.dstArray = arr;
    cp.extent = ext;
    cp.kind = cudaMemcpyHostToDevice;
    CHECK(cudaMemcpy3D(&cp));
    cudaResourceDesc res{};
    res.resType = cudaResourceTypeArray;
    res.res.array.array = arr;
    cudaTextureDesc desc{};
    for (int k = 0; k < 3; ++k) desc.addressMode[k] = cudaAddressModeClamp;
    desc.filterMode = cudaFilterModeLinear;
    desc.readMode = cudaReadModeElementType;
    cudaTextureObject_t vol;
    CHECK(cudaCreateTextureObject(&vol, &res, &desc, nullptr));
    for (const bool with_hist : {false, true}) {
      Args a{vol, tf_tex, n, width, width, views, *lo, 1.0f / std::max(1e-30f, *hi - *lo), 0.5f, samples,
             with_hist ? hist : nullptr, image};
      const dim3 block(16, 16), grid((width + 15) / 16, (width + 15) / 16, views);
      std::vector<double> ms;
      unsigned long long count = 0;
      cudaEvent_t e0, e1;
      CHECK(cudaEventCreate(&e0));
      CHECK(cudaEventCreate(&e1));
      for (int r = 0; r <= reps; ++r) {  // the first launch warms up
        CHECK(cudaMemset(samples, 0, sizeof(unsigned long long)));
        if (with_hist) {
          CHECK(cudaMemset(hist, 0, static_cast<size_t>(views) * kValueBins * kColourBins * sizeof(unsigned long long)));
        }
        CHECK(cudaEventRecord(e0));
        Cast<<<grid, block>>>(a);
        CHECK(cudaEventRecord(e1));
        CHECK(cudaEventSynchronize(e1));
        CHECK(cudaGetLastError());
        float t = 0;
        CHECK(cudaEventElapsedTime(&t, e0, e1));
        if (r > 0) ms.push_back(t);
        CHECK(cudaMemcpy(&count, samples, sizeof count, cudaMemcpyDeviceToHost));
      }
      const double m = Median(ms);
      std::printf("| %s | %s | %.3f ms a launch (%.3f a view) | %.0f M samples | %.1f G samples/s |\n", kind,
                  with_hist ? "render + run-length histogram" : "render only", m, m / views, count / 1e6,
                  count / (m * 1e6));
      CHECK(cudaEventDestroy(e0));
      CHECK(cudaEventDestroy(e1));
    }
    CHECK(cudaDestroyTextureObject(vol));
    CHECK(cudaFreeArray(arr));
  }
  return 0;
}
