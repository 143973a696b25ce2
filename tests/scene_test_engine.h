// A scene-core test's engine and watcher: the CPU engine with every call
// logged (and optionally slowed), and a SteeringSink that collects poses.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "vopt/core/scene_core.h"
#include "vopt/engine/engine.h"

namespace vopt::core {

using engine::Pose;
using engine::StatusCode;

// The CPU engine, with each call logged (and optionally slowed) so tests can
// check what ran and in which order.
class LoggingEngine : public engine::Engine {
 public:
  explicit LoggingEngine(std::chrono::milliseconds delay = std::chrono::milliseconds(0)) : delay_(delay) {
    inner_ = std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value();
  }
  engine::EngineKind kind() const override { return inner_->kind(); }
  std::string description() const override { return "logged " + inner_->description(); }
  engine::StatusOr<std::shared_ptr<const engine::ResidentVolume>> Upload(const engine::Volume& v,
                                                                         engine::NanPolicy nan) override {
    Log("upload");
    return inner_->Upload(v, nan);
  }
  engine::StatusOr<std::vector<engine::ViewResult>> EvaluateViews(const engine::ResidentVolume& v,
                                                                  const engine::ViewConfig& c,
                                                                  std::span<const Pose> poses,
                                                                  const engine::EvalControl& control) override {
    Log("eval:" + std::to_string(v.nx) + ":" + std::to_string(poses.size()));
    std::this_thread::sleep_for(delay_);
    views_ += poses.size();
    return inner_->EvaluateViews(v, c, poses, control);
  }
  engine::StatusOr<engine::JointHistogram> ViewHistogram(const engine::ResidentVolume& v, const engine::ViewConfig& c,
                                                         Pose p, engine::ViewResult* r) override {
    return inner_->ViewHistogram(v, c, p, r);
  }
  engine::StatusOr<engine::Image> Render(const engine::ResidentVolume& v, const engine::ViewConfig& c, Pose p,
                                         const engine::EvalControl& control) override {
    Log("render");
    return inner_->Render(v, c, p, control);
  }
  engine::MemoryInfo Memory() const override { return inner_->Memory(); }

  std::vector<std::string> log() const {
    std::lock_guard<std::mutex> lock(mu_);
    return log_;
  }
  size_t views() const { return views_; }

 private:
  void Log(std::string s) {
    std::lock_guard<std::mutex> lock(mu_);
    log_.push_back(std::move(s));
  }
  std::unique_ptr<engine::Engine> inner_;
  std::chrono::milliseconds delay_;
  mutable std::mutex mu_;
  std::vector<std::string> log_;
  std::atomic<size_t> views_{0};
};

// Collects the poses a scene streams.
class Collect : public SteeringSink {
 public:
  void OnPose(const std::string&, const StepResult& r) override {
    std::lock_guard<std::mutex> lock(mu);
    got.push_back(r);
    cv.notify_all();
  }
  void OnEnd(const engine::Status& s) override {
    std::lock_guard<std::mutex> lock(mu);
    ended = true;
    end_code = s.code();
    cv.notify_all();
  }
  bool closed() const override { return false; }
  bool WaitFor(size_t n) {
    std::unique_lock<std::mutex> lock(mu);
    return cv.wait_for(lock, std::chrono::seconds(60), [&] { return got.size() >= n; });
  }
  std::mutex mu;
  std::condition_variable cv;
  std::vector<StepResult> got;
  bool ended = false;
  StatusCode end_code = StatusCode::kOk;
};

}  // namespace vopt::core
