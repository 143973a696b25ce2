// Resumable pushes (docs/service.md "Resumable pushes"): the staging of a
// push with an upload_id whose stream broke is held here, by scene and
// upload_id, for `hold` after the break; a stream resuming it takes it back.
// A held push keeps its share of the staging budget until it is taken,
// replaced, pushed out by a newer one (at most `max_held`), or expires.
// Thread safety: every method may be called from any thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "volume_store.h"

namespace vopt::server {

class HeldUploads {
 public:
  HeldUploads(std::chrono::milliseconds hold, size_t max_held) : hold_(hold), max_held_(max_held) {}

  // Holds p under (its scene, its upload_id), replacing one held there.
  void Hold(std::unique_ptr<StagedPush> p);
  // The held push of (scene, id), removed from here; null if none.
  std::unique_ptr<StagedPush> Take(const std::string& scene, const std::string& id);
  struct Offset {
    uint64_t received = 0, total = 0;  // 0, 0: nothing held
  };
  Offset OffsetOf(const std::string& scene, const std::string& id);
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
  std::map<std::pair<std::string, std::string>, Entry> held_;
};

}  // namespace vopt::server
