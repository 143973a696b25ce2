// The variants build's part of the CUDA engine (cuda_variants.h,
// cuda/detail/variants.h): gpu_bench's kernel variants by environment and
// its kernel timer. Compiled into vopt_engine_cuda_variants only.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <string>

#include "cuda/cuda_variants.h"
#include "cuda/detail/variants.h"

namespace vopt::engine::cuda_detail {
inline namespace VOPT_CUDA_BUILD {
namespace {

std::atomic<double> g_last_kernel_ms{0.0};

// One of `choices` from the diagnostic variable `name`; index 0 (the
// default) when it is unset or empty. Any other value is refused, so a typo
// never measures the default under another name.
StatusOr<int> EnvChoice(const char* name, std::initializer_list<const char*> choices) {
  const char* e = std::getenv(name);
  if (e == nullptr || *e == '\0') return 0;
  std::string allowed;
  int k = 0;
  for (const char* c : choices) {
    if (std::strcmp(e, c) == 0) return k;
    allowed += (k == 0 ? "" : k + 1 == static_cast<int>(choices.size()) ? " or " : ", ") + std::string(c);
    ++k;
  }
  return InvalidArgument(std::string(name) + "=" + e + " invalid: expected " + allowed);
}

}  // namespace

// Defaults from run 4 (H100, a5211a1): `run` with 8x8 blocks in centre-first
// order passed the GPU conformance suite and was the fastest at 256^3 / 512^2
// in batches (0.265 ms per view on synth256 against 0.293 for shared/256/row)
// and in the best-view search (32.5 against 40.4 ms on synth256, 19.7
// against 41.2 on ironprot-up256). The others stay for measurement.
Status ShapeFromEnv(const kernels::MarchParams& params, MarchShape* shape) {
  constexpr Hist kHists[] = {Hist::kRun, Hist::kShared, Hist::kGlobal, Hist::kNone};
  VOPT_ASSIGN_OR_RETURN(const int h, EnvChoice("VOPT_CUDA_HIST", {"run", "shared", "global", "none"}));
  constexpr int kBlocks[] = {64, 32, 256};
  VOPT_ASSIGN_OR_RETURN(const int b, EnvChoice("VOPT_CUDA_BLOCK", {"64", "32", "256"}));
  VOPT_ASSIGN_OR_RETURN(const int o, EnvChoice("VOPT_CUDA_ORDER", {"centre", "row"}));
  // LINEAR binning's sink (march_kernel.h, LinearSink); the first is the
  // production engine's.
  constexpr LinearSink kLinear[] = {LinearSink::kRun128, LinearSink::kRun, LinearSink::kNoFlush};
  static_assert(kLinear[0] == kDefaultLinearSink);
  VOPT_ASSIGN_OR_RETURN(const int l, EnvChoice("VOPT_CUDA_LINEAR", {"run128", "run", "noflush"}));
  shape->hist = kHists[h];
  shape->linear = kLinear[l];
  shape->block_threads = kBlocks[b];
  shape->centre_first = o == 0;
  // Per-block counts live in 32-bit shared slots: the block's samples
  // must stay below 2^32 (a bound: the box diagonal over the step).
  const double diag = std::sqrt(static_cast<double>(params.box_hi.x) * params.box_hi.x +
                                static_cast<double>(params.box_hi.y) * params.box_hi.y +
                                static_cast<double>(params.box_hi.z) * params.box_hi.z);
  const double per_ray = diag / params.step + 2.0;
  if (per_ray * kBlockThreads >= 4.0e9 && shape->hist == Hist::kShared) shape->hist = Hist::kRun;
  return Status::Ok();
}

KernelTimer::~KernelTimer() {
  if (start_ != nullptr) cudaEventDestroy(start_);
  if (stop_ != nullptr) cudaEventDestroy(stop_);
}

Status KernelTimer::Init() {
  VOPT_CUDA(cudaEventCreate(&start_));
  VOPT_CUDA(cudaEventCreate(&stop_));
  return Status::Ok();
}

Status KernelTimer::Start(cudaStream_t stream) {
  VOPT_CUDA(cudaEventRecord(start_, stream));
  return Status::Ok();
}

Status KernelTimer::Stop(cudaStream_t stream) {
  VOPT_CUDA(cudaEventRecord(stop_, stream));
  return Status::Ok();
}

Status KernelTimer::ElapsedMs(float* ms) {
  VOPT_CUDA(cudaEventElapsedTime(ms, start_, stop_));
  return Status::Ok();
}

void RecordBatchKernelMs(double ms) { g_last_kernel_ms = ms; }

}  // namespace VOPT_CUDA_BUILD
}  // namespace vopt::engine::cuda_detail

namespace vopt::engine::cuda_variants {

double LastKernelMs() { return cuda_detail::g_last_kernel_ms.load(); }

}  // namespace vopt::engine::cuda_variants
