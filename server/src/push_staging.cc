#include "push_staging.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <algorithm>
#include <new>

#include "vopt/engine/crc32c.h"
#include "vopt/engine/number_text.h"

namespace vopt::server {

using engine::InvalidArgument;
using engine::Status;
using engine::StatusOr;

namespace {
std::string Bytes(uint64_t n) { return std::to_string(n) + " bytes"; }
// Sizes from header dims are products of three int32s and a type size: up to
// 2^95, past uint64 (a cast wrapped 2^64 to "0 bytes").
std::string Bytes128(unsigned __int128 n) {
  if (n <= UINT64_MAX) return Bytes(static_cast<uint64_t>(n));
  std::string d;
  while (n > 0) {
    d.insert(d.begin(), static_cast<char>('0' + static_cast<int>(n % 10)));
    n /= 10;
  }
  return d + " bytes";
}
}  // namespace

Status CheckBrick(const wire::pb::TimestepHeader& h) {
  const wire::pb::BrickPlacement& b = h.brick();
  const int n[3] = {b.global_nx(), b.global_ny(), b.global_nz()};
  const int o[3] = {b.x0(), b.y0(), b.z0()};
  const int d[3] = {h.nx(), h.ny(), h.nz()};
  char grid[48], box[112];
  std::snprintf(grid, sizeof grid, "%dx%dx%d", n[0], n[1], n[2]);
  std::snprintf(box, sizeof box, "[%d,%lld)x[%d,%lld)x[%d,%lld)", o[0], static_cast<long long>(o[0]) + d[0], o[1],
                static_cast<long long>(o[1]) + d[1], o[2], static_cast<long long>(o[2]) + d[2]);
  static const char* kNames[3] = {"header.brick.global_nx", "header.brick.global_ny", "header.brick.global_nz"};
  for (int i = 0; i < 3; ++i) {
    if (n[i] < 2) {
      return InvalidArgument(std::string(kNames[i]) + " " + std::to_string(n[i]) +
                             " invalid: every global dimension must be >= 2 (grid " + std::string(grid) + ")");
    }
    if (d[i] < 1 || o[i] < 0 || int64_t{o[i]} + d[i] > n[i]) {
      return InvalidArgument("brick " + std::string(box) +
                             " (header.brick offset, header dims) does not lie inside the global grid " + grid);
    }
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<StagedPush>> StagedPush::Begin(const wire::pb::TimestepHeader& h,
                                                        const StagingLimits& limits,
                                                        StagingAccount* account,
                                                        std::vector<float>* recycled,
                                                        const std::string& client) {
  VOPT_RETURN_IF_ERROR(wire::CheckSceneName(h.scene(), "header.scene"));
  VOPT_ASSIGN_OR_RETURN(engine::DataType dtype, wire::FromProto(h.dtype(), "header.dtype"));
  const int dims[3] = {h.nx(), h.ny(), h.nz()};
  const char* names[3] = {"header.nx", "header.ny", "header.nz"};
  if (h.has_brick()) VOPT_RETURN_IF_ERROR(CheckBrick(h));
  for (int i = 0; i < 3; ++i) {
    if (dims[i] < (h.has_brick() ? 1 : 2)) {
      return InvalidArgument(std::string(names[i]) + " " + std::to_string(dims[i]) +
                             " invalid: every dimension must be >= 2 (volume dims " +
                             std::to_string(h.nx()) + "x" + std::to_string(h.ny()) + "x" +
                             std::to_string(h.nz()) + ")");
    }
  }
  VOPT_RETURN_IF_ERROR(wire::CheckGeometry(h));
  const unsigned __int128 voxels = static_cast<unsigned __int128>(h.nx()) * h.ny() * h.nz();
  const unsigned __int128 expected = voxels * engine::DataTypeSize(dtype);
  if (expected != h.total_bytes()) {
    return InvalidArgument("header.total_bytes " + std::to_string(h.total_bytes()) +
                           " invalid: " + std::to_string(h.nx()) + "x" + std::to_string(h.ny()) +
                           "x" + std::to_string(h.nz()) + " " + engine::DataTypeName(dtype) +
                           " needs " + Bytes128(expected));
  }
  const unsigned __int128 float_bytes = voxels * sizeof(float);
  const uint64_t limit = limits.max_volume_bytes;
  if (expected > limit || float_bytes > limit) {
    return engine::ResourceExhausted(
        "timestep of " + Bytes(h.total_bytes()) + " (" +
        Bytes128(float_bytes) + " as float) exceeds --max-volume-bytes " +
        std::to_string(limit));
  }
  // What this push holds while staging: the raw bytes plus, for types other
  // than f32, the float copy made at the end.
  const uint64_t reserve = dtype == engine::DataType::kF32
                               ? h.total_bytes()
                               : h.total_bytes() + static_cast<uint64_t>(float_bytes);
  VOPT_RETURN_IF_ERROR(account->Reserve(client, reserve, limits)
                           .WithContext("push of step " + std::to_string(h.step()) + " to scene '" + h.scene() + "'"));
  std::unique_ptr<StagedPush> p(new StagedPush());
  p->account_ = account;
  p->client_ = client;
  p->reserved_ = reserve;
  account->pushes.fetch_add(1);
  p->header_ = h;
  p->dtype_ = dtype;
  p->volume_.nx = h.nx();
  p->volume_.ny = h.ny();
  p->volume_.nz = h.nz();
  p->volume_.sx = h.sx() > 0 ? static_cast<float>(h.sx()) : 1.0f;
  p->volume_.sy = h.sy() > 0 ? static_cast<float>(h.sy()) : 1.0f;
  p->volume_.sz = h.sz() > 0 ? static_cast<float>(h.sz()) : 1.0f;
  p->volume_.ox = h.origin().x();
  p->volume_.oy = h.origin().y();
  p->volume_.oz = h.origin().z();
  try {
    const bool reuse = recycled != nullptr && recycled->size() == static_cast<size_t>(voxels);
    // Address space only: the pages are touched (and counted in the RSS)
    // as chunks land in them (Append), so a stream that sends a header and
    // stops holds its reservation in the budget, not memory.
    if (dtype == engine::DataType::kF32) {
      if (reuse) {
        p->volume_.data = std::move(*recycled);  // resident already (the scene's spare)
      } else {
        p->volume_.data.reserve(static_cast<size_t>(voxels));
      }
    } else {
      p->raw_.reset(new uint8_t[h.total_bytes()]);  // default-initialised: untouched
      if (reuse) p->float_buffer_ = std::move(*recycled);
    }
  } catch (const std::bad_alloc&) {
    return engine::ResourceExhausted("cannot allocate " + Bytes(h.total_bytes()) +
                                     " to stage the timestep");
  }
  return p;
}

StagedPush::~StagedPush() {
  std::lock_guard<std::mutex> lock(mu_);
  Release();
}

void StagedPush::Release() {
  volume_.data = std::vector<float>();
  float_buffer_ = std::vector<float>();
  raw_.reset();
  if (account_ != nullptr) {
    account_->Return(client_, reserved_);
    account_->pushes.fetch_sub(1);
    account_ = nullptr;
  }
}

Status StagingAccount::Reserve(const std::string& client, uint64_t n, const StagingLimits& limits) {
  std::lock_guard<std::mutex> lock(mu_);
  const uint64_t held = bytes.load();
  if (held + n > limits.max_staging_bytes) {
    return engine::ResourceExhausted("it needs " + Bytes(n) + " of staging; pushes in progress already hold " +
                                     Bytes(held) + " of the staging budget --max-staging-bytes " +
                                     std::to_string(limits.max_staging_bytes));
  }
  auto it = by_client_.find(client);
  const uint64_t mine = it == by_client_.end() ? 0 : it->second;
  if (mine + n > limits.max_client_staging_bytes) {
    return engine::ResourceExhausted("it needs " + Bytes(n) + " of staging; client " + engine::Printable(client) +
                                     " already holds " + Bytes(mine) + " of its share --max-client-staging-bytes " +
                                     std::to_string(limits.max_client_staging_bytes));
  }
  by_client_[client] = mine + n;
  bytes.fetch_add(n);
  return Status::Ok();
}

void StagingAccount::Return(const std::string& client, uint64_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = by_client_.find(client);
  if (it != by_client_.end()) {
    it->second -= std::min(it->second, n);
    if (it->second == 0) by_client_.erase(it);
  }
  bytes.fetch_sub(n);
}

uint64_t StagingAccount::ClientBytes(const std::string& client) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = by_client_.find(client);
  return it == by_client_.end() ? 0 : it->second;
}

Status StagedPush::Append(std::string_view chunk) {
  std::lock_guard<std::mutex> lock(mu_);
  if (chunk.size() > wire::kMaxChunkBytes) {
    return InvalidArgument("chunk of " + Bytes(chunk.size()) + " invalid: at most " +
                           Bytes(wire::kMaxChunkBytes) + " per chunk");
  }
  if (received_ + chunk.size() > total()) {
    return InvalidArgument("chunk invalid: the stream carries more than header.total_bytes " +
                           std::to_string(total()));
  }
  if (!raw_) {
    // The floats the bytes so far reach into (a chunk may end mid-float);
    // within the capacity reserved at Begin: no reallocation.
    const size_t floats = static_cast<size_t>((received_ + chunk.size() + sizeof(float) - 1) / sizeof(float));
    if (volume_.data.size() < floats) volume_.data.resize(floats);
  }
  uint8_t* base = raw_ ? raw_.get() : reinterpret_cast<uint8_t*>(volume_.data.data());
  // One pass over the chunk: copied into place and checksummed together.
  crc_ = Crc32cCopy(crc_, base + received_, chunk.data(), chunk.size());
  received_ += chunk.size();
  return Status::Ok();
}

StatusOr<engine::Volume> StagedPush::Finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (received_ != total()) {
    Status s = engine::DataLoss("push of step " + std::to_string(header_.step()) +
                                " ended after " + Bytes(received_) + " of " + Bytes(total()));
    Release();
    return s;
  }
  if (crc_ != header_.crc32c()) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "checksum mismatch: header.crc32c 0x%08x, data 0x%08x",
                  header_.crc32c(), crc_);
    Release();
    return engine::DataLoss(buf);
  }
  engine::Volume out;
  if (raw_) {
    out.nx = volume_.nx;
    out.ny = volume_.ny;
    out.nz = volume_.nz;
    out.sx = volume_.sx;
    out.sy = volume_.sy;
    out.sz = volume_.sz;
    out.ox = volume_.ox;
    out.oy = volume_.oy;
    out.oz = volume_.oz;
    try {
      if (float_buffer_.size() == out.voxel_count()) {
        out.data = std::move(float_buffer_);
      } else {
        out.data.resize(out.voxel_count());
      }
    } catch (const std::bad_alloc&) {
      Release();
      return engine::ResourceExhausted("cannot allocate the float copy of the timestep");
    }
    if (Status s = engine::CheckFloatRange(raw_.get(), dtype_, out.voxel_count(), out.nx, out.ny); !s.ok()) {
      Release();
      return s;
    }
    engine::ConvertToFloat(raw_.get(), dtype_, out.voxel_count(), out.data.data());
  } else {
    // Little-endian f32 is already float: ConvertToFloat would be a copy.
    out = std::move(volume_);
  }
  Release();
  return out;
}

}  // namespace vopt::server
