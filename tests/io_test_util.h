// Helpers of the file-format tests (io_test, io_errors_test, tf_file_test,
// png_test), on top of io_formats_util.h's: gzip in and out, values as
// bytes, a small volume, and refusals in bulk.
#pragma once

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "io_formats_util.h"
#include "vopt/engine/io.h"

namespace vopt::engine {

using vopt::testing::ExpectSameVolume;
using vopt::testing::ReadFileBytes;
namespace fs = std::filesystem;

// The formats tests' fresh directory per test, and refusals in bulk.
class IoTest : public vopt::testing::FormatsTest {
 protected:
  // A file that must be refused INVALID_ARGUMENT with a one-line message
  // naming it and containing every keyword, control bytes escaped.
  struct Refusal {
    const char* file;
    std::string contents;
    std::vector<std::string> keywords;
  };
  void ExpectRefused(const std::vector<Refusal>& cases) const;
};

// gzip-wrapped deflate of bytes.
inline std::string Gzip(const std::string& bytes) {
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, 9, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&zs, bytes.size()) + 64, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  zs.avail_in = static_cast<uInt>(bytes.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

// The inflated bytes of a gzip (or zlib) stream.
inline std::string Gunzip(const char* data, size_t size) {
  z_stream zs{};
  EXPECT_EQ(inflateInit2(&zs, 32 + MAX_WBITS), Z_OK);
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data));
  zs.avail_in = static_cast<uInt>(size);
  std::string out;
  char buf[1 << 16];
  int rc = Z_OK;
  while (rc == Z_OK) {
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof buf;
    rc = inflate(&zs, Z_NO_FLUSH);
    out.append(buf, sizeof buf - zs.avail_out);
  }
  EXPECT_EQ(rc, Z_STREAM_END);
  inflateEnd(&zs);
  return out;
}

template <typename T>
std::string Bytes(const std::vector<T>& values, bool big_endian) {
  std::string out;
  for (T v : values) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // the host is little-endian
    if (big_endian) std::reverse(b, b + sizeof(T));
    out.append(b, sizeof(T));
  }
  return out;
}

inline Volume TestVolume() {
  Volume v;
  v.nx = 5;
  v.ny = 4;
  v.nz = 3;
  v.sx = 0.5f;
  v.sy = 1.25f;
  v.sz = 2.0f;
  for (size_t i = 0; i < v.voxel_count(); ++i) {
    v.data.push_back(static_cast<float>(i) * 0.37f - 7.0f);
  }
  v.data[3] = std::numeric_limits<float>::quiet_NaN();  // passed through
  return v;
}

inline void IoTest::ExpectRefused(const std::vector<Refusal>& cases) const {
  for (const Refusal& c : cases) {
    SCOPED_TRACE(c.file);
    const std::string path = Write(c.file, c.contents);
    const Status s = ReadVolume(path).status();
    for (const std::string& k : c.keywords) EXPECT_REFUSED(s, StatusCode::kInvalidArgument, path, k);
    for (char ch : s.message()) EXPECT_GE(static_cast<unsigned char>(ch), 0x20) << s.message();
  }
}


}  // namespace vopt::engine
