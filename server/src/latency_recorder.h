// A window of one kind of call's latencies, as GetStats reports them.
#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

#include "vopt/v1/view_optimiser.pb.h"

namespace vopt::server {

namespace pb = ::vopt::v1;

// Latency samples of one kind of call (a window of the latest 4096).
class LatencyRecorder {
 public:
  void Add(double ms);
  void Fill(pb::LatencyStats* out) const;

 private:
  mutable std::mutex mu_;
  uint64_t count_ = 0;
  double sum_ = 0, max_ = 0;
  std::vector<double> window_;
  size_t next_ = 0;
};

}  // namespace vopt::server
