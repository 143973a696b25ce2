// The one thread that owns the engine: RPC threads never run kernels, they
// submit tasks here. Queries go through a bounded queue (a full queue is
// RESOURCE_EXHAUSTED for the caller); pushes and the automatic best-view
// search after a push are not refused.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace vopt::server {

class Executor {
 public:
  // max_queued: how many bounded tasks may wait or run at once.
  explicit Executor(size_t max_queued);
  ~Executor();  // runs what is queued, then joins

  // False (and the task dropped) when bounded and the queue is full, or
  // after Stop().
  bool Submit(std::function<void()> task, bool bounded = true);

  // Blocks until the queue is empty and the worker idle.
  void WaitIdle();
  // Runs what is queued, refuses new work, joins the worker.
  void Stop();

  size_t depth() const;        // tasks waiting or running
  size_t max_queued() const { return max_queued_; }

 private:
  void Loop();

  const size_t max_queued_;
  mutable std::mutex mu_;
  std::condition_variable cv_, idle_cv_;
  struct Task {
    std::function<void()> fn;
    bool bounded;
  };
  std::deque<Task> queue_;
  size_t bounded_pending_ = 0;
  bool running_task_ = false;
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace vopt::server
