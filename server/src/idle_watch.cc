#include "idle_watch.h"

#include <algorithm>

#include <spdlog/spdlog.h>

namespace vopt::server {

IdleWatch::IdleWatch(std::chrono::milliseconds idle) : idle_(idle) {
  if (idle_.count() > 0) thread_ = std::thread([this] { Run(); });
}

IdleWatch::~IdleWatch() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

uint64_t IdleWatch::Watch(grpc::CallbackServerContext* ctx) {
  std::lock_guard<std::mutex> lock(mu_);
  const uint64_t id = next_++;
  entries_[id] = Entry{ctx, Clock::now()};
  return id;
}

void IdleWatch::Touch(uint64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  if (auto it = entries_.find(id); it != entries_.end()) it->second.last = Clock::now();
}

void IdleWatch::Forget(uint64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  entries_.erase(id);
}

uint64_t IdleWatch::cancelled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return cancelled_;
}

void IdleWatch::Run() {
  // Checks a few times per idle period: a stalled stream is cancelled
  // between idle and 1.25 idle after its last message.
  const auto period = std::max(std::chrono::milliseconds(10), idle_ / 4);
  std::unique_lock<std::mutex> lock(mu_);
  while (!cv_.wait_for(lock, period, [this] { return stop_; })) {
    const auto now = Clock::now();
    for (auto& [id, e] : entries_) {
      if (e.cancelled || now - e.last < idle_) continue;
      e.cancelled = true;
      ++cancelled_;
      spdlog::warn("event=push_idle_cancelled idle_ms={}", idle_.count());
      e.ctx->TryCancel();  // the context lives until Forget (OnDone), which needs mu_
    }
  }
}

}  // namespace vopt::server
