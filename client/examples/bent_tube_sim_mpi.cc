// The bent-tube simulation (bent_tube.h) under MPI, steering in situ: each
// rank steps its own box of the grid (halo exchange every step), and every
// --every steps all ranks call the in situ best view (vopt/engine/
// mpi_best_view.h) with their bricks; rank 0 prints the pose. No server, no
// gather of the field. With --check, rank 0 also gathers the field, checks
// it equals the serial simulation's (bent_tube_sim's, stepped alongside)
// and that the pose equals the single CPU engine's on it (exit 1 when not).
// With --servers FILE (the --port-file of `vopt-server --mpi` started with as
// many ranks), every rank also pushes its brick to the server rank of its
// number (Client::PushBrick: the co-located one under
// deploy/slurm/vopt_server_mpi.sbatch) and rank 0 asks the service for the
// best view of the landed step (with --check: equal to the in situ one).
//
//   mpirun -n 4 bent_tube_sim_mpi --frames 4 --check
//   mpirun -n 4 bent_tube_sim_mpi --frames 4 --servers ports.txt
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bent_tube.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"
#include "vopt/client/client.h"
#include "vopt/engine/mpi_best_view.h"

namespace {

using vopt::examples::NodeBox;
using vopt::examples::Simulation;
namespace engine = vopt::engine;

struct Options {
  int n = 40, frames = 4, every = 20, width = 64, height = 64, max_evals = 36;
  bool check = false;
  std::string servers;  // the MPI service's address file
};

[[noreturn]] void Die(const std::string& m) {
  std::fprintf(stderr, "bent_tube_sim_mpi: %s\n", m.c_str());
  MPI_Abort(MPI_COMM_WORLD, 1);
  std::exit(1);
}

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] {
      if (i + 1 >= argc) Die("option " + a + " needs a value");
      return std::atoi(argv[++i]);
    };
    if (a == "--size") o.n = next();
    else if (a == "--frames") o.frames = next();
    else if (a == "--every") o.every = next();
    else if (a == "--width") o.width = next();
    else if (a == "--height") o.height = next();
    else if (a == "--max-evals") o.max_evals = next();
    else if (a == "--check") o.check = true;
    else if (a == "--servers" && i + 1 < argc) o.servers = argv[++i];
    else Die("unknown option " + a + " (--size N --frames F --every K --width W --height H --max-evals E --check "
             "--servers FILE)");
  }
  if (o.n < 16 || o.n > 256) Die("--size must be in [16, 256]");
  if (o.frames < 1 || o.every < 1) Die("--frames and --every must be >= 1");
  return o;
}

NodeBox Intersect(const NodeBox& a, const NodeBox& b) {
  const int x0 = std::max(a.x0, b.x0), y0 = std::max(a.y0, b.y0), z0 = std::max(a.z0, b.z0);
  const int x1 = std::min(a.x0 + a.nx, b.x0 + b.nx), y1 = std::min(a.y0 + a.ny, b.y0 + b.ny),
            z1 = std::min(a.z0 + a.nz, b.z0 + b.nz);
  if (x1 <= x0 || y1 <= y0 || z1 <= z0) return {};
  return {x0, y0, z0, x1 - x0, y1 - y0, z1 - z0};
}

// The halo: every rank sends the owned nodes that lie in another rank's
// stored box, and receives its own halo from the ranks owning it.
void ExchangeHalo(Simulation* sim, const std::vector<NodeBox>& owned, const std::vector<NodeBox>& stored, int rank) {
  std::vector<std::vector<float>> send(owned.size()), recv(owned.size());
  std::vector<MPI_Request> requests;
  for (size_t q = 0; q < owned.size(); ++q) {
    if (static_cast<int>(q) == rank) continue;
    const NodeBox in = Intersect(sim->stored(), owned[q]);
    if (in.count() != 0) {
      recv[q].resize(in.count());
      requests.emplace_back();
      MPI_Irecv(recv[q].data(), static_cast<int>(in.count()), MPI_FLOAT, static_cast<int>(q), 3, MPI_COMM_WORLD,
                &requests.back());
    }
    const NodeBox out = Intersect(stored[q], sim->owned());
    if (out.count() != 0) {
      send[q] = sim->Values(out);
      requests.emplace_back();
      MPI_Isend(send[q].data(), static_cast<int>(out.count()), MPI_FLOAT, static_cast<int>(q), 3, MPI_COMM_WORLD,
                &requests.back());
    }
  }
  MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  for (size_t q = 0; q < owned.size(); ++q) {
    if (!recv[q].empty()) sim->SetValues(Intersect(sim->stored(), owned[q]), recv[q]);
  }
}

// The whole field on rank 0 (--check only).
std::vector<float> Gather(const Simulation& sim, const std::vector<NodeBox>& owned, int rank) {
  const std::vector<float> mine = sim.Field();
  std::vector<int> counts(owned.size()), offsets(owned.size());
  int total = 0;
  for (size_t r = 0; r < owned.size(); ++r) {
    counts[r] = static_cast<int>(owned[r].count());
    offsets[r] = total;
    total += counts[r];
  }
  std::vector<float> all(rank == 0 ? total : 0), whole(rank == 0 ? total : 0);
  MPI_Gatherv(mine.data(), static_cast<int>(mine.size()), MPI_FLOAT, all.data(), counts.data(), offsets.data(),
              MPI_FLOAT, 0, MPI_COMM_WORLD);
  if (rank != 0) return {};
  for (size_t r = 0; r < owned.size(); ++r) {
    const NodeBox& b = owned[r];
    size_t at = offsets[r];
    for (int k = b.z0; k < b.z0 + b.nz; ++k)
      for (int j = b.y0; j < b.y0 + b.ny; ++j)
        for (int i = b.x0; i < b.x0 + b.nx; ++i) whole[i + sim.nx() * (j + static_cast<size_t>(sim.ny()) * k)] = all[at++];
  }
  return whole;
}

// --servers: this rank's client of the server rank of its number; rank 0
// (re)creates the scene with the in situ configuration first.
constexpr const char* kScene = "bent_tube_mpi";

std::unique_ptr<vopt::client::Client> ConnectService(const Options& o, const engine::ViewConfig& config,
                                                     const engine::OptimiserOptions& search, int rank, int ranks) {
  std::ifstream in(o.servers);
  std::vector<std::string> addresses;
  for (std::string l; std::getline(in, l);) {
    if (!l.empty()) addresses.push_back(l);
  }
  if (static_cast<int>(addresses.size()) != ranks) {
    Die("--servers " + o.servers + " lists " + std::to_string(addresses.size()) + " addresses for " +
        std::to_string(ranks) + " ranks (start vopt-server --mpi with as many ranks)");
  }
  auto c = vopt::client::Client::Connect({.address = addresses[rank]});
  if (!c.ok()) Die(c.status().ToString());
  if (rank == 0) {
    vopt::client::SceneSettings s;
    s.camera = config.camera;
    s.metric = config.metric;
    s.optimiser.coarse_views = search.coarse_views;
    s.optimiser.starts = search.starts;
    s.optimiser.max_evals = search.max_evals;
    s.auto_search = vopt::model::AutoSearch::kNever;
    (void)(*c)->DeleteScene(kScene);
    if (auto made = (*c)->CreateScene(kScene, s); !made.ok()) Die(made.status().ToString());
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return std::move(c).value();
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const Options o = Parse(argc, argv);
  const NodeBox g = Simulation::Grid(o.n);
  const engine::mpi::GlobalGrid grid{g.nx, g.ny, g.nz, 1.0f, 1.0f, 1.0f};
  int dims[3] = {0, 0, 0};
  MPI_Dims_create(ranks, 3, dims);
  auto boxes = engine::mpi::EvenDecomposition(grid, dims[0], dims[1], dims[2]);
  if (!boxes.ok()) Die(boxes.status().ToString());
  std::vector<NodeBox> owned, stored;
  for (const auto& b : *boxes) {
    owned.push_back({b.x0, b.y0, b.z0, b.nx, b.ny, b.nz});
    stored.push_back(Simulation(o.n, owned.back()).stored());
  }
  Simulation sim(o.n, owned[rank]);
  // --check: rank 0 also steps the whole grid on its own, so the bricks'
  // halo exchange is checked against the serial simulation too.
  std::optional<Simulation> serial;
  if (o.check && rank == 0) serial.emplace(o.n);

  // The serial example's scene (bent_tube_sim): NaN outside the tube is
  // empty, a fixed range so timesteps compare.
  engine::ViewConfig config;
  config.camera.width = o.width;
  config.camera.height = o.height;
  config.camera.distance = 2.8;
  config.metric.nan_policy = engine::NanPolicy::kEmpty;
  config.metric.fixed_range = true;
  config.metric.range_lo = 0.0;
  config.metric.range_hi = 1.0;
  config.metric.value_bins = 128;
  config.tf = *engine::BuildTransferFunction(engine::DefaultTransferFunctionSpec());
  engine::OptimiserOptions search;
  search.coarse_views = 12;
  search.starts = 2;
  search.max_evals = o.max_evals;
  if (rank == 0) {
    std::printf("simulation: Fisher-KPP front in a bent tube, %dx%dx%d over %d ranks (%dx%dx%d bricks)\n", g.nx,
                g.ny, g.nz, ranks, dims[0], dims[1], dims[2]);
  }
  std::unique_ptr<vopt::client::Client> service;
  if (!o.servers.empty()) service = ConnectService(o, config, search, rank, ranks);
  int64_t step = 0;
  bool all_equal = true;
  for (int frame = 0; frame < o.frames; ++frame) {
    for (int k = 0; k < o.every; ++k, ++step) {
      ExchangeHalo(&sim, owned, stored, rank);
      sim.Step(0.12);
      if (serial) serial->Step(0.12);
    }
    const std::vector<float> field = sim.Field();
    const engine::mpi::Brick brick{grid, (*boxes)[rank], field};
    const double t = MPI_Wtime();
    auto best = engine::mpi::BestView(MPI_COMM_WORLD, brick, config, search, engine::NanPolicy::kEmpty);
    if (!best.ok()) Die(best.status().ToString());
    const double ms = 1e3 * (MPI_Wtime() - t);
    std::string verdict;
    if (o.check) {
      const std::vector<float> whole = Gather(sim, owned, rank);
      if (rank == 0) {
        const std::vector<float> alone = serial->Field();
        const bool same_field = alone.size() == whole.size() &&
                                std::memcmp(alone.data(), whole.data(), whole.size() * sizeof(float)) == 0;
        if (!same_field) Die("the bricks' field differs from the serial simulation's at step " + std::to_string(step));
        engine::Volume v{.nx = g.nx, .ny = g.ny, .nz = g.nz};
        v.data = whole;
        auto cpu = engine::CreateEngine(engine::EngineKind::kCpu, {.threads = 1});
        auto resident = (*cpu)->Upload(v, engine::NanPolicy::kEmpty);
        if (!resident.ok()) Die(resident.status().ToString());
        auto want = engine::FindBestView(
            [&](std::span<const engine::Pose> p) { return (*cpu)->EvaluateViews(**resident, config, p); }, search);
        if (!want.ok()) Die(want.status().ToString());
        const bool equal = std::memcmp(&want->pose, &best->pose, sizeof want->pose) == 0 &&
                           std::memcmp(&want->best.mi.mi_bits, &best->best.mi.mi_bits, sizeof(double)) == 0;
        all_equal = all_equal && equal;
        verdict = equal ? "  = single engine" : "  DIFFERS from the single engine";
      }
    }
    if (service) {
      // Returns once every rank's brick of the step landed.
      const auto& b = (*boxes)[rank];
      auto pushed = service->PushBrick(kScene, step, field.data(), engine::DataType::kF32, {b.nx, b.ny, b.nz},
                                       {b.x0, b.y0, b.z0, {g.nx, g.ny, g.nz}});
      if (!pushed.ok()) Die("rank " + std::to_string(rank) + ": " + pushed.status().ToString());
      if (rank == 0) {
        vopt::client::BestViewRequest req;
        req.warm_start = false;
        req.include_views = false;
        auto got = service->BestView(kScene, req);
        if (!got.ok()) Die(got.status().ToString());
        const bool equal = std::memcmp(&got->pose, &best->pose, sizeof got->pose) == 0 &&
                           std::memcmp(&got->best.mi.mi_bits, &best->best.mi.mi_bits, sizeof(double)) == 0;
        if (o.check) all_equal = all_equal && equal;
        std::printf("step %4lld: service (%s, step %lld) theta %+.4f phi %+.4f  MI %.4f bits%s\n",
                    static_cast<long long>(step), got->info.engine.c_str(), static_cast<long long>(got->info.step),
                    got->pose.theta, got->pose.phi, got->best.mi.mi_bits,
                    equal ? "  = in situ" : "  DIFFERS from in situ");
      }
    }
    if (rank == 0) {
      std::printf("step %4lld (t = %.1f): best view theta %+.4f phi %+.4f  MI %.4f bits (%d evals, %.0f ms)%s\n",
                  static_cast<long long>(step), sim.time(), best->pose.theta, best->pose.phi, best->best.mi.mi_bits,
                  best->evaluations, ms, verdict.c_str());
      std::fflush(stdout);
    }
  }
  MPI_Bcast(&all_equal, 1, MPI_CXX_BOOL, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return all_equal ? 0 : 1;
}
