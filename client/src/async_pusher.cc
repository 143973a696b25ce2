// AsyncPusher: timesteps copied into a bounded queue and pushed, in order,
// from a thread of its own (client.h).
#include <algorithm>
#include <cstring>
#include <new>

#include "detail/client_impl.h"

namespace vopt::client {

AsyncPusher::AsyncPusher(Client* client, std::string scene, size_t capacity, Policy policy,
                         std::function<void(const Result&)> on_done)
    : client_(client),
      scene_(std::move(scene)),
      capacity_(std::max<size_t>(1, capacity)),
      policy_(policy),
      on_done_(std::move(on_done)) {
  thread_ = std::thread([this] { Loop(); });
}

AsyncPusher::~AsyncPusher() {
  Flush();
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Status AsyncPusher::Push(int64_t step, const void* data, engine::DataType dtype, Dims dims, Spacing spacing,
                         Origin origin) {
  StatusOr<uint64_t> bytes = CheckPush(dims, dtype, data, spacing, origin);
  if (!bytes.ok()) return bytes.status();
  Item item{step, {}, dtype, dims, spacing, origin};
  try {
    item.bytes.resize(static_cast<size_t>(*bytes));
  } catch (const std::bad_alloc&) {
    return engine::ResourceExhausted("AsyncPusher: no memory for the copy of step " + std::to_string(step) + " (" +
                                     std::to_string(*bytes) + " bytes)");
  }
  if (*bytes) std::memcpy(item.bytes.data(), data, item.bytes.size());
  std::unique_lock<std::mutex> lock(mu_);
  if (stop_) return engine::Unavailable("async pusher stopped");
  if (queue_.size() >= capacity_) {
    if (policy_ == Policy::kBlock) {
      cv_.wait(lock, [this] { return queue_.size() < capacity_ || stop_; });
    } else {
      while (queue_.size() >= capacity_) {
        queue_.pop_front();
        ++counters_.dropped;
      }
    }
  }
  queue_.push_back(std::move(item));
  ++counters_.queued;
  lock.unlock();
  cv_.notify_all();
  return Status::Ok();
}

void AsyncPusher::Flush() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return queue_.empty() && !busy_; });
}

AsyncPusher::Counters AsyncPusher::counters() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counters_;
}

Status AsyncPusher::last_error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return last_error_;
}

void AsyncPusher::Loop() {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      item = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    cv_.notify_all();  // room for a blocked Push
    auto r = client_->PushTimestep(scene_, item.step, item.bytes.data(), item.dtype, item.dims, item.spacing, item.origin);
    Result res;
    res.step = item.step;
    if (r.ok()) {
      res.push = *r;
    } else {
      res.status = r.status();
    }
    item.bytes = std::vector<uint8_t>();
    if (on_done_) on_done_(res);
    {
      std::lock_guard<std::mutex> lock(mu_);
      busy_ = false;
      if (r.ok()) {
        ++counters_.pushed;
      } else {
        ++counters_.failed;
        last_error_ = r.status();
      }
    }
    cv_.notify_all();
  }
}

}  // namespace vopt::client
