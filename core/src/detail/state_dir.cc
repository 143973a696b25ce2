#include "detail/state_dir.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "vopt/engine/crc32c.h"

namespace vopt::core::detail {

using engine::Status;
using engine::StatusOr;

namespace {

std::string Errno(int e) { return std::strerror(e); }

Status IoError(const std::string& what, const std::string& path, int e) {
  const std::string m = what + " '" + path + "' failed: " + Errno(e);
  if (e == ENOSPC || e == EDQUOT) return engine::ResourceExhausted(m);
  return engine::Internal(m);
}

Status WriteAll(int fd, const char* p, size_t n, const std::string& path) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return IoError("writing", path, errno);
    }
    p += w;
    n -= static_cast<size_t>(w);
  }
  return Status::Ok();
}

Status MakeDirs(const std::string& path) {
  for (size_t i = 1; i <= path.size(); ++i) {
    if (i != path.size() && path[i] != '/') continue;
    const std::string part = path.substr(0, i);
    if (::mkdir(part.c_str(), 0755) != 0 && errno != EEXIST) return IoError("creating directory", part, errno);
  }
  return Status::Ok();
}

}  // namespace

StateDir::StateDir(StateDir&& o) noexcept : path_(std::move(o.path_)) {}

StatusOr<StateDir> StateDir::Open(const std::string& path) {
  if (path.empty()) return engine::InvalidArgument("state directory '' invalid: empty");
  std::string p = path;
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  if (Status s = MakeDirs(p); !s.ok()) return engine::InvalidArgument("state directory: " + s.message());
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return engine::InvalidArgument("state directory '" + p + "' invalid: not a directory");
  }
  if (::access(p.c_str(), W_OK | X_OK) != 0) {
    return engine::InvalidArgument("state directory '" + p + "' invalid: not writable (" + Errno(errno) + ")");
  }
  StateDir d(p);
  if (Status s = d.SyncDir(); !s.ok()) return engine::InvalidArgument("state directory: " + s.message());
  return d;
}

Status StateDir::SyncDir() const {
  const int fd = ::open(path_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return IoError("opening directory", path_, errno);
  const int rc = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  if (rc != 0) return IoError("fsync of directory", path_, e);
  return Status::Ok();
}

Status StateDir::WriteTemp(const std::string& name, std::string_view magic,
                           std::span<const std::span<const char>> parts) const {
  if (magic.size() != kMagicBytes) return engine::Internal("state file magic must be 8 bytes");
  const std::string tmp = PathOf(name + ".tmp");
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return IoError("creating", tmp, errno);
  uint64_t length = 0;
  for (const auto& p : parts) length += p.size();
  char head[kMagicBytes + sizeof(uint64_t)];
  std::memcpy(head, magic.data(), kMagicBytes);
  std::memcpy(head + kMagicBytes, &length, sizeof length);
  uint32_t crc = Crc32c(head, sizeof head);
  Status s = WriteAll(fd, head, sizeof head, tmp);
  for (const auto& p : parts) {
    if (!s.ok()) break;
    crc = Crc32cExtend(crc, p.data(), p.size());
    s = WriteAll(fd, p.data(), p.size(), tmp);
  }
  if (s.ok()) s = WriteAll(fd, reinterpret_cast<const char*>(&crc), sizeof crc, tmp);
  if (s.ok() && ::fsync(fd) != 0) s = IoError("fsync of", tmp, errno);
  if (::close(fd) != 0 && s.ok()) s = IoError("closing", tmp, errno);
  if (!s.ok()) ::unlink(tmp.c_str());
  return s;
}

Status StateDir::CommitLocked(const std::string& name) {
  const std::string tmp = PathOf(name + ".tmp"), dst = PathOf(name);
  if (::rename(tmp.c_str(), dst.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    return IoError("renaming '" + tmp + "' to", dst, e);
  }
  return SyncDir();
}

void StateDir::DropTemp(const std::string& name) const { ::unlink(PathOf(name + ".tmp").c_str()); }

Status StateDir::RemoveLocked(std::span<const std::string> names) {
  for (const auto& n : names) {
    const std::string p = PathOf(n);
    if (::unlink(p.c_str()) != 0 && errno != ENOENT) return IoError("removing", p, errno);
  }
  return SyncDir();
}

Status StateDir::Remove(std::span<const std::string> names) {
  std::lock_guard<std::mutex> lock(mu_);
  return RemoveLocked(names);
}

StatusOr<std::vector<char>> StateDir::Read(const std::string& name, std::string_view magic) const {
  size_t which = 0;
  return Read(name, std::span<const std::string_view>(&magic, 1), &which);
}

StatusOr<std::vector<char>> StateDir::Read(const std::string& name, std::span<const std::string_view> magics,
                                           size_t* which) const {
  const std::string p = PathOf(name);
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) return engine::NotFound("'" + p + "' not found");
    return IoError("opening", p, errno);
  }
  struct stat st {};
  std::vector<char> bytes;
  Status s = Status::Ok();
  if (::fstat(fd, &st) != 0) {
    s = IoError("stat of", p, errno);
  } else {
    bytes.resize(static_cast<size_t>(st.st_size));
    size_t got = 0;
    while (s.ok() && got < bytes.size()) {
      const ssize_t r = ::read(fd, bytes.data() + got, bytes.size() - got);
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) s = IoError("reading", p, errno);
      if (r == 0) break;
      if (r > 0) got += static_cast<size_t>(r);
    }
    bytes.resize(got);
  }
  ::close(fd);
  VOPT_RETURN_IF_ERROR(s);
  constexpr size_t kFrame = kMagicBytes + sizeof(uint64_t) + sizeof(uint32_t);
  if (bytes.size() < kFrame) {
    return engine::DataLoss("'" + p + "' damaged: " + std::to_string(bytes.size()) + " bytes, shorter than a header");
  }
  const auto found = std::find(magics.begin(), magics.end(), std::string_view(bytes.data(), kMagicBytes));
  if (found == magics.end()) {
    return engine::DataLoss("'" + p + "' damaged: not a vopt state file of this kind (magic)");
  }
  *which = static_cast<size_t>(found - magics.begin());
  uint64_t length = 0;
  std::memcpy(&length, bytes.data() + kMagicBytes, sizeof length);
  if (length != bytes.size() - kFrame) {
    return engine::DataLoss("'" + p + "' damaged: header says " + std::to_string(length) + " payload bytes, the file holds " +
                            std::to_string(bytes.size() - kFrame) + " (partial write?)");
  }
  uint32_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - sizeof stored, sizeof stored);
  const uint32_t crc = Crc32c(bytes.data(), bytes.size() - sizeof stored);
  if (crc != stored) {
    char b[96];
    std::snprintf(b, sizeof b, "CRC-32C %08x, the file says %08x", crc, stored);
    return engine::DataLoss("'" + p + "' damaged: " + b);
  }
  bytes.erase(bytes.end() - sizeof stored, bytes.end());
  bytes.erase(bytes.begin(), bytes.begin() + kMagicBytes + sizeof(uint64_t));
  return bytes;
}

StatusOr<std::vector<std::string>> StateDir::List() const {
  DIR* d = ::opendir(path_.c_str());
  if (!d) return IoError("listing", path_, errno);
  std::vector<std::string> out;
  while (dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (n == "." || n == "..") continue;
    struct stat st {};
    if (::stat(PathOf(n).c_str(), &st) == 0 && S_ISREG(st.st_mode)) out.push_back(n);
  }
  ::closedir(d);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace vopt::core::detail
