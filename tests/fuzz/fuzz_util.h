// Shared by the harnesses: a per-process scratch folder for the readers that
// take a path (each input is written to one file there, beside fixed
// sibling files that detached headers may name).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace vopt::fuzz {

// A folder of this process's own under /dev/shm (else $TMPDIR or /tmp),
// removed at exit, holding "data.raw" (512 patterned bytes) and
// "data.raw.gz" (a gzip of 64 zero floats) for detached-data headers.
class Scratch {
 public:
  static Scratch& Get() {
    static Scratch s;
    return s;
  }
  // Writes data to the input file (its name ends in ext) and returns its path.
  const std::string& Write(const uint8_t* data, size_t size, const char* ext) {
    path_ = dir_ + "/input" + ext;
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) std::abort();
    if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
    return path_;
  }
  const std::string& dir() const { return dir_; }

 private:
  Scratch() {
    std::string base = "/dev/shm";
    if (access(base.c_str(), W_OK) != 0) {
      const char* t = std::getenv("TMPDIR");
      base = t && *t ? t : "/tmp";
    }
    dir_ = base + "/vopt-fuzz-" + std::to_string(getpid());
    std::filesystem::create_directories(dir_);
    {
      std::ofstream raw(dir_ + "/data.raw", std::ios::binary);
      for (int i = 0; i < 512; ++i) raw.put(static_cast<char>(i * 37 + 11));
    }
    {
      // gzip of 256 zero bytes (64 floats), made once with Python's gzip.
      static const unsigned char kGz[] = {0x1f, 0x8b, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x02, 0xff, 0x63, 0x60,
                                          0x18, 0xd9, 0x00, 0x00, 0x58, 0x85, 0x96, 0x0d, 0x00, 0x01, 0x00, 0x00};
      std::ofstream gz(dir_ + "/data.raw.gz", std::ios::binary);
      gz.write(reinterpret_cast<const char*>(kGz), sizeof kGz);
    }
  }
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string dir_, path_;
};

// A refusal's message must quote input escaped (engine::Printable): a byte
// below 0x20 or DEL in it is a bug (it would reach a terminal raw).
inline bool HasControlBytes(const std::string& message) {
  for (unsigned char c : message) {
    if (c < 0x20 || c == 0x7f) return true;
  }
  return false;
}

}  // namespace vopt::fuzz
