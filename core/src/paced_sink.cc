#include "vopt/core/paced_sink.h"

#include <algorithm>
#include <cmath>

#include "vopt/core/steering.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/number_text.h"

namespace vopt::core {

engine::Status ValidateWatchRate(double rate_hz, const std::string& field) {
  if (!std::isfinite(rate_hz) || rate_hz < 0 || rate_hz > engine::kMaxWatchRateHz) {
    return engine::InvalidArgument(field + " " + engine::NumberText(rate_hz) + " invalid: must be in [0, " +
                                   engine::NumberText(engine::kMaxWatchRateHz) +
                                   "] poses a second (0: each published pose as it comes)");
  }
  return engine::Status::Ok();
}

engine::CameraTerms InterpolatedCamera(const engine::CameraTerms& target, engine::Pose pose) {
  // A unit box's terms give the pose's direction and view-up (independent of
  // the volume); the target's give the focal point and the distance.
  const engine::CameraTerms unit = engine::ComputeCameraTerms(engine::CameraOptions{}, 2, 2, 2, {1, 1, 1}, {0, 0, 0}, pose);
  double dir[3], len = 0, dist = 0;
  for (int i = 0; i < 3; ++i) {
    dir[i] = unit.eye[i] - unit.focal_point[i];
    len += dir[i] * dir[i];
    const double d = target.eye[i] - target.focal_point[i];
    dist += d * d;
  }
  len = std::sqrt(len);
  dist = std::sqrt(dist);
  engine::CameraTerms out = target;
  for (int i = 0; i < 3; ++i) out.eye[i] = target.focal_point[i] + dist * dir[i] / len;
  out.view_up = unit.view_up;
  return out;
}

PacedSink::PacedSink(std::shared_ptr<SteeringSink> inner, double rate_hz)
    : inner_(std::move(inner)),
      frame_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz))),
      thread_([this] { Loop(); }) {}

PacedSink::~PacedSink() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void PacedSink::OnPose(const std::string& scene, const StepResult& result) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    const Clock::time_point now = Clock::now();
    scene_ = scene;
    from_ = display_;
    target_ = result;
    start_ = now;
    // The first pose is shown at once; later ones over the last interval.
    const Clock::duration longest =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(engine::kMaxPacedTransitionS));
    transition_ = shown_ ? std::clamp(now - last_publish_, frame_, longest) : Clock::duration::zero();
    last_publish_ = now;
    moving_ = fresh_ = true;
  }
  cv_.notify_all();
}

void PacedSink::OnEnd(const engine::Status& status) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  inner_->OnEnd(status);
}

StepResult PacedSink::Frame(double f) const {
  if (f >= 1.0) return target_;
  StepResult r = target_;
  r.pose = Slerp(from_, target_.pose, f);
  r.camera = InterpolatedCamera(target_.camera, r.pose);
  r.move = SteeringMove{};
  r.path_cameras.clear();
  r.interpolated = true;
  return r;
}

void PacedSink::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    if (!moving_) {
      cv_.wait(lock, [&] { return stop_ || moving_; });
      continue;
    }
    fresh_ = false;
    const Clock::time_point now = Clock::now();
    const double f = transition_ > Clock::duration::zero()
                         ? std::chrono::duration<double>(now - start_) / std::chrono::duration<double>(transition_)
                         : 1.0;
    const StepResult r = Frame(f);
    display_ = r.pose;
    shown_ = true;
    if (f >= 1.0) moving_ = false;
    const std::string scene = scene_;
    lock.unlock();
    inner_->OnPose(scene, r);
    lock.lock();
    if (moving_) cv_.wait_until(lock, now + frame_, [&] { return stop_ || fresh_; });
  }
}

}  // namespace vopt::core
