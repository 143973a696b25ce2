#include "latency_recorder.h"

#include <algorithm>

namespace vopt::server {

void LatencyRecorder::Add(double ms) {
  std::lock_guard<std::mutex> lock(mu_);
  ++count_;
  sum_ += ms;
  max_ = std::max(max_, ms);
  constexpr size_t kWindow = 4096;
  if (window_.size() < kWindow) {
    window_.push_back(ms);
  } else {
    window_[next_] = ms;
    next_ = (next_ + 1) % kWindow;
  }
}

void LatencyRecorder::Fill(pb::LatencyStats* out) const {
  std::vector<double> w;
  {
    std::lock_guard<std::mutex> lock(mu_);
    out->set_count(count_);
    out->set_mean_ms(count_ ? sum_ / static_cast<double>(count_) : 0.0);
    out->set_max_ms(max_);
    w = window_;
  }
  if (w.empty()) return;
  std::sort(w.begin(), w.end());
  out->set_p50_ms(w[w.size() / 2]);
  out->set_p99_ms(w[std::min(w.size() - 1, static_cast<size_t>(w.size() * 0.99))]);
}

}  // namespace vopt::server
