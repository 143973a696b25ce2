// Reactors for the callback API that the handlers share.
#pragma once

#include <grpcpp/grpcpp.h>

#include <deque>
#include <memory>
#include <mutex>

namespace vopt::server {

// A server-streaming call fed by any thread: Send() queues a message (one
// write in flight at a time), Close() finishes once the queue is written.
// Lives until both gRPC is done with it and every producer let go.
template <class T>
class WriteStream : public grpc::ServerWriteReactor<T> {
 public:
  // max_queue: messages waiting beyond it drop the oldest (a slow watcher
  // gets the latest poses, the server never blocks on it).
  static std::shared_ptr<WriteStream> Create(size_t max_queue = 64) {
    std::shared_ptr<WriteStream> s(new WriteStream(max_queue));
    s->self_ = s;
    return s;
  }

  // False once closed or cancelled. replace_last: a progress message that
  // supersedes a queued one of the same kind.
  bool Send(T msg, bool replace_last = false) {
    bool start = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closing_ || done_ || cancelled_) return false;
      if (replace_last && !queue_.empty() && last_replaceable_) {
        queue_.back() = std::move(msg);
      } else {
        if (queue_.size() >= max_queue_) queue_.pop_front();
        queue_.push_back(std::move(msg));
      }
      last_replaceable_ = replace_last;
      start = !writing_;
      if (start) StartLocked();
    }
    if (start) this->StartWrite(&current_);
    return true;
  }

  void Close(const grpc::Status& status) {
    bool finish = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closing_ || done_) return;
      closing_ = true;
      final_ = status;
      if (cancelled_) queue_.clear();
      finish = !writing_ && queue_.empty();
      if (finish) finished_ = true;
    }
    if (finish) this->Finish(final_);
  }

  bool closed() const {
    std::lock_guard<std::mutex> lock(mu_);
    return closing_ || done_ || cancelled_;
  }

 private:
  explicit WriteStream(size_t max_queue) : max_queue_(max_queue == 0 ? 1 : max_queue) {}

  void StartLocked() {
    current_ = std::move(queue_.front());
    queue_.pop_front();
    if (queue_.empty()) last_replaceable_ = false;
    writing_ = true;
  }

  void OnWriteDone(bool ok) override {
    bool write = false, finish = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      writing_ = false;
      if (!ok) {
        cancelled_ = true;
        queue_.clear();
      }
      if (!queue_.empty()) {
        StartLocked();
        write = true;
      } else if ((closing_ || cancelled_) && !finished_) {
        if (!closing_) final_ = grpc::Status(grpc::StatusCode::CANCELLED, "stream broken");
        closing_ = true;
        finished_ = true;
        finish = true;
      }
    }
    if (write) this->StartWrite(&current_);
    if (finish) this->Finish(final_);
  }

  void OnCancel() override {
    bool finish = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      cancelled_ = true;
      queue_.clear();
      if (!writing_ && !finished_) {
        if (!closing_) final_ = grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client");
        closing_ = true;
        finished_ = true;
        finish = true;
      }
    }
    if (finish) this->Finish(final_);
  }

  void OnDone() override {
    std::shared_ptr<WriteStream> keep;
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
      keep = std::move(self_);
    }
  }

  const size_t max_queue_;
  mutable std::mutex mu_;
  std::deque<T> queue_;
  T current_;
  bool writing_ = false, closing_ = false, finished_ = false, cancelled_ = false, done_ = false;
  bool last_replaceable_ = false;
  grpc::Status final_;
  std::shared_ptr<WriteStream> self_;
};

// A server-streaming call refused before it starts.
template <class T>
class RejectedWrite : public grpc::ServerWriteReactor<T> {
 public:
  explicit RejectedWrite(const grpc::Status& s) { this->Finish(s); }
  void OnDone() override { delete this; }
};

// A client-streaming call refused before it starts.
template <class T>
class RejectedRead : public grpc::ServerReadReactor<T> {
 public:
  explicit RejectedRead(const grpc::Status& s) { this->Finish(s); }
  void OnDone() override { delete this; }
};

}  // namespace vopt::server
