#include "executor.h"

namespace vopt::server {

Executor::Executor(size_t max_queued) : max_queued_(max_queued == 0 ? 1 : max_queued) {
  worker_ = std::thread([this] { Loop(); });
}

Executor::~Executor() { Stop(); }

bool Executor::Submit(std::function<void()> task, bool bounded) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return false;
    if (bounded && bounded_pending_ >= max_queued_) return false;
    if (bounded) ++bounded_pending_;
    queue_.push_back({std::move(task), bounded});
  }
  cv_.notify_one();
  return true;
}

void Executor::WaitIdle() {
  std::unique_lock<std::mutex> lock(mu_);
  idle_cv_.wait(lock, [this] { return queue_.empty() && !running_task_; });
}

void Executor::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

size_t Executor::depth() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size() + (running_task_ ? 1 : 0);
}

void Executor::Loop() {
  for (;;) {
    Task task;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) {
        idle_cv_.notify_all();
        return;  // stopping and drained
      }
      task = std::move(queue_.front());
      queue_.pop_front();
      running_task_ = true;
    }
    task.fn();
    task.fn = nullptr;
    {
      std::lock_guard<std::mutex> lock(mu_);
      running_task_ = false;
      if (task.bounded) --bounded_pending_;
      if (queue_.empty()) idle_cv_.notify_all();
    }
  }
}

}  // namespace vopt::server
