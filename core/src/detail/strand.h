// One worker thread running its tasks in order: ordinary tasks first-come
// first-served, background tasks only when no ordinary one waits. A scene's
// queries and automatic searches run on its strand.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace vopt::core::detail {

class Strand {
 public:
  Strand();
  ~Strand();  // Stop()

  // False after Stop().
  bool Post(std::function<void()> task, bool background = false);
  // Ordinary tasks queued and not yet started.
  int waiting() const { return waiting_.load(); }
  // Tasks queued or running.
  size_t depth() const;
  // Runs what is queued, then joins.
  void Stop();
  bool idle() const { return depth() == 0; }

 private:
  void Loop();

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> ordinary_, background_;
  std::atomic<int> waiting_{0};
  bool running_ = false, stopping_ = false;
  std::thread thread_;
};

}  // namespace vopt::core::detail
