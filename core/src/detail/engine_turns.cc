#include "detail/engine_turns.h"

namespace vopt::core::detail {

EngineTurns::Turn EngineTurns::Take(bool priority) {
  std::unique_lock<std::mutex> lock(mu_);
  Wait(lock, priority);
  return Turn(this, priority);
}

void EngineTurns::Pass(bool priority) {
  std::unique_lock<std::mutex> lock(mu_);
  if (priority_.empty() && ordinary_.empty()) return;  // no one waits: keep the turn
  busy_ = false;
  cv_.notify_all();
  Wait(lock, priority);
}

void EngineTurns::Wait(std::unique_lock<std::mutex>& lock, bool priority) {
  const uint64_t ticket = next_ticket_++;
  auto& queue = priority ? priority_ : ordinary_;
  queue.push_back(ticket);
  cv_.wait(lock, [&] {
    if (busy_) return false;
    const bool ordinary_first = last_priority_ && !ordinary_.empty();
    if (!priority_.empty() && !ordinary_first) return priority_.front() == ticket;
    return ordinary_.front() == ticket;
  });
  queue.pop_front();
  busy_ = true;
  last_priority_ = priority;
}

void EngineTurns::Release() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    busy_ = false;
  }
  cv_.notify_all();
}

}  // namespace vopt::core::detail
