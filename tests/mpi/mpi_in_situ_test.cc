// The in situ call on the shared volumes (data/) split 2 x 2 x 1 over 4
// ranks: each rank passes only its own nodes, and the pose (C++ and C
// forms) is the single CPU engine's on the whole volume, bit for bit.
#include <cstring>

#include "mpi/mpi_test_util.h"
#include "status_matchers.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/mpi_best_view.h"
#include "vopt/engine/vopt_mpi.h"

namespace vopt::testing {
namespace {

// The search the C form runs: the C config's four optimiser fields set,
// every other option at its default.
engine::OptimiserOptions Search() { return {.coarse_views = 32, .plane_views = 8, .starts = 2, .max_evals = 36}; }

engine::BestViewResult SingleEngineBest(const engine::Volume& v, const engine::ViewConfig& c,
                                        const engine::OptimiserOptions& o) {
  auto e = engine::CreateEngine(engine::EngineKind::kCpu, {.threads = 1});
  auto sv = (*e)->Upload(v, engine::NanPolicy::kReject);
  auto r = engine::FindBestView([&](std::span<const engine::Pose> p) { return (*e)->EvaluateViews(**sv, c, p); }, o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return *r;
}

// hydrogen split 2 x 2 x 1: this rank's box and nodes, and the C config of
// Search() at 32^2 (64 value bins, 8 levels).
struct CCase {
  engine::Volume v;
  engine::mpi::Box b;
  std::vector<float> mine;
  vopt_mpi_config config;
  vopt_mpi_box box() const { return {b.x0, b.y0, b.z0, b.nx, b.ny, b.nz}; }
  vopt_mpi_grid grid() const { return {v.nx, v.ny, v.nz, v.sx, v.sy, v.sz}; }
};

CCase HydrogenCCase() {
  CCase c;
  auto v = engine::ReadVolume(DataPath("hydrogen.nrrd"));
  EXPECT_TRUE(v.ok()) << v.status().ToString();
  c.v = std::move(v).value();
  auto boxes = engine::mpi::EvenDecomposition(GridOf(c.v), 2, 2, 1);
  EXPECT_TRUE(boxes.ok()) << boxes.status().ToString();
  c.b = (*boxes)[MpiRank()];
  c.mine = OwnedNodes(c.v, c.b);
  const vopt_mpi_config d = vopt_mpi_default_config();
  const engine::OptimiserOptions o = Search();
  c.config = {.width = 32, .height = 32, .value_bins = 64, .colour_levels = 8, .step_factor = d.step_factor,
              .ert = d.ert, .coarse_views = o.coarse_views, .plane_views = o.plane_views, .starts = o.starts,
              .max_evals = o.max_evals};
  return c;
}

class InSitu : public ::testing::TestWithParam<const char*> {};

TEST_P(InSitu, TwoByTwoByOneGivesTheSingleEnginePose) {
  ASSERT_EQ(MpiSize(), 4) << "this suite splits the volumes 2 x 2 x 1";
  ASSERT_OK_AND_ASSIGN(engine::Volume v, engine::ReadVolume(DataPath(GetParam())));
  const engine::mpi::GlobalGrid grid = GridOf(v);
  ASSERT_OK_AND_ASSIGN(auto boxes, engine::mpi::EvenDecomposition(grid, 2, 2, 1));
  const std::vector<float> mine = OwnedNodes(v, boxes[MpiRank()]);
  const engine::ViewConfig c = SmallConfig(32, 32);
  const engine::BestViewResult want = SingleEngineBest(v, c, Search());
  ASSERT_OK_AND_ASSIGN(auto got, engine::mpi::BestView(MPI_COMM_WORLD, {grid, boxes[MpiRank()], mine}, c, Search()));
  EXPECT_TRUE(SameBits(want.pose.theta, got.pose.theta)) << want.pose.theta << " vs " << got.pose.theta;
  EXPECT_TRUE(SameBits(want.pose.phi, got.pose.phi)) << want.pose.phi << " vs " << got.pose.phi;
  EXPECT_TRUE(SameBits(want.best.mi.mi_bits, got.best.mi.mi_bits));
  EXPECT_EQ(want.evaluations, got.evaluations);
  ASSERT_EQ(want.views.size(), got.views.size());
  for (size_t i = 0; i < want.views.size(); ++i) {
    EXPECT_TRUE(SameBits(want.views[i].mi.mi_bits, got.views[i].mi.mi_bits)) << "view " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(SharedVolumes, InSitu, ::testing::Values("hydrogen.nrrd", "ironprot.nrrd", "neghip.nrrd"));

// The C form: the same call through vopt_mpi_best_view.
TEST(InSituC, SameAsTheSingleEngine) {
  ASSERT_EQ(MpiSize(), 4);
  const CCase cc = HydrogenCCase();
  const auto& v = cc.v;
  const auto& b = cc.b;
  const std::vector<float>& mine = cc.mine;
  const vopt_mpi_config& config = cc.config;
  vopt_mpi_pose pose{};
  char error[256] = "";
  const int rc = vopt_mpi_best_view(MPI_COMM_WORLD, mine.data(), {b.x0, b.y0, b.z0, b.nx, b.ny, b.nz},
                                    {v.nx, v.ny, v.nz, v.sx, v.sy, v.sz}, &config, &pose, error, sizeof error);
  ASSERT_EQ(rc, 0) << error;
  const engine::BestViewResult want = SingleEngineBest(v, SmallConfig(32, 32), Search());
  EXPECT_TRUE(SameBits(want.pose.theta, pose.theta));
  EXPECT_TRUE(SameBits(want.pose.phi, pose.phi));
  EXPECT_TRUE(SameBits(want.best.mi.mi_bits, pose.mi_bits));
  EXPECT_EQ(want.evaluations, pose.evaluations);

  // An error comes back as its code and message on every rank.
  vopt_mpi_box bad{b.x0, b.y0, b.z0, b.nx + (MpiRank() == 2 ? 1 : 0), b.ny, b.nz};
  std::vector<float> more(static_cast<size_t>(bad.nx) * bad.ny * bad.nz, 0.0f);
  const int rc2 = vopt_mpi_best_view(MPI_COMM_WORLD, more.data(), bad, {v.nx, v.ny, v.nz, v.sx, v.sy, v.sz},
                                     &config, &pose, error, sizeof error);
  EXPECT_EQ(rc2, static_cast<int>(engine::StatusCode::kInvalidArgument));
  EXPECT_NE(std::string(error).find("overlap"), std::string::npos) << error;
}

// Every search option by name (vopt_mpi_best_view_with): the knobs the C
// struct lacks reach the search, and a bad pair is every rank's error.
TEST(InSituC, SearchTextSetsTheOptionsTheStructLacks) {
  ASSERT_EQ(MpiSize(), 4);
  const CCase cc = HydrogenCCase();
  engine::OptimiserOptions o = Search();
  o.evals_per_start = 9;
  o.polish_evals = 0;
  o.objective = engine::Objective::kMinimize;
  vopt_mpi_pose pose{};
  char error[256] = "";
  const int rc = vopt_mpi_best_view_with(MPI_COMM_WORLD, cc.mine.data(), cc.box(), cc.grid(), &cc.config,
                                         "evals_per_start=9, polish_evals=0 objective=minimize", &pose, error,
                                         sizeof error);
  ASSERT_EQ(rc, 0) << error;
  const engine::BestViewResult want = SingleEngineBest(cc.v, SmallConfig(32, 32), o);
  EXPECT_TRUE(SameBits(want.pose.theta, pose.theta));
  EXPECT_TRUE(SameBits(want.best.mi.mi_bits, pose.mi_bits));
  EXPECT_EQ(want.evaluations, pose.evaluations);
  const int rc2 = vopt_mpi_best_view_with(MPI_COMM_WORLD, cc.mine.data(), cc.box(), cc.grid(), &cc.config,
                                          "polish_evals=-3", &pose, error, sizeof error);
  EXPECT_EQ(rc2, static_cast<int>(engine::StatusCode::kInvalidArgument));
  EXPECT_NE(std::string(error).find("search: polish_evals -3 invalid"), std::string::npos) << error;
}

}  // namespace
}  // namespace vopt::testing

VOPT_MPI_TEST_MAIN()
