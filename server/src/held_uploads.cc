#include "held_uploads.h"

#include <algorithm>

namespace vopt::server {

void HeldUploads::ExpireLocked(Clock::time_point now) {
  for (auto it = held_.begin(); it != held_.end();) {
    it = it->second.expires <= now ? held_.erase(it) : std::next(it);
  }
}

void HeldUploads::Hold(std::unique_ptr<StagedPush> p) {
  if (max_held_ == 0 || hold_.count() <= 0) return;  // resuming off: p is freed here
  std::unique_ptr<StagedPush> dropped;               // freed outside the lock
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  ExpireLocked(now);
  auto key = std::make_pair(p->header().scene(), p->header().upload_id());
  if (held_.size() >= max_held_ && !held_.count(key)) {
    auto oldest = std::min_element(held_.begin(), held_.end(),
                                   [](const auto& a, const auto& b) { return a.second.expires < b.second.expires; });
    dropped = std::move(oldest->second.push);
    held_.erase(oldest);
  }
  Entry& e = held_[key];
  if (e.push) dropped = std::move(e.push);  // the same upload broken again: the newer holds more
  e.push = std::move(p);
  e.expires = now + hold_;
}

std::unique_ptr<StagedPush> HeldUploads::Take(const std::string& scene, const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  ExpireLocked(Clock::now());
  auto it = held_.find({scene, id});
  if (it == held_.end()) return nullptr;
  auto p = std::move(it->second.push);
  held_.erase(it);
  return p;
}

void HeldUploads::Opened(const std::string& scene, const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  ++open_[{scene, id}];
}

void HeldUploads::Closed(const std::string& scene, const std::string& id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = open_.find({scene, id});
    if (it != open_.end() && --it->second <= 0) open_.erase(it);
  }
  closed_.notify_all();
}

HeldUploads::Offset HeldUploads::OffsetOf(const std::string& scene, const std::string& id,
                                          std::chrono::milliseconds wait) {
  std::unique_lock<std::mutex> lock(mu_);
  closed_.wait_for(lock, wait, [&] { return !open_.count({scene, id}); });
  ExpireLocked(Clock::now());
  auto it = held_.find({scene, id});
  if (it == held_.end()) return {};
  return {it->second.push->received(), it->second.push->total()};
}

size_t HeldUploads::size() {
  std::lock_guard<std::mutex> lock(mu_);
  ExpireLocked(Clock::now());
  return held_.size();
}

}  // namespace vopt::server
