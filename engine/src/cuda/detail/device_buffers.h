// Device memory of the CUDA engine: the resident volume (with the fast
// path's texture) and the engine's grow-only buffers. Both own raw CUDA
// handles, so they are move-only: a moved-from object owns nothing.
#pragma once

#include <cuda_runtime.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "cuda/detail/cuda_common.h"
#include "vopt/engine/engine.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

// Device buffers that die with the last volume or engine that uses them.
struct DeviceContext {
  int device = 0;
  std::atomic<size_t> resident_bytes{0};
};

class CudaVolume : public ResidentVolume {
 public:
  CudaVolume() = default;
  CudaVolume(const CudaVolume&) = delete;
  CudaVolume& operator=(const CudaVolume&) = delete;
  CudaVolume(CudaVolume&& o);
  CudaVolume& operator=(CudaVolume&& o);
  ~CudaVolume() override { Release(); }

  std::shared_ptr<DeviceContext> ctx;  // null: owns nothing
  uint64_t id = 0;
  float* data = nullptr;
  // The fast path's texture, made on first use (EnsureTexture).
  mutable std::mutex tex_mu;
  mutable cudaArray_t array = nullptr;
  mutable cudaTextureObject_t tex = 0;
  mutable size_t tex_bytes = 0;

 private:
  // Frees the texture, its array and the data, and takes their bytes off
  // ctx's count.
  void Release();
  void Take(CudaVolume& o);
};

// The fast path's texture of `v` (a 3D array, linear filter, clamp
// addressing), made once under v.tex_mu; its bytes are counted in `ctx`.
// `where` names the engine in the error.
Status EnsureTexture(const CudaVolume& v, DeviceContext& ctx, const std::string& where);

// A grow-only buffer in device memory or, with kPinned, page-locked host
// memory (the staging side of async copies).
template <class T, bool kPinned>
struct CudaBuffer {
  T* ptr = nullptr;
  size_t n = 0;

  CudaBuffer() = default;
  CudaBuffer(const CudaBuffer&) = delete;
  CudaBuffer& operator=(const CudaBuffer&) = delete;
  CudaBuffer(CudaBuffer&& o) noexcept : ptr(std::exchange(o.ptr, nullptr)), n(std::exchange(o.n, 0)) {}
  CudaBuffer& operator=(CudaBuffer&& o) noexcept {
    if (this != &o) {
      Release();
      ptr = std::exchange(o.ptr, nullptr);
      n = std::exchange(o.n, 0);
    }
    return *this;
  }
  ~CudaBuffer() { Release(); }

  void Release() {
    if (ptr != nullptr) kPinned ? cudaFreeHost(ptr) : cudaFree(ptr);
    ptr = nullptr;
    n = 0;
  }
  Status Reserve(size_t want) {
    if (want <= n) return Status::Ok();
    Release();
    void* p = nullptr;
    if constexpr (kPinned) {
      VOPT_CUDA(cudaMallocHost(&p, want * sizeof(T)));
    } else {
      VOPT_CUDA(cudaMalloc(&p, want * sizeof(T)));
    }
    ptr = static_cast<T*>(p);
    n = want;
    return Status::Ok();
  }
};
template <class T>
using DeviceBuffer = CudaBuffer<T, false>;
template <class T>
using PinnedBuffer = CudaBuffer<T, true>;

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
