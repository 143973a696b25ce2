// Device memory of the CUDA engine: the resident volume's release and move,
// and the fast path's texture (cuda/detail/device_buffers.h).
#include "cuda/detail/device_buffers.h"

#include <type_traits>

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {

// Compile-time tests: what owns raw CUDA handles cannot be copied (a copy
// would free them twice), only moved.
static_assert(!std::is_copy_constructible_v<CudaVolume> && !std::is_copy_assignable_v<CudaVolume>);
static_assert(std::is_move_constructible_v<CudaVolume> && std::is_move_assignable_v<CudaVolume>);
static_assert(!std::is_copy_constructible_v<DeviceBuffer<float>> && !std::is_copy_assignable_v<DeviceBuffer<float>>);
static_assert(!std::is_copy_constructible_v<PinnedBuffer<float>> && !std::is_copy_assignable_v<PinnedBuffer<float>>);
static_assert(std::is_nothrow_move_constructible_v<DeviceBuffer<float>> &&
              std::is_nothrow_move_assignable_v<DeviceBuffer<float>>);
static_assert(std::is_nothrow_move_constructible_v<PinnedBuffer<float>> &&
              std::is_nothrow_move_assignable_v<PinnedBuffer<float>>);

// The description (ResidentVolume's fields) is copied; the handles and the
// bytes they count move.
CudaVolume::CudaVolume(CudaVolume&& o) : ResidentVolume(o) { Take(o); }

CudaVolume& CudaVolume::operator=(CudaVolume&& o) {
  if (this != &o) {
    Release();
    ResidentVolume::operator=(o);
    Take(o);
  }
  return *this;
}

void CudaVolume::Take(CudaVolume& o) {
  ctx = std::move(o.ctx);  // leaves o.ctx null: o's destructor frees nothing
  id = std::exchange(o.id, 0);
  data = std::exchange(o.data, nullptr);
  array = std::exchange(o.array, nullptr);
  tex = std::exchange(o.tex, 0);
  tex_bytes = std::exchange(o.tex_bytes, 0);
  o.device_bytes = 0;
}

void CudaVolume::Release() {
  if (ctx == nullptr) return;  // moved from
  cudaSetDevice(ctx->device);
  if (tex != 0) cudaDestroyTextureObject(tex);
  if (array != nullptr) cudaFreeArray(array);
  if (data != nullptr) cudaFree(data);
  ctx->resident_bytes -= device_bytes + tex_bytes;
  tex = 0;
  array = nullptr;
  data = nullptr;
  device_bytes = 0;
  tex_bytes = 0;
  ctx.reset();
}

Status EnsureTexture(const CudaVolume& v, DeviceContext& ctx, const std::string& where) {
  std::lock_guard<std::mutex> lock(v.tex_mu);
  if (v.tex != 0) return Status::Ok();
  const size_t bytes = static_cast<size_t>(v.nx) * v.ny * v.nz * sizeof(float);
  size_t free_b = 0, total_b = 0;
  VOPT_CUDA(cudaMemGetInfo(&free_b, &total_b));
  if (bytes + (128ull << 20) > free_b) {
    return ResourceExhausted("fast sampling needs a " + Gib(static_cast<double>(bytes)) +
                             " texture copy of the volume; " + Gib(static_cast<double>(free_b)) +
                             " free on " + where + ": use sampling=exact");
  }
  const cudaChannelFormatDesc fmt = cudaCreateChannelDesc<float>();
  const cudaExtent ext = make_cudaExtent(v.nx, v.ny, v.nz);
  VOPT_CUDA(cudaMalloc3DArray(&v.array, &fmt, ext));
  v.tex_bytes = bytes;
  ctx.resident_bytes += bytes;
  cudaMemcpy3DParms cp{};
  cp.srcPtr = make_cudaPitchedPtr(v.data, v.nx * sizeof(float), v.nx, v.ny);
  cp.dstArray = v.array;
  cp.extent = ext;
  cp.kind = cudaMemcpyDeviceToDevice;
  VOPT_CUDA(cudaMemcpy3D(&cp));
  VOPT_CUDA(cudaStreamSynchronize(cudaStreamLegacy));  // device-to-device copies return at once
  cudaResourceDesc res{};
  res.resType = cudaResourceTypeArray;
  res.res.array.array = v.array;
  cudaTextureDesc td{};
  td.addressMode[0] = td.addressMode[1] = td.addressMode[2] = cudaAddressModeClamp;
  td.filterMode = cudaFilterModeLinear;
  td.readMode = cudaReadModeElementType;
  td.normalizedCoords = 0;
  VOPT_CUDA(cudaCreateTextureObject(&v.tex, &res, &td, nullptr));
  return Status::Ok();
}

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail
