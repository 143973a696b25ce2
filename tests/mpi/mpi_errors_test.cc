// The MPI engine's refusals: bad decompositions, ranks that disagree, bad
// data on one rank. Every rank gets the same error, naming the field, the
// value and (where it is one rank's) the rank.
#include <cmath>

#include "mpi/mpi_test_util.h"
#include "status_matchers.h"
#include "synthetic.h"

namespace vopt::testing {
namespace {

using engine::mpi::Box;
using engine::mpi::GlobalGrid;

const GlobalGrid kGrid{10, 8, 6, 1.0f, 1.0f, 1.0f};

TEST(MpiDecomposition, RefusesOverlapGapsAndBoxesOutside) {
  const std::vector<Box> overlap = {{0, 0, 0, 6, 8, 6}, {5, 0, 0, 5, 8, 6}};
  auto s = engine::mpi::ValidateDecomposition(kGrid, overlap);
  EXPECT_EQ(s.code(), engine::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("ranks 0 [0,6)x[0,8)x[0,6) and 1 [5,10)x[0,8)x[0,6) overlap in [5,6)"),
            std::string::npos) << s.message();
  const std::vector<Box> gap = {{0, 0, 0, 4, 8, 6}, {5, 0, 0, 5, 8, 6}};
  s = engine::mpi::ValidateDecomposition(kGrid, gap);
  EXPECT_NE(s.message().find("hold 432 nodes but the global grid 10x8x6 has 480"), std::string::npos)
      << s.message();
  const std::vector<Box> outside = {{0, 0, 0, 11, 8, 6}};
  s = engine::mpi::ValidateDecomposition(kGrid, outside);
  EXPECT_NE(s.message().find("brick of rank 0 [0,11)x[0,8)x[0,6) lies outside the global grid 10x8x6"),
            std::string::npos) << s.message();
  const std::vector<Box> empty_box = {{0, 0, 0, 10, 0, 6}};
  s = engine::mpi::ValidateDecomposition(kGrid, empty_box);
  EXPECT_NE(s.message().find("nx, ny and nz must be >= 1 (got 10, 0, 6)"), std::string::npos) << s.message();
  const std::vector<int> bad_cuts = {0, 5, 5, 10}, y = {0, 8}, z = {0, 6};
  auto g = engine::mpi::GridDecomposition(kGrid, bad_cuts, y, z);
  EXPECT_NE(g.status().message().find("cuts_x[2] = 5 is not above the cut before it (5)"), std::string::npos)
      << g.status().message();
  EXPECT_FALSE(engine::mpi::EvenDecomposition(kGrid, 11, 1, 1).ok());
}

TEST(MpiEngine, DecompositionOfTheWrongSizeIsRefusedOnEveryRank) {
  std::vector<Box> boxes(MpiSize() + 1, Box{});
  auto e = engine::mpi::CreateMpiEngine(MPI_COMM_WORLD, {.decomposition = boxes});
  EXPECT_EQ(e.status().code(), engine::StatusCode::kInvalidArgument);
  EXPECT_NE(e.status().message().find("decomposition has " + std::to_string(MpiSize() + 1) + " boxes for " +
                                      std::to_string(MpiSize()) + " ranks"),
            std::string::npos)
      << e.status().message();
}

// Each rank's brick of an even split of kGrid, with its values.
struct MyBrick {
  Box box;
  std::vector<float> data;
};
MyBrick BrickOfThisRank() {
  int dims[3] = {0, 0, 0};
  MPI_Dims_create(MpiSize(), 3, dims);
  const auto boxes = *engine::mpi::EvenDecomposition(kGrid, dims[0], dims[1], dims[2]);
  MyBrick b{boxes[MpiRank()], {}};
  b.data.assign(b.box.count(), 0.5f);
  return b;
}

TEST(MpiEngine, RanksDisagreeingOnTheGridAreNamed) {
  if (MpiSize() < 2) GTEST_SKIP() << "needs two ranks";
  ASSERT_OK_AND_ASSIGN(auto e, engine::mpi::CreateMpiEngine(MPI_COMM_WORLD));
  MyBrick b = BrickOfThisRank();
  GlobalGrid grid = kGrid;
  if (MpiRank() == MpiSize() - 1) grid.sx = 2.0f;
  auto v = e->UploadBrick({grid, b.box, b.data}, engine::NanPolicy::kReject);
  EXPECT_EQ(v.status().code(), engine::StatusCode::kInvalidArgument);
  EXPECT_NE(v.status().message().find("ranks disagree on the global grid (dims and spacing): rank " +
                                      std::to_string(MpiSize() - 1) + " differs from rank 0"),
            std::string::npos)
      << v.status().message();
}

TEST(MpiEngine, ANanOnOneRankIsThatRanksError) {
  ASSERT_OK_AND_ASSIGN(auto e, engine::mpi::CreateMpiEngine(MPI_COMM_WORLD));
  MyBrick b = BrickOfThisRank();
  const int bad = MpiSize() - 1;
  if (MpiRank() == bad) b.data[1] = std::nanf("");
  auto v = e->UploadBrick({kGrid, b.box, b.data}, engine::NanPolicy::kReject);
  EXPECT_EQ(v.status().code(), engine::StatusCode::kInvalidArgument);
  const std::string node = "(" + std::to_string(b.box.x0 + 1) + "," + std::to_string(b.box.y0) + "," +
                           std::to_string(b.box.z0) + ")";
  if (MpiRank() == bad) {
    EXPECT_NE(v.status().message().find("rank " + std::to_string(bad) + ": volume value at node " + node +
                                        " is NaN"),
              std::string::npos)
        << v.status().message();
  }
  EXPECT_NE(v.status().message().find("rank " + std::to_string(bad) + ": "), std::string::npos);
  // The same brick under NanPolicy::kEmpty is accepted.
  ASSERT_OK(e->UploadBrick({kGrid, b.box, b.data}, engine::NanPolicy::kEmpty).status());
}

TEST(MpiEngine, AWrongValueCountIsRefused) {
  ASSERT_OK_AND_ASSIGN(auto e, engine::mpi::CreateMpiEngine(MPI_COMM_WORLD));
  MyBrick b = BrickOfThisRank();
  if (MpiRank() == 0) b.data.pop_back();
  int dims[3] = {0, 0, 0};
  MPI_Dims_create(MpiSize(), 3, dims);
  const Box first = (*engine::mpi::EvenDecomposition(kGrid, dims[0], dims[1], dims[2]))[0];
  auto v = e->UploadBrick({kGrid, b.box, b.data}, engine::NanPolicy::kReject);
  EXPECT_NE(v.status().message().find("rank 0: brick " + engine::mpi::ToString(first) + " needs " +
                                      std::to_string(first.count()) + " values but " +
                                      std::to_string(first.count() - 1) + " were given"),
            std::string::npos)
      << v.status().message();
}

TEST(MpiEngine, RanksDisagreeingOnTheViewAreRefused) {
  if (MpiSize() < 2) GTEST_SKIP() << "needs two ranks";
  ASSERT_OK_AND_ASSIGN(auto e, engine::mpi::CreateMpiEngine(MPI_COMM_WORLD));
  MyBrick b = BrickOfThisRank();
  ASSERT_OK_AND_ASSIGN(auto v, e->UploadBrick({kGrid, b.box, b.data}, engine::NanPolicy::kReject));
  engine::ViewConfig c = SmallConfig();
  std::vector<engine::Pose> poses = {{0.1, 0.2}};
  if (MpiRank() == 1) poses[0].theta = 0.3;
  auto r = e->EvaluateViews(*v, c, poses);
  EXPECT_NE(r.status().message().find("ranks disagree on the view configuration and poses: rank 1"),
            std::string::npos)
      << r.status().message();
  // Agreeing again, the engine still works.
  poses[0].theta = 0.1;
  ASSERT_OK(e->EvaluateViews(*v, c, poses).status());
}

// What the MPI engine does not compute is refused on every rank, naming
// it and why (docs/spec.md §3 and §5 "Other metrics"), and the engine still
// answers the data-colour MI and the opaque render afterwards.
TEST(MpiEngine, OtherMetricsAndTransparentRendersAreRefused) {
  ASSERT_OK_AND_ASSIGN(auto e, engine::mpi::CreateMpiEngine(MPI_COMM_WORLD));
  MyBrick b = BrickOfThisRank();
  ASSERT_OK_AND_ASSIGN(auto v, e->UploadBrick({kGrid, b.box, b.data}, engine::NanPolicy::kReject));
  const std::vector<engine::Pose> poses = {{0.1, 0.2}};
  engine::ViewConfig dds = SmallConfig();
  dds.metric.view_metric = engine::ViewMetric::kDds;
  auto r = e->EvaluateViews(*v, dds, poses);
  EXPECT_EQ(r.status().code(), engine::StatusCode::kUnimplemented);
  EXPECT_NE(r.status().message().find("metric dds unavailable on the mpi engine"), std::string::npos)
      << r.status().message();
  engine::ViewConfig clear = SmallConfig();
  clear.camera.transparent = true;
  auto img = e->Render(*v, clear, poses[0]);
  EXPECT_EQ(img.status().code(), engine::StatusCode::kUnimplemented);
  EXPECT_NE(img.status().message().find("transparent render is unavailable on the mpi engine"), std::string::npos)
      << img.status().message();
  ASSERT_OK(e->EvaluateViews(*v, SmallConfig(), poses).status());
  ASSERT_OK_AND_ASSIGN(auto opaque, e->Render(*v, SmallConfig(), poses[0]));
  for (size_t q = 3; q < opaque.rgba.size(); q += 4) ASSERT_EQ(opaque.rgba[q], 255);
}

}  // namespace
}  // namespace vopt::testing

VOPT_MPI_TEST_MAIN()
