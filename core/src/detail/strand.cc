#include "detail/strand.h"

namespace vopt::core::detail {

Strand::Strand() : thread_([this] { Loop(); }) {}

Strand::~Strand() { Stop(); }

bool Strand::Post(std::function<void()> task, bool background) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return false;
    if (background) {
      background_.push_back(std::move(task));
    } else {
      ordinary_.push_back(std::move(task));
      ++waiting_;
    }
  }
  cv_.notify_one();
  return true;
}

size_t Strand::depth() const {
  std::lock_guard<std::mutex> lock(mu_);
  return ordinary_.size() + background_.size() + (running_ ? 1 : 0);
}

void Strand::Stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void Strand::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return stopping_ || !ordinary_.empty() || !background_.empty(); });
    if (ordinary_.empty() && background_.empty()) return;  // stopping, nothing left
    std::function<void()> task;
    if (!ordinary_.empty()) {
      task = std::move(ordinary_.front());
      ordinary_.pop_front();
      --waiting_;
    } else {
      task = std::move(background_.front());
      background_.pop_front();
    }
    running_ = true;
    lock.unlock();
    task();
    task = nullptr;
    lock.lock();
    running_ = false;
  }
}

}  // namespace vopt::core::detail
