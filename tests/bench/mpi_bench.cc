// The MPI engine's exchange: bytes and time per view for the rank count it
// runs under (mpirun -n N mpi_bench [n] [image] [views]), against the single
// CPU engine (one thread) on rank 0. The ranks split the volume evenly over
// MPI_Dims_create's grid. Prints one TSV row per colour mode, figures per
// view: wall time; the slowest rank's march, exchange and reduction times;
// ray-state bytes and messages summed over ranks; reduction bytes summed
// over ranks; and the most waits for states on any rank. docs/benchmarks.md
// ("The MPI engine") has the numbers and the scaling model built on them.
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "synthetic.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/mpi.h"
#include "vopt/engine/view_sets.h"

using namespace vopt;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const int n = argc > 1 ? std::atoi(argv[1]) : 96;
  const int image = argc > 2 ? std::atoi(argv[2]) : 128;
  const int views = argc > 3 ? std::atoi(argv[3]) : 16;
  const engine::Volume v = testing::MakeBlobs(n);
  engine::ViewConfig c;
  c.camera.width = c.camera.height = image;
  c.tf = *engine::BuildTransferFunction(engine::DefaultTransferFunctionSpec());
  const std::vector<engine::Pose> poses = engine::FibonacciViews(views);

  auto mpi = engine::mpi::CreateMpiEngine(MPI_COMM_WORLD);
  if (!mpi.ok()) {
    fprintf(stderr, "%s\n", mpi.status().ToString().c_str());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  auto mv = (*mpi)->Upload(v, engine::NanPolicy::kReject);
  std::unique_ptr<engine::Engine> single;
  std::shared_ptr<const engine::ResidentVolume> sv;
  if (rank == 0) {
    auto created = engine::CreateEngine(engine::EngineKind::kCpu, {.threads = 1});
    single = std::move(*created);
    sv = *single->Upload(v, engine::NanPolicy::kReject);
    printf("# mpi_bench: %d^3 blobs, %dx%d image, %d views, %d ranks\n", n, image, image, views, ranks);
    printf("ranks\tcolour\tsingle_ms\tmpi_ms\tmarch_ms\texchange_ms\treduce_ms\tstate_bytes\tstate_msgs\treduce_bytes\trounds\tequal\n");
  }
  for (engine::ColourMode colour : {engine::ColourMode::kComposite, engine::ColourMode::kSample}) {
    c.metric.colour = colour;
    double single_ms = 0.0;
    std::vector<engine::ViewResult> want;
    if (rank == 0) {
      const auto t = Clock::now();
      want = *single->EvaluateViews(*sv, c, poses);
      single_ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count() / views;
    }
    (void)(*mpi)->EvaluateViews(**mv, c, poses);  // warm-up
    MPI_Barrier(MPI_COMM_WORLD);
    const auto t = Clock::now();
    const auto got = *(*mpi)->EvaluateViews(**mv, c, poses);
    const double mpi_ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count() / views;
    const engine::mpi::ExchangeStats s = (*mpi)->last_exchange();
    double times[3] = {s.march_ms / views, s.exchange_ms / views, s.reduce_ms / views};
    uint64_t sums[3] = {s.state_bytes, s.state_messages, s.reduce_bytes};
    int rounds = s.rounds;
    MPI_Allreduce(MPI_IN_PLACE, times, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, sums, 3, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &rounds, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (rank == 0) {
      bool equal = want.size() == got.size();
      for (size_t i = 0; equal && i < want.size(); ++i) {
        equal = std::memcmp(&want[i].mi.mi_bits, &got[i].mi.mi_bits, sizeof(double)) == 0;
      }
      // The single engine's time only alone: other ranks waiting in MPI share the cores.
      char single_text[32] = "-";
      if (ranks == 1) snprintf(single_text, sizeof single_text, "%.2f", single_ms);
      printf("%d\t%s\t%s\t%.2f\t%.2f\t%.2f\t%.2f\t%.0f\t%.1f\t%.0f\t%d\t%s\n", ranks, engine::ToString(colour),
             single_text, mpi_ms, times[0], times[1], times[2], double(sums[0]) / views, double(sums[1]) / views,
             double(sums[2]) / views, rounds, equal ? "yes" : "NO");
    }
  }
  mpi->reset();
  MPI_Finalize();
  return 0;
}
