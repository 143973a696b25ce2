// Stalled pushes (docs/service.md "Stalled streams"): a PushTimestep stream
// that has received nothing for `idle` is cancelled, so a client that stops
// sending (but keeps its connection) cannot hold staging memory forever.
// The stream then ends as a broken push (held for a resume when it has an
// upload_id). Dead connections are keepalive's (ServerOptions::keepalive).
//
// Thread safety: every method may be called from any thread. A context
// stays registered from Watch until Forget, which the reactor calls from
// OnDone (before gRPC frees the context), so a cancel never reaches a freed
// context.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <thread>

#include <grpcpp/grpcpp.h>

namespace vopt::server {

class IdleWatch {
 public:
  // idle 0: never cancels (Watch/Touch/Forget still work).
  explicit IdleWatch(std::chrono::milliseconds idle);
  ~IdleWatch();  // stops the watcher thread
  IdleWatch(const IdleWatch&) = delete;
  IdleWatch& operator=(const IdleWatch&) = delete;

  uint64_t Watch(grpc::CallbackServerContext* ctx);  // activity now
  void Touch(uint64_t id);                            // a message arrived
  void Forget(uint64_t id);
  uint64_t cancelled() const;                         // streams cancelled for idleness so far

 private:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    grpc::CallbackServerContext* ctx;
    Clock::time_point last;
    bool cancelled = false;
  };
  void Run();

  const std::chrono::milliseconds idle_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  uint64_t next_ = 1, cancelled_ = 0;
  std::map<uint64_t, Entry> entries_;
  std::thread thread_;
};

}  // namespace vopt::server
