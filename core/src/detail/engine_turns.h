// The engine, one holder at a time: a caller takes a turn per batch.
// Priority turns (landing pushes) go before every ordinary one, except
// right after a priority turn, when an ordinary turn waiting (a query's or
// a search's) goes first: pushes and queries alternate while both wait, so
// pushes arriving back to back never keep a query from the engine. Among
// the ordinary turns waiting, the next is the oldest of the key (the
// query's client; a scene's automatic search has its own) served least
// recently: round-robin across clients, and with each scene's worker asking
// for one batch at a time, across a client's scenes; so a client with many
// scenes busy gets one turn in the rotation, as a client with one does.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <unordered_map>

namespace vopt::core::detail {

class EngineTurns {
 public:
  class Turn {
   public:
    Turn(EngineTurns* owner, bool priority, std::string key)
        : owner_(owner), priority_(priority), key_(std::move(key)) {}
    Turn(Turn&& o) noexcept : owner_(o.owner_), priority_(o.priority_), key_(std::move(o.key_)) { o.owner_ = nullptr; }
    Turn(const Turn&) = delete;
    Turn& operator=(const Turn&) = delete;
    ~Turn() {
      if (owner_) owner_->Release();
    }
    // Mid-call (engine::EvalControl::yield): when another turn waits, gives
    // the engine to it and blocks until this one's turn comes again (as a
    // new ticket of its key); else returns at once.
    void Yield() {
      if (owner_) owner_->Pass(priority_, key_);
    }

   private:
    EngineTurns* owner_;
    bool priority_;
    std::string key_;
  };

  // Blocks until the engine is the caller's. key: whose turn it is (for
  // ordinary turns: the rotation's unit; "" is one key like any other).
  Turn Take(bool priority, const std::string& key = "");

 private:
  struct Ticket {
    uint64_t id;
    std::string key;
  };

  void Release();
  void Pass(bool priority, const std::string& key);
  // Queues a ticket and waits until the engine is free and it is the next.
  void Wait(std::unique_lock<std::mutex>& lock, bool priority, const std::string& key);
  // The ordinary ticket to serve next (ordinary_ not empty).
  uint64_t NextOrdinary() const;

  std::mutex mu_;
  std::condition_variable cv_;
  bool busy_ = false;
  bool last_priority_ = false;  // the last turn given was a priority one
  uint64_t next_ticket_ = 0;
  uint64_t turns_given_ = 0;
  std::deque<uint64_t> priority_;
  std::deque<Ticket> ordinary_;
  // Per key: turns_given_ when it last got an ordinary turn (absent: never).
  std::unordered_map<std::string, uint64_t> served_;
};

}  // namespace vopt::core::detail
