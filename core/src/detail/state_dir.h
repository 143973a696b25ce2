// The files of a durable scene core (CoreOptions::state_dir): one checksummed
// file per record, replaced atomically. A file is written to NAME.tmp,
// fsynced, renamed over NAME, and the directory fsynced; only then is the
// write reported done (docs/service.md "Durable state").
//
// A file: magic (8 bytes), payload length (u64), the payload, then the
// CRC-32C (u32) of everything before it; integers in host byte order
// (little-endian on the machines vopt runs on). A file whose size, magic or
// CRC does not match is damaged.
//
// Thread safety: every method may be called from any thread; Remove takes
// the directory's lock, CommitLocked and RemoveLocked need it held (renames,
// unlinks and directory fsyncs one at a time). Two writers of one NAME must
// not overlap (the core's landing strand and its locks see to it).
#pragma once

#include <cstdint>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "vopt/engine/status.h"

namespace vopt::core::detail {

inline constexpr size_t kMagicBytes = 8;

class StateDir {
 public:
  // Creates `path` (and its parents) if missing. INVALID_ARGUMENT when it is
  // not a writable directory.
  static engine::StatusOr<StateDir> Open(const std::string& path);
  StateDir(StateDir&&) noexcept;
  StateDir& operator=(StateDir&&) = delete;

  const std::string& path() const { return path_; }
  std::string PathOf(const std::string& name) const { return path_ + "/" + name; }

  // Writes magic + length + parts (in order) + CRC to NAME.tmp and fsyncs it;
  // not yet visible under NAME. Errors (RESOURCE_EXHAUSTED for a full disk,
  // else INTERNAL) name the file and leave no temporary behind.
  engine::Status WriteTemp(const std::string& name, std::string_view magic,
                           std::span<const std::span<const char>> parts) const;
  void DropTemp(const std::string& name) const;  // best effort
  // Unlinks each (missing ones are fine), then fsyncs the directory.
  engine::Status Remove(std::span<const std::string> names);

  // The payload of NAME, verified. NOT_FOUND when there is no such file;
  // DATA_LOSS naming the file and what is wrong when it is damaged.
  engine::StatusOr<std::vector<char>> Read(const std::string& name, std::string_view magic) const;
  // The same for a file of any of `magics` (its format versions); *which
  // gets the index of the one found.
  engine::StatusOr<std::vector<char>> Read(const std::string& name, std::span<const std::string_view> magics,
                                           size_t* which) const;
  // The names of the regular files in the directory, sorted.
  engine::StatusOr<std::vector<std::string>> List() const;

  // Held by callers that must order a check of their own with a commit or
  // removal (the core: "is the scene deleted?" then commit).
  std::mutex& mutex() { return mu_; }
  // Renames NAME.tmp over NAME and fsyncs the directory: the commit point.
  // The caller holds mutex().
  engine::Status CommitLocked(const std::string& name);
  // Remove with mutex() already held by the caller.
  engine::Status RemoveLocked(std::span<const std::string> names);

 private:
  explicit StateDir(std::string path) : path_(std::move(path)) {}
  engine::Status SyncDir() const;
  std::string path_;
  std::mutex mu_;
};

}  // namespace vopt::core::detail
