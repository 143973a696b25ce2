// The MPI engine against the single CPU engine, cell by cell: every colour
// and count mode, ERT on and off, empty-space skipping on and off, even,
// uneven and degenerate decompositions, NaN masks across brick faces, the
// rendered image and the best pose. Run under mpirun with 1, 2, 3, 4 and 8
// ranks (tests/CMakeLists.txt, label mpi).
#include <cmath>
#include <cstring>

#include "mpi/mpi_test_util.h"
#include "status_matchers.h"
#include "synthetic.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/mpi_best_view.h"
#include "vopt/engine/optimiser.h"

namespace vopt::testing {
namespace {

using engine::ColourMode;
using engine::CountMode;
using engine::Pose;

// A non-cubic, anisotropic field with empty space (23 x 19 x 17 nodes).
engine::Volume TestVolume() {
  const engine::Volume cube = MakeBlobs(24);
  engine::Volume v{.nx = 23, .ny = 19, .nz = 17, .sx = 1.0f, .sy = 1.25f, .sz = 0.8f};
  for (int k = 0; k < v.nz; ++k)
    for (int j = 0; j < v.ny; ++j)
      for (int i = 0; i < v.nx; ++i) v.data.push_back(cube.data[i + 24 * (j + 24 * k)]);
  return v;
}

std::unique_ptr<engine::Engine> Single() {
  auto e = engine::CreateEngine(engine::EngineKind::kCpu, {.threads = 1});
  return std::move(*e);
}

std::unique_ptr<engine::mpi::MpiEngine> Mpi(const std::vector<engine::mpi::Box>& boxes) {
  auto e = engine::mpi::CreateMpiEngine(MPI_COMM_WORLD, {.decomposition = boxes});
  EXPECT_TRUE(e.ok()) << e.status().ToString();
  return std::move(*e);
}

const std::vector<Pose> kPoses = {{0.3, 0.2}, {-2.1, -0.7}, {1.5707963267948966, 0.0}, {2.9, 1.2}};

struct Mode {
  CountMode count;
  ColourMode colour;
  double ert;
  bool skipping;
  std::string Name() const {
    return std::string(engine::ToString(count)) + "/" + engine::ToString(colour) + "/ert " +
           std::to_string(ert) + (skipping ? "/skip" : "/noskip");
  }
};

std::vector<Mode> AllModes() {
  std::vector<Mode> modes;
  for (CountMode count : {CountMode::kVisible, CountMode::kAll})
    for (ColourMode colour : {ColourMode::kComposite, ColourMode::kSample})
      for (double ert : {0.0, 0.6})
        for (bool skipping : {true, false}) modes.push_back({count, colour, ert, skipping});
  return modes;
}

engine::ViewConfig ConfigFor(const Mode& m) {
  engine::ViewConfig c = SmallConfig();
  c.metric.count = m.count;
  c.metric.colour = m.colour;
  c.metric.ert = m.ert;
  c.metric.empty_space_skipping = m.skipping;
  return c;
}

// Cell-by-cell equality, reporting the number of differing cells and the first.
void ExpectSameHistogram(const engine::JointHistogram& want, const engine::JointHistogram& got,
                         const std::string& what) {
  ASSERT_EQ(want.counts.size(), got.counts.size()) << what;
  size_t differ = 0, first = 0;
  uint64_t total = 0;
  for (size_t i = 0; i < want.counts.size(); ++i) {
    total += want.counts[i];
    if (want.counts[i] != got.counts[i] && differ++ == 0) first = i;
  }
  EXPECT_EQ(differ, 0u) << what << ": first at cell " << first << " (" << want.counts[first] << " vs "
                        << got.counts[first] << ")";
  EXPECT_GT(total, 0u) << what << ": an empty histogram proves nothing";
}

// Every mode, every pose, every decomposition of this rank count.
void ExpectEqualEverywhere(const engine::Volume& v, engine::NanPolicy policy, const std::vector<Mode>& modes,
                           const std::vector<NamedDecomposition>& decompositions) {
  auto single = Single();
  ASSERT_OK_AND_ASSIGN(auto sv, single->Upload(v, policy));
  for (const auto& d : decompositions) {
    auto mpi = Mpi(d.boxes);
    ASSERT_OK_AND_ASSIGN(auto mv, mpi->Upload(v, policy));
    for (const Mode& m : modes) {
      const engine::ViewConfig c = ConfigFor(m);
      const std::string what = d.name + " " + m.Name();
      ASSERT_OK_AND_ASSIGN(auto want, single->EvaluateViews(*sv, c, kPoses));
      ASSERT_OK_AND_ASSIGN(auto got, mpi->EvaluateViews(*mv, c, kPoses));
      ASSERT_EQ(want.size(), got.size());
      for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_EQ(want[i].mi.samples, got[i].mi.samples) << what << " pose " << i;
        EXPECT_EQ(want[i].mi.occupied_cells, got[i].mi.occupied_cells) << what << " pose " << i;
        EXPECT_TRUE(SameBits(want[i].mi.mi_bits, got[i].mi.mi_bits))
            << what << " pose " << i << ": " << want[i].mi.mi_bits << " vs " << got[i].mi.mi_bits;
        if (!m.skipping) {
          // Without skipping every sample up to the termination is marched
          // by both: the same samples, and ERT stops each ray at the same one.
          EXPECT_EQ(want[i].samples_marched, got[i].samples_marched) << what << " pose " << i;
          EXPECT_EQ(want[i].samples_skipped, got[i].samples_skipped) << what << " pose " << i;
        }
      }
      // Cell by cell, at two poses (one through the degenerate brick's face).
      for (const Pose& p : {kPoses[0], kPoses[2]}) {
        ASSERT_OK_AND_ASSIGN(auto hw, single->ViewHistogram(*sv, c, p, nullptr));
        ASSERT_OK_AND_ASSIGN(auto hg, mpi->ViewHistogram(*mv, c, p, nullptr));
        ExpectSameHistogram(hw, hg, what);
      }
    }
  }
}

TEST(MpiEquality, EveryModeEveryDecomposition) {
  const engine::Volume v = TestVolume();
  ExpectEqualEverywhere(v, engine::NanPolicy::kReject, AllModes(), Decompositions(GridOf(v), MpiSize()));
}

// NaN nodes in planes at and beside the cuts of every decomposition: a
// sample is NaN when any node of its cell is, whichever rank holds it (the
// ghost layer carries the NaN across the face).
TEST(MpiEquality, NanMasksAcrossBrickFaces) {
  const engine::Volume clean = TestVolume();
  for (const auto& d : Decompositions(GridOf(clean), MpiSize())) {
    engine::Volume v = clean;
    auto mask = [&](int i, int j, int k) { v.data[i + v.nx * (j + v.ny * k)] = std::nanf(""); };
    for (const auto& b : d.boxes) {
      // A sparse lattice in the planes on both sides of each lower face.
      for (int x : {b.x0 - 1, b.x0}) {
        if (b.x0 == 0 || x < 0) continue;
        for (int k = 0; k < v.nz; ++k)
          for (int j = 0; j < v.ny; ++j)
            if ((j + 2 * k + x) % 5 == 0) mask(x, j, k);
      }
      for (int y : {b.y0 - 1, b.y0}) {
        if (b.y0 == 0 || y < 0) continue;
        for (int k = 0; k < v.nz; ++k)
          for (int i = 0; i < v.nx; ++i)
            if ((i + 3 * k + y) % 7 == 0) mask(i, y, k);
      }
    }
    ExpectEqualEverywhere(v, engine::NanPolicy::kEmpty,
                          {{CountMode::kVisible, ColourMode::kComposite, 0.0, true},
                           {CountMode::kAll, ColourMode::kComposite, 0.6, false},
                           {CountMode::kVisible, ColourMode::kSample, 0.0, true}},
                          {d});
  }
}

// Each rank passes only its own nodes: the engine exchanges the ghost layer.
TEST(MpiEquality, UploadBrickExchangesTheGhostLayer) {
  const engine::Volume v = TestVolume();
  auto single = Single();
  ASSERT_OK_AND_ASSIGN(auto sv, single->Upload(v, engine::NanPolicy::kReject));
  const engine::ViewConfig c = ConfigFor({CountMode::kVisible, ColourMode::kComposite, 0.0, true});
  ASSERT_OK_AND_ASSIGN(auto want, single->ViewHistogram(*sv, c, kPoses[1], nullptr));
  for (const auto& d : Decompositions(GridOf(v), MpiSize())) {
    auto mpi = Mpi({});
    const auto& box = d.boxes[MpiRank()];
    const std::vector<float> mine = OwnedNodes(v, box);
    ASSERT_OK_AND_ASSIGN(auto mv, mpi->UploadBrick({GridOf(v), box, mine}, engine::NanPolicy::kReject));
    ASSERT_OK_AND_ASSIGN(auto got, mpi->ViewHistogram(*mv, c, kPoses[1], nullptr));
    ExpectSameHistogram(want, got, d.name);
  }
}

// The far-face brick owns no cell: it marches nothing, and the others
// still give the single engine's counts (checked above); here its share.
TEST(MpiEquality, ABrickNoRayEntersMarchesNothing) {
  const engine::Volume v = TestVolume();
  if (MpiSize() < 2) GTEST_SKIP() << "needs two ranks";
  for (const auto& d : Decompositions(GridOf(v), MpiSize())) {
    if (d.name != "degenerate slabs") continue;
    auto mpi = Mpi(d.boxes);
    ASSERT_OK_AND_ASSIGN(auto mv, mpi->Upload(v, engine::NanPolicy::kReject));
    ASSERT_OK(mpi->EvaluateViews(*mv, SmallConfig(), kPoses).status());
    const bool far_face = d.boxes[MpiRank()].x0 == v.nx - 1;
    if (far_face) EXPECT_EQ(mpi->last_exchange().segments, 0u);
    if (!far_face) EXPECT_GT(mpi->last_exchange().segments, 0u);
  }
}

TEST(MpiEquality, RenderedImageEqual) {
  const engine::Volume v = TestVolume();
  auto single = Single();
  ASSERT_OK_AND_ASSIGN(auto sv, single->Upload(v, engine::NanPolicy::kReject));
  for (const auto& d : Decompositions(GridOf(v), MpiSize())) {
    auto mpi = Mpi(d.boxes);
    ASSERT_OK_AND_ASSIGN(auto mv, mpi->Upload(v, engine::NanPolicy::kReject));
    for (double ert : {0.0, 0.6}) {
      engine::ViewConfig c = SmallConfig(40, 32);
      c.metric.ert = ert;
      ASSERT_OK_AND_ASSIGN(auto want, single->Render(*sv, c, kPoses[0]));
      ASSERT_OK_AND_ASSIGN(auto got, mpi->Render(*mv, c, kPoses[0]));
      EXPECT_EQ(want.rgba, got.rgba) << d.name << " ert " << ert;
      size_t lit = 0;
      for (size_t i = 0; i < want.rgba.size(); i += 4) lit += want.rgba[i] + want.rgba[i + 1] + want.rgba[i + 2] > 0;
      EXPECT_GT(lit, 0u);
    }
  }
}

TEST(MpiEquality, SameBestPose) {
  const engine::Volume v = TestVolume();
  const engine::ViewConfig c = SmallConfig();
  auto single = Single();
  ASSERT_OK_AND_ASSIGN(auto sv, single->Upload(v, engine::NanPolicy::kReject));
  ASSERT_OK_AND_ASSIGN(auto want, engine::FindBestView(
                                      [&](std::span<const Pose> p) { return single->EvaluateViews(*sv, c, p); },
                                      SmallSearch()));
  const auto decompositions = Decompositions(GridOf(v), MpiSize());
  const auto& d = decompositions.back();  // the most irregular
  const std::vector<float> mine = OwnedNodes(v, d.boxes[MpiRank()]);
  ASSERT_OK_AND_ASSIGN(auto got, engine::mpi::BestView(MPI_COMM_WORLD, {GridOf(v), d.boxes[MpiRank()], mine}, c,
                                                       SmallSearch()));
  EXPECT_TRUE(SameBits(want.pose.theta, got.pose.theta)) << want.pose.theta << " vs " << got.pose.theta;
  EXPECT_TRUE(SameBits(want.pose.phi, got.pose.phi)) << want.pose.phi << " vs " << got.pose.phi;
  EXPECT_TRUE(SameBits(want.best.mi.mi_bits, got.best.mi.mi_bits));
  EXPECT_EQ(want.evaluations, got.evaluations);
  EXPECT_EQ(want.batches, got.batches);
}

}  // namespace
}  // namespace vopt::testing

VOPT_MPI_TEST_MAIN()
