// Rank 0's record of the MPI service's bricks (server/src/mpi/brick_ledger.h)
// on its own, no MPI run: which bricks are accepted or refused (overlap,
// another global grid, a gap once every rank holds one, an unknown scene),
// when a step is complete, what a landing supersedes, and that a brick
// whose outcome is decided is never taken again by a poll that raced it.
#include <gtest/gtest.h>

#include "mpi/brick_ledger.h"

namespace vopt::server::mpi {
namespace {

using engine::Status;

BrickDesc Brick(int rank, uint64_t id, engine::mpi::Box box, int64_t step = 1, int nx = 8) {
  BrickDesc d;
  d.scene = "s";
  d.step = step;
  d.rank = rank;
  d.id = id;
  d.box = box;
  d.grid = {nx, 8, 4, 1, 1, 1};
  d.bytes = box.count() * 4;
  return d;
}

// 8x8x4 split 2x2x1.
engine::mpi::Box Quarter(int r) { return {4 * (r % 2), 4 * (r / 2), 0, 4, 4, 4}; }

Status AnyScene(const std::string&) { return Status::Ok(); }

TEST(BrickLedger, AStepIsCompleteOnceEveryRankHoldsItsBrick) {
  BrickLedger ledger(4);
  auto u = ledger.Add({Brick(0, 1, Quarter(0)), Brick(2, 1, Quarter(2))}, AnyScene);
  EXPECT_TRUE(u.refused.empty());
  EXPECT_TRUE(u.complete.empty());
  // The next poll reports them again with the other two.
  u = ledger.Add({Brick(0, 1, Quarter(0)), Brick(1, 1, Quarter(1)), Brick(2, 1, Quarter(2)), Brick(3, 1, Quarter(3))},
                 AnyScene);
  EXPECT_TRUE(u.refused.empty());
  ASSERT_EQ(u.complete.size(), 1u);
  EXPECT_EQ(u.complete[0].step, 1);
  EXPECT_EQ(u.complete[0].bytes, 8u * 8 * 4 * 4);
  // Landing: reported again before the upload took them, never twice.
  u = ledger.Add({Brick(1, 1, Quarter(1))}, AnyScene);
  EXPECT_TRUE(u.complete.empty());
  EXPECT_TRUE(ledger.Landed("s", 1, true).empty());
}

TEST(BrickLedger, AnOverlapOrAnotherGridIsRefusedAndTheAcceptedStay) {
  BrickLedger ledger(4);
  ASSERT_TRUE(ledger.Add({Brick(0, 1, Quarter(0))}, AnyScene).refused.empty());
  auto u = ledger.Add({Brick(0, 1, Quarter(0)), Brick(1, 1, {2, 0, 0, 4, 4, 4}), Brick(2, 1, Quarter(2), 1, 9)},
                      AnyScene);
  ASSERT_EQ(u.refused.size(), 2u);
  EXPECT_EQ(u.refused[0].rank, 1);
  EXPECT_NE(u.refused[0].status.message().find("rank 1's brick [2,6)x[0,4)x[0,4) of step 1 of scene 's' refused: "
                                               "it overlaps rank 0's brick [0,4)x[0,4)x[0,4)"),
            std::string::npos)
      << u.refused[0].status.message();
  EXPECT_EQ(u.refused[1].rank, 2);
  EXPECT_NE(u.refused[1].status.message().find("global grid 9x8x4"), std::string::npos) << u.refused[1].status.message();
  EXPECT_NE(u.refused[1].status.message().find("differs from rank 0's brick [0,4)x[0,4)x[0,4)'s, 8x8x4"),
            std::string::npos)
      << u.refused[1].status.message();
  // A poll that still reports the refused ones (their outcome not yet
  // delivered) refuses nothing twice; the right bricks complete the step.
  u = ledger.Add({Brick(0, 1, Quarter(0)), Brick(1, 1, {2, 0, 0, 4, 4, 4}), Brick(1, 2, Quarter(1)),
                  Brick(2, 2, Quarter(2)), Brick(3, 1, Quarter(3))},
                 AnyScene);
  EXPECT_TRUE(u.refused.empty());
  ASSERT_EQ(u.complete.size(), 1u);
}

TEST(BrickLedger, AGapOnceEveryRankHoldsABrickRefusesTheStep) {
  BrickLedger ledger(2);
  auto u = ledger.Add({Brick(0, 1, {0, 0, 0, 3, 8, 4}), Brick(1, 1, {4, 0, 0, 4, 8, 4})}, AnyScene);
  ASSERT_EQ(u.refused.size(), 1u);
  EXPECT_EQ(u.refused[0].rank, -1);
  EXPECT_NE(u.refused[0].status.message().find("some nodes belong to no brick"), std::string::npos)
      << u.refused[0].status.message();
  EXPECT_TRUE(u.complete.empty());
}

TEST(BrickLedger, AnUnknownSceneIsRefused) {
  BrickLedger ledger(2);
  auto u = ledger.Add({Brick(1, 1, {0, 0, 0, 8, 8, 4})},
                      [](const std::string& s) { return engine::NotFound("scene '" + s + "' not found"); });
  ASSERT_EQ(u.refused.size(), 1u);
  EXPECT_EQ(u.refused[0].status.code(), engine::StatusCode::kNotFound);
}

TEST(BrickLedger, ALandedStepSupersedesTheScenesOlderOnes) {
  BrickLedger ledger(2);
  ledger.Add({Brick(0, 1, {0, 0, 0, 4, 8, 4}, 5), Brick(0, 2, {0, 0, 0, 4, 8, 4}, 9), Brick(1, 1, {4, 0, 0, 4, 8, 4}, 6)},
             AnyScene);
  auto u = ledger.Add({Brick(0, 3, {0, 0, 0, 4, 8, 4}, 7), Brick(1, 2, {4, 0, 0, 4, 8, 4}, 7)}, AnyScene);
  ASSERT_EQ(u.complete.size(), 1u);
  const auto out = ledger.Landed("s", 7, true);
  ASSERT_EQ(out.size(), 2u);  // steps 5 and 6, not 9
  EXPECT_EQ(out[0].step, 5);
  EXPECT_EQ(out[1].step, 6);
  EXPECT_EQ(out[0].status.code(), engine::StatusCode::kAborted);
  EXPECT_NE(out[0].status.message().find("superseded: step 7 landed"), std::string::npos);
}

}  // namespace
}  // namespace vopt::server::mpi
