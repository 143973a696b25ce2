// A watcher's display track (WatchBestView with a rate): a renderer that
// draws every frame gets poses at rate_hz that move along the great circle
// from the pose it shows to each newly published steering pose, over the
// interval between the last two publications (at least one frame, at most
// kMaxPacedTransitionS), ending on the published pose itself (its full
// result, interpolated false). The poses in between are the published
// pose's result with the pose, its camera terms and interpolated = true.
// While no pose moves, nothing is sent. The track lags the newest pose by
// one publication interval: a watcher that wants each pose at once asks for
// no rate (docs/service.md "Steering").
//
// Thread safety: OnPose and OnEnd from any thread; a thread of its own sends
// to the inner sink (one call at a time).
#pragma once

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "vopt/core/scene_core.h"

namespace vopt::core {

// rate_hz in [0, kMaxWatchRateHz] (0: no pacing); the message names the field.
engine::Status ValidateWatchRate(double rate_hz, const std::string& field);

// The camera terms of `pose` under the geometry `target`'s terms describe
// (its focal point, distance and view angle): the eye on the great circle.
engine::CameraTerms InterpolatedCamera(const engine::CameraTerms& target, engine::Pose pose);

class PacedSink : public SteeringSink {
 public:
  PacedSink(std::shared_ptr<SteeringSink> inner, double rate_hz);
  ~PacedSink() override;  // stops the sending thread
  PacedSink(const PacedSink&) = delete;
  PacedSink& operator=(const PacedSink&) = delete;

  void OnPose(const std::string& scene, const StepResult& result) override;
  void OnEnd(const engine::Status& status) override;
  bool closed() const override { return inner_->closed(); }
  bool watcher() const override { return inner_->watcher(); }

 private:
  using Clock = std::chrono::steady_clock;
  void Loop();
  // The pose a fraction f of the way to the target; f >= 1: the target.
  StepResult Frame(double f) const;

  const std::shared_ptr<SteeringSink> inner_;
  const Clock::duration frame_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool moving_ = false;  // a transition to target_ is under way
  bool fresh_ = false;   // a new target since the loop last looked
  bool shown_ = false;   // a pose was sent (display_ is set)
  std::string scene_;
  StepResult target_;
  engine::Pose from_, display_;
  Clock::time_point start_, last_publish_;
  Clock::duration transition_{};
  std::thread thread_;
};

}  // namespace vopt::core
