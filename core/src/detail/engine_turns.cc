#include "detail/engine_turns.h"

namespace vopt::core::detail {

namespace {
// Keys remembered (clients and scenes seen); past it the memory starts over.
constexpr size_t kMaxKeys = 4096;
}  // namespace

EngineTurns::Turn EngineTurns::Take(bool priority, const std::string& key) {
  std::unique_lock<std::mutex> lock(mu_);
  Wait(lock, priority, key);
  return Turn(this, priority, key);
}

void EngineTurns::Pass(bool priority, const std::string& key) {
  std::unique_lock<std::mutex> lock(mu_);
  if (priority_.empty() && ordinary_.empty()) return;  // no one waits: keep the turn
  busy_ = false;
  cv_.notify_all();
  Wait(lock, priority, key);
}

uint64_t EngineTurns::NextOrdinary() const {
  const Ticket* pick = nullptr;
  uint64_t pick_served = 0;
  for (const Ticket& t : ordinary_) {  // oldest first
    const auto it = served_.find(t.key);
    const uint64_t served = it == served_.end() ? 0 : it->second + 1;
    if (pick == nullptr || served < pick_served) {
      pick = &t;
      pick_served = served;
    }
  }
  return pick->id;
}

void EngineTurns::Wait(std::unique_lock<std::mutex>& lock, bool priority, const std::string& key) {
  const uint64_t ticket = next_ticket_++;
  if (priority) {
    priority_.push_back(ticket);
  } else {
    ordinary_.push_back({ticket, key});
  }
  cv_.wait(lock, [&] {
    if (busy_) return false;
    const bool ordinary_first = last_priority_ && !ordinary_.empty();
    if (!priority_.empty() && !ordinary_first) return priority_.front() == ticket;
    return !ordinary_.empty() && NextOrdinary() == ticket;
  });
  if (priority) {
    priority_.pop_front();
  } else {
    for (auto it = ordinary_.begin(); it != ordinary_.end(); ++it) {
      if (it->id == ticket) {
        ordinary_.erase(it);
        break;
      }
    }
    if (served_.size() >= kMaxKeys) served_.clear();
    served_[key] = turns_given_;
  }
  ++turns_given_;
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
