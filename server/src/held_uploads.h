// Resumable pushes (docs/service.md "Resumable pushes"): the staging of a
// push with an upload_id whose stream broke is held here, by scene and
// upload_id, for `hold` after the break; a stream resuming it takes it back.
// A held push keeps its share of the staging budget until it is taken,
// replaced, pushed out by a newer one (at most `max_held`), or expires.
// Thread safety: every method may be called from any thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "push_staging.h"

namespace vopt::server {

class HeldUploads {
 public:
  // How long GetUploadOffset waits for a still-open stream of the upload it
  // asks about to end.
  static constexpr std::chrono::milliseconds kCloseWait{1000};

  HeldUploads(std::chrono::milliseconds hold, size_t max_held) : hold_(hold), max_held_(max_held) {}

  // Holds p under (its scene, its upload_id), replacing one held there.
  void Hold(std::unique_ptr<StagedPush> p);
  // The held push of (scene, id), removed from here; null if none.
  std::unique_ptr<StagedPush> Take(const std::string& scene, const std::string& id);
  struct Offset {
    uint64_t received = 0, total = 0;  // 0, 0: nothing held
  };
  // What is held of (scene, id). A client asks after its stream broke; while
  // a stream of that upload is still open here (the server has not yet seen
  // the break) this waits for it to end, at most `wait`, so the answer is
  // what that stream left held, not "nothing" (which would make the client
  // start over and leave the hold behind).
  Offset OffsetOf(const std::string& scene, const std::string& id,
                  std::chrono::milliseconds wait = std::chrono::milliseconds(0));
  // A stream of upload (scene, id) is open: from its header until it ends
  // (after it is held, failed or landed).
  void Opened(const std::string& scene, const std::string& id);
  void Closed(const std::string& scene, const std::string& id);
  size_t size();

 private:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    std::unique_ptr<StagedPush> push;
    Clock::time_point expires;
  };
  void ExpireLocked(Clock::time_point now);

  const std::chrono::milliseconds hold_;
  const size_t max_held_;
  std::mutex mu_;
  std::condition_variable closed_;
  std::map<std::pair<std::string, std::string>, Entry> held_;
  std::map<std::pair<std::string, std::string>, int> open_;  // streams open per upload
};

}  // namespace vopt::server
