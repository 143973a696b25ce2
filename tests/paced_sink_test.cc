// A watcher's display track (WatchBestView with a rate, core::PacedSink):
// between two published poses, poses along the great circle at the rate,
// ending on the published pose itself.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "scene_test_engine.h"
#include "vopt/core/paced_sink.h"
#include "vopt/core/steering.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/types.h"

namespace vopt::core {
namespace {

double Angle(Pose a, Pose b) { return engine::GreatCircleAngle(a, b); }

StepResult Published(int64_t step, Pose p) {
  StepResult r;
  r.step = step;
  r.pose = engine::CanonicalPose(p);
  r.mi_bits = 0.5 + step;
  r.evaluations = 100;
  engine::CameraOptions cam;
  r.camera = engine::ComputeCameraTerms(cam, 32, 16, 8, {1, 1, 2}, {5, -3, 1}, r.pose);
  r.move.warm = step > 1;
  r.move.reason = "published";
  return r;
}

TEST(PacedSink, TheTrackMovesAlongTheGreatCircleAndEndsOnThePublishedPose) {
  auto inner = std::make_shared<Collect>();
  const Pose a{0.2, 0.1}, b{1.4, -0.6};
  {
    PacedSink paced(inner, 50);
    paced.OnPose("s", Published(1, a));
    ASSERT_TRUE(inner->WaitFor(1));  // the first pose at once
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    paced.OnPose("s", Published(2, b));  // over the 300 ms since the first
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(inner->mu);
        if (!inner->got.empty() && inner->got.back().step == 2 && !inner->got.back().interpolated) break;
      }
      ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "the published pose never came";
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  std::lock_guard<std::mutex> lock(inner->mu);
  const auto& got = inner->got;
  ASSERT_GE(got.size(), 2u + 5u) << "too few poses between at 50 Hz over 300 ms";
  EXPECT_FALSE(got.front().interpolated);
  EXPECT_EQ(got.front().step, 1);
  const StepResult& last = got.back();
  EXPECT_EQ(last.pose.theta, Published(2, b).pose.theta);
  EXPECT_EQ(last.move.reason, "published");  // the published result itself
  const StepResult target = Published(2, b);
  double previous_to_b = Angle(a, b);
  for (size_t i = 1; i + 1 < got.size(); ++i) {
    const StepResult& r = got[i];
    EXPECT_TRUE(r.interpolated) << i;
    EXPECT_EQ(r.step, 2) << i;
    EXPECT_TRUE(r.move.reason.empty()) << i;
    // On the great circle from a to b, each nearer b than the one before.
    EXPECT_NEAR(Angle(a, r.pose) + Angle(r.pose, b), Angle(a, b), 1e-9) << i;
    EXPECT_LT(Angle(r.pose, b), previous_to_b) << i;
    previous_to_b = Angle(r.pose, b);
    // The camera: the target's focal point and distance, the eye on the pose's ray.
    const engine::CameraTerms& c = r.camera;
    const engine::CameraTerms exact = engine::ComputeCameraTerms(engine::CameraOptions{}, 32, 16, 8, {1, 1, 2},
                                                                 {5, -3, 1}, r.pose);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(c.focal_point[k], target.camera.focal_point[k]);
      EXPECT_NEAR(c.eye[k], exact.eye[k], 1e-9) << i << " " << k;
      EXPECT_NEAR(c.view_up[k], exact.view_up[k], 1e-9) << i << " " << k;
    }
  }
}

TEST(PacedSink, ARateOutOfRangeIsRefusedNamingIt) {
  for (double bad : {-1.0, 121.0, std::nan("")}) {
    const engine::Status s = ValidateWatchRate(bad, "rate_hz");
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("rate_hz"), std::string::npos) << s.message();
  }
  EXPECT_TRUE(ValidateWatchRate(0, "rate_hz").ok());
  EXPECT_TRUE(ValidateWatchRate(30, "rate_hz").ok());
}

}  // namespace
}  // namespace vopt::core
