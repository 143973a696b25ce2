// The only source that knows whether CUDA was compiled in.
#include "cpu/cpu_engine.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/engine.h"
#ifdef VOPT_HAVE_CUDA
#include "cuda/cuda_engine.h"
#endif

namespace vopt::engine {

const char* ToString(EngineKind k) {
  switch (k) {
    case EngineKind::kAuto: return "auto";
    case EngineKind::kCpu: return "cpu";
    case EngineKind::kCuda: return "cuda";
  }
  return "auto";
}

StatusOr<EngineKind> ParseEngineKind(const std::string& s) {
  if (s == "auto") return EngineKind::kAuto;
  if (s == "cpu") return EngineKind::kCpu;
  if (s == "cuda") return EngineKind::kCuda;
  return InvalidArgument("engine '" + Printable(s) + "' unknown: expected auto, cpu or cuda");
}

bool CudaCompiledIn() {
#ifdef VOPT_HAVE_CUDA
  return true;
#else
  return false;
#endif
}

StatusOr<std::unique_ptr<Engine>> CreateEngine(EngineKind kind, const EngineOptions& options,
                                               std::string* note) {
  if (kind == EngineKind::kCpu) return MakeCpuEngine(options);
#ifdef VOPT_HAVE_CUDA
  auto cuda = MakeCudaEngine(options);
  if (cuda.ok() || kind == EngineKind::kCuda) return cuda;
  if (note != nullptr) *note = "cuda engine unavailable (" + cuda.status().message() + "): using the cpu engine";
#else
  if (kind == EngineKind::kCuda) {
    return Unimplemented("cuda engine not compiled in: rebuild with VOPT_ENABLE_CUDA=ON");
  }
  if (note != nullptr) *note = "cuda engine not compiled in: using the cpu engine";
#endif
  return MakeCpuEngine(options);
}

}  // namespace vopt::engine
