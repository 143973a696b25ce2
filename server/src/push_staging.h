// Staging of a chunked push: the declared size is checked against the limits
// and reserved against the staging budget (server-wide and the client's
// share) before anything is allocated; memory is then taken as the chunks
// arrive (address space is reserved at the header, pages are touched only
// as bytes land), chunks are copied into place (f32: the volume's own
// buffer) with a running CRC-32C computed in the same pass, and only a
// whole, checked push becomes a Volume. Destroying a StagedPush that never
// finished frees its buffer and its share of the staging budget.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "vopt/engine/io.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"
#include "vopt/wire/convert.h"

namespace vopt::server {

// The resolved limits (ServerOptions' staging fields with their defaults
// applied: StagingLimitsFor in push_reactor.cc).
struct StagingLimits {
  uint64_t max_volume_bytes = engine::kDefaultMaxVolumeBytes;  // raw and float size of one timestep
  uint64_t max_staging_bytes = uint64_t{8} << 30;         // every push in progress together
  uint64_t max_client_staging_bytes = uint64_t{4} << 30;  // one client's pushes in progress together
};

// Bytes held by pushes in progress (shared by all StagedPush of a server),
// in all and per client (the peer's host, or the ACL caller's token).
struct StagingAccount {
  std::atomic<uint64_t> bytes{0};
  std::atomic<int> pushes{0};
  // RESOURCE_EXHAUSTED naming the budget (its flag and value), what is held
  // and the request when `n` more bytes for `client` do not fit; else
  // reserves them.
  engine::Status Reserve(const std::string& client, uint64_t n, const StagingLimits& limits);
  void Return(const std::string& client, uint64_t n);
  uint64_t ClientBytes(const std::string& client) const;

 private:
  mutable std::mutex mu_;
  std::map<std::string, uint64_t> by_client_;
};

// A brick header's placement (header.brick): global dims >= 2 and the box
// (header dims at the brick's offset) inside the global grid, else
// INVALID_ARGUMENT naming the box and the grid.
engine::Status CheckBrick(const wire::pb::TimestepHeader& header);

class StagedPush {
 public:
  // Validates the header (INVALID_ARGUMENT naming the field), checks the
  // limits and reserves the push's staging for `client` (RESOURCE_EXHAUSTED
  // naming the budget), then reserves address space (no pages yet).
  // recycled: a float buffer of an earlier push of the scene; used (and
  // taken) when it has the right size, which spares allocating and
  // faulting in fresh pages for every timestep.
  static engine::StatusOr<std::unique_ptr<StagedPush>> Begin(const wire::pb::TimestepHeader& header,
                                                             const StagingLimits& limits,
                                                             StagingAccount* account,
                                                             std::vector<float>* recycled = nullptr,
                                                             const std::string& client = "");
  ~StagedPush();

  // INVALID_ARGUMENT for a chunk over 4 MiB or past the declared size.
  engine::Status Append(std::string_view chunk);
  // DATA_LOSS when short or the checksum differs; else the float volume
  // (the staging buffer is released either way).
  engine::StatusOr<engine::Volume> Finish();

  const wire::pb::TimestepHeader& header() const { return header_; }
  engine::DataType dtype() const { return dtype_; }
  uint64_t received() const {
    std::lock_guard<std::mutex> lock(mu_);
    return received_;
  }
  uint64_t total() const { return header_.total_bytes(); }

 private:
  StagedPush() = default;
  void Release();

  // The reactor's callbacks (Append, then Finish or the destructor) run on
  // gRPC's threads one after another: gRPC orders them, but its
  // synchronisation is not visible to ThreadSanitizer (the system gRPC is
  // not instrumented), so the chunks' writes and the handoff of the buffer
  // take this lock (uncontended: once per chunk of up to 4 MiB).
  mutable std::mutex mu_;
  wire::pb::TimestepHeader header_;
  engine::DataType dtype_ = engine::DataType::kF32;
  StagingAccount* account_ = nullptr;
  std::string client_;  // whose share reserved_ is
  uint64_t reserved_ = 0;
  uint64_t received_ = 0;
  uint32_t crc_ = 0;
  engine::Volume volume_;             // f32: chunks land in volume_.data directly (grown chunk by chunk)
  std::vector<float> float_buffer_;   // other types: the recycled buffer for the float copy
  std::unique_ptr<uint8_t[]> raw_;    // other types: raw bytes, converted at the end
};

}  // namespace vopt::server
