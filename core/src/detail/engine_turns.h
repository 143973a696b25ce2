// The engine, one holder at a time: a caller takes a turn per batch, in
// arrival order (which, with each scene's worker asking for one batch at a
// time, is round-robin across scenes); priority turns (landing pushes) go
// before every ordinary one, except right after a priority turn, when the
// first ordinary turn waiting (a query's or a search's) goes first: pushes
// and queries alternate while both wait, so pushes arriving back to back
// never keep a query from the engine.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>

namespace vopt::core::detail {

class EngineTurns {
 public:
  class Turn {
   public:
    Turn(EngineTurns* owner, bool priority) : owner_(owner), priority_(priority) {}
    Turn(Turn&& o) noexcept : owner_(o.owner_), priority_(o.priority_) { o.owner_ = nullptr; }
    Turn(const Turn&) = delete;
    Turn& operator=(const Turn&) = delete;
    ~Turn() {
      if (owner_) owner_->Release();
    }
    // Mid-call (engine::EvalControl::yield): when another turn waits, gives
    // the engine to it and blocks until this one's turn comes again (at the
    // back of its queue); else returns at once.
    void Yield() {
      if (owner_) owner_->Pass(priority_);
    }

   private:
    EngineTurns* owner_;
    bool priority_;
  };

  // Blocks until the engine is the caller's.
  Turn Take(bool priority);

 private:
  void Release();
  void Pass(bool priority);
  // Queues a ticket of `priority` and waits until the engine is free and its turn.
  void Wait(std::unique_lock<std::mutex>& lock, bool priority);

  std::mutex mu_;
  std::condition_variable cv_;
  bool busy_ = false;
  bool last_priority_ = false;  // the last turn given was a priority one
  uint64_t next_ticket_ = 0;
  std::deque<uint64_t> priority_, ordinary_;
};

}  // namespace vopt::core::detail
