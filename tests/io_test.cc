// File formats: volumes (NRRD, VTK legacy, raw), transfer functions (the
// project's JSON and ParaView presets) and PNG.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "test_util.h"
#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed at the end.
class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("vopt_io_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  std::string Write(const std::string& name, const std::string& bytes) const {
    const std::string path = Path(name);
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path;
  }

  // A file that must be refused INVALID_ARGUMENT with a one-line message
  // naming it and containing every keyword, control bytes escaped.
  struct Refusal {
    const char* file;
    std::string contents;
    std::vector<std::string> keywords;
  };
  void ExpectRefused(const std::vector<Refusal>& cases) const;

  fs::path dir_;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// gzip-wrapped deflate of bytes.
std::string Gzip(const std::string& bytes) {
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
std::string Gunzip(const char* data, size_t size) {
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

// gmock's HasSubstr without gmock.
#define EXPECT_CONTAINS(text, part)                                        \
  EXPECT_NE(std::string(text).find(part), std::string::npos)              \
      << "\"" << (text) << "\" does not contain \"" << (part) << "\""

// Asserts a failed status with the code whose message names the file and
// contains the key word.
#define EXPECT_ERROR(status_expr, want_code, file_path, keyword)                     \
  do {                                                                              \
    const Status s_ = (status_expr);                                                \
    EXPECT_FALSE(s_.ok());                                                          \
    EXPECT_EQ(s_.code(), (want_code)) << s_.ToString();                             \
    EXPECT_CONTAINS(s_.message(), fs::path(file_path).filename().string());         \
    EXPECT_CONTAINS(s_.message(), keyword);                                         \
  } while (0)

// ---------------------------------------------------------------- NRRD ----

struct RealVolume {
  const char* name;
  int n;
  bool is_float;
};

TEST(RealVolumes, MatchTheirRawBytes) {
  for (const RealVolume rv : {RealVolume{"ironprot.nrrd", 68, false},
                              RealVolume{"neghip.nrrd", 66, false},
                              RealVolume{"hydrogen.nrrd", 64, true}}) {
    SCOPED_TRACE(rv.name);
    const std::string path = vopt::testing::DataPath(rv.name);
    StatusOr<Volume> v = ReadVolume(path);
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    EXPECT_EQ(v->nx, rv.n);
    EXPECT_EQ(v->ny, rv.n);
    EXPECT_EQ(v->nz, rv.n);
    EXPECT_EQ(v->sx, 1.0f);
    EXPECT_EQ(v->sy, 1.0f);
    EXPECT_EQ(v->sz, 1.0f);
    const size_t count = static_cast<size_t>(rv.n) * rv.n * rv.n;
    ASSERT_EQ(v->data.size(), count);

    // The file's own bytes after the header, inflated where the file is gzip.
    const std::string file = ReadAll(path);
    const size_t header_end = file.find("\n\n");
    ASSERT_NE(header_end, std::string::npos);
    std::string body = file.substr(header_end + 2);
    if (file.substr(0, header_end).find("encoding: gzip") != std::string::npos) {
      body = Gunzip(body.data(), body.size());
    }
    const char* data = body.data();
    const size_t esize = rv.is_float ? 4 : 1;
    ASSERT_GE(body.size(), count * esize);
    auto raw = [&](size_t i) -> float {
      if (!rv.is_float) return static_cast<float>(static_cast<uint8_t>(data[i]));
      float f;
      std::memcpy(&f, data + i * 4, 4);
      return f;
    };
    // Spot values, then everything.
    const size_t n = static_cast<size_t>(rv.n);
    for (size_t i : {size_t{0}, n / 2 + n * (n / 2) + n * n * (n / 2), count / 3, count - 1}) {
      EXPECT_EQ(v->data[i], raw(i)) << "voxel " << i;
    }
    size_t mismatches = 0;
    bool any_nonzero = false;
    for (size_t i = 0; i < count; ++i) {
      if (v->data[i] != raw(i)) ++mismatches;
      if (v->data[i] != 0.0f) any_nonzero = true;
    }
    EXPECT_EQ(mismatches, 0u);
    EXPECT_TRUE(any_nonzero);
  }
}

Volume TestVolume() {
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

void ExpectSameVolume(const Volume& a, const Volume& b) {
  EXPECT_EQ(a.nx, b.nx);
  EXPECT_EQ(a.ny, b.ny);
  EXPECT_EQ(a.nz, b.nz);
  EXPECT_EQ(a.sx, b.sx);
  EXPECT_EQ(a.sy, b.sy);
  EXPECT_EQ(a.sz, b.sz);
  ASSERT_EQ(a.data.size(), b.data.size());
  for (size_t i = 0; i < a.data.size(); ++i) {
    if (std::isnan(a.data[i])) {
      EXPECT_TRUE(std::isnan(b.data[i])) << i;
    } else {
      EXPECT_EQ(a.data[i], b.data[i]) << i;
    }
  }
}

TEST_F(IoTest, NrrdRoundTripRawAndGzip) {
  const Volume v = TestVolume();
  for (bool gzip : {false, true}) {
    SCOPED_TRACE(gzip ? "gzip" : "raw");
    const std::string path = Path(gzip ? "v.nrrd.gz" : "v.nrrd");
    ASSERT_TRUE(WriteNrrd(path, v, gzip).ok());
    const std::string file = ReadAll(path);
    EXPECT_EQ(file.rfind("NRRD0004\n", 0), 0u);
    EXPECT_CONTAINS(file, gzip ? "encoding: gzip\n" : "encoding: raw\n");
    EXPECT_CONTAINS(file, "spacings: 0.5 1.25 2\n");
    StatusOr<Volume> r = ReadVolume(path);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ExpectSameVolume(v, *r);
  }
}

TEST_F(IoTest, NrrdGzipLargerThanOneChunk) {
  Volume v;
  v.nx = 128;
  v.ny = 64;
  v.nz = 70;  // 2.2 MiB of floats: several inflate chunks
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (size_t i = 0; i < v.voxel_count(); ++i) v.data.push_back(u(rng));
  const std::string path = Path("big.nrrd");
  ASSERT_TRUE(WriteNrrd(path, v, true).ok());
  StatusOr<Volume> r = ReadVolume(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->data, v.data);
}

TEST_F(IoTest, HandWrittenGzipNrrd) {
  const std::vector<uint16_t> values = {0, 1, 2, 300, 40000, 65535, 7, 8, 9, 10, 11, 12};
  const std::string header =
      "NRRD0005\n"
      "# a comment\n"
      "type: unsigned short\n"
      "dimension: 3\n"
      "sizes: 3 2 2\n"
      "endian: little\n"
      "encoding: gz\n"
      "content: test:=ignored\n"
      "spacings: 2 3 4\n"
      "\n";
  const std::string path = Write("hand.nrrd", header + Gzip(Bytes(values, false)));
  StatusOr<Volume> v = ReadVolume(path);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->nx, 3);
  EXPECT_EQ(v->ny, 2);
  EXPECT_EQ(v->nz, 2);
  EXPECT_EQ(v->sx, 2.0f);
  EXPECT_EQ(v->sy, 3.0f);
  EXPECT_EQ(v->sz, 4.0f);
  ASSERT_EQ(v->data.size(), values.size());
  for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(v->data[i], values[i]);

  // A zlib (not gzip) stream, as compress2 writes it, is accepted too.
  const std::string raw = Bytes(values, false);
  std::string z(compressBound(raw.size()), '\0');
  uLongf zlen = z.size();
  ASSERT_EQ(compress2(reinterpret_cast<Bytef*>(z.data()), &zlen,
                      reinterpret_cast<const Bytef*>(raw.data()), raw.size(), 6),
            Z_OK);
  z.resize(zlen);
  StatusOr<Volume> w = ReadVolume(Write("zlib.nrrd", header + z));
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_EQ(w->data, v->data);
}

TEST_F(IoTest, NrrdSpaceDirections) {
  const std::string path = Write(
      "dirs.nrrd",
      "NRRD0004\r\n"
      "type: uint8\r\n"
      "dimension: 3\r\n"
      "space: right-anterior-superior\r\n"
      "sizes: 2 2 2\r\n"
      "space directions: (0.5,0,0) (0,0,-2) (3,4,0)\r\n"
      "kinds: domain domain domain\r\n"
      "content:\r\n"
      "author:=someone\r\n"
      "space origin: (0,0,0)\r\n"
      "encoding: raw\r\n"
      "\r\n" +
          std::string("\x01\x02\x03\x04\x05\x06\x07\x08", 8));
  StatusOr<Volume> v = ReadVolume(path);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_FLOAT_EQ(v->sx, 0.5f);
  EXPECT_FLOAT_EQ(v->sy, 2.0f);
  EXPECT_FLOAT_EQ(v->sz, 5.0f);
  EXPECT_EQ(v->data, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST_F(IoTest, NrrdBigEndianUshortAndOtherTypes) {
  {
    const std::vector<uint16_t> values = {1, 258, 65535, 4096, 5, 6, 7, 8};
    const std::string path = Write("be.nrrd",
                                   "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 2 2 2\n"
                                   "endian: big\nencoding: raw\n\n" +
                                       Bytes(values, true));
    StatusOr<Volume> v = ReadVolume(path);
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(v->data[i], values[i]);
  }
  {
    const std::vector<int16_t> values = {-32768, -1, 0, 1, 32767, 2, 3, 4};
    StatusOr<Volume> v = ReadVolume(Write("s.nrrd",
                                          "NRRD0004\ntype: signed short int\ndimension: 3\n"
                                          "sizes: 2 2 2\nendian: little\nencoding: raw\n\n" +
                                              Bytes(values, false)));
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(v->data[i], values[i]);
  }
  {
    const std::vector<int32_t> values = {-100000, -1, 0, 1, 100000, 2, 3, 4};
    StatusOr<Volume> v = ReadVolume(Write("i.nrrd",
                                          "NRRD0004\ntype: int32\ndimension: 3\n"
                                          "sizes: 2 2 2\nendian: big\nencoding: raw\n\n" +
                                              Bytes(values, true)));
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(v->data[i], values[i]);
  }
  {
    const std::vector<double> values = {-1.5, 0.25, 1e10, 3, 4, 5, 6, 7};
    StatusOr<Volume> v = ReadVolume(Write("d.nrrd",
                                          "NRRD0004\ntype: double\ndimension: 3\n"
                                          "sizes: 2 2 2\nendian: little\nencoding: raw\n\n" +
                                              Bytes(values, false)));
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(v->data[i], static_cast<float>(values[i]));
  }
  {
    // One-byte types need no endian; ascii encoding; trailing bytes ignored.
    StatusOr<Volume> v = ReadVolume(Write("a.nrrd",
                                          "NRRD0004\ntype: float\ndimension: 3\n"
                                          "sizes: 2 2 2\nencoding: ascii\n\n"
                                          "1 2.5 -3\n4e1 nan 6\n7 8\n"));
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    EXPECT_EQ(v->data[1], 2.5f);
    EXPECT_EQ(v->data[3], 40.0f);
    EXPECT_TRUE(std::isnan(v->data[4]));  // the NaN policy decides later
  }
}

// ----------------------------------------------------------------- VTK ----

TEST_F(IoTest, VtkBinaryBigEndian) {
  const std::vector<float> values = {0.5f, -1.0f, 2.0f, 3.0f, 4.0f, 5.0f,
                                     6.0f, 7.0f,  8.0f, 9.0f, 10.0f, 11.0f};
  const std::string path = Write("b.vtk",
                                 "# vtk DataFile Version 3.0\n"
                                 "a test volume\n"
                                 "BINARY\n"
                                 "DATASET STRUCTURED_POINTS\n"
                                 "DIMENSIONS 2 3 2\n"
                                 "ORIGIN 0 0 0\n"
                                 "SPACING 0.5 1 2\n"
                                 "POINT_DATA 12\n"
                                 "SCALARS density float 1\n"
                                 "LOOKUP_TABLE default\n" +
                                     Bytes(values, true));
  StatusOr<Volume> v = ReadVolume(path);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->nx, 2);
  EXPECT_EQ(v->ny, 3);
  EXPECT_EQ(v->nz, 2);
  EXPECT_EQ(v->sx, 0.5f);
  EXPECT_EQ(v->sy, 1.0f);
  EXPECT_EQ(v->sz, 2.0f);
  EXPECT_EQ(v->data, values);

  const std::vector<int16_t> shorts = {-5, 10, 300, -300, 1, 2, 3, 4};
  StatusOr<Volume> s = ReadVolume(Write("s.vtk",
                                        "# vtk DataFile Version 2.0\nshorts\nBINARY\n"
                                        "DATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
                                        "ASPECT_RATIO 1 1 3\nPOINT_DATA 8\n"
                                        "SCALARS s short\nLOOKUP_TABLE default\n" +
                                            Bytes(shorts, true)));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->sz, 3.0f);
  for (size_t i = 0; i < shorts.size(); ++i) EXPECT_EQ(s->data[i], shorts[i]);
}

TEST_F(IoTest, VtkAscii) {
  const std::string path = Write("a.vtk",
                                 "# vtk DataFile Version 3.0\n"
                                 "ascii volume\n"
                                 "ASCII\n"
                                 "DATASET STRUCTURED_POINTS\n"
                                 "DIMENSIONS 2 2 2\n"
                                 "ASPECT_RATIO 1 2 1\n"
                                 "ORIGIN 0 0 0\n"
                                 "\n"
                                 "POINT_DATA 8\n"
                                 "SCALARS v unsigned_char\n"
                                 "LOOKUP_TABLE default\n"
                                 "0 1 2\n3 4\n 5 6 255\n");
  StatusOr<Volume> v = ReadVolume(path);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->sy, 2.0f);
  EXPECT_EQ(v->data, (std::vector<float>{0, 1, 2, 3, 4, 5, 6, 255}));
}

// ----------------------------------------------------------------- raw ----

TEST_F(IoTest, RawWithSpec) {
  const std::vector<uint16_t> values = {1, 2, 3, 4, 5, 6, 7, 65535, 9, 10, 11, 12};
  RawVolumeSpec spec;
  spec.nx = 2;
  spec.ny = 3;
  spec.nz = 2;
  spec.dtype = DataType::kU16;
  spec.sx = 0.25f;
  for (bool big : {false, true}) {
    spec.big_endian = big;
    const std::string path = Write(big ? "be.raw" : "le.raw", Bytes(values, big));
    StatusOr<Volume> v = ReadRawVolume(path, spec);
    ASSERT_TRUE(v.ok()) << v.status().ToString();
    EXPECT_EQ(v->nx, 2);
    EXPECT_EQ(v->ny, 3);
    EXPECT_EQ(v->nz, 2);
    EXPECT_EQ(v->sx, 0.25f);
    for (size_t i = 0; i < values.size(); ++i) EXPECT_EQ(v->data[i], values[i]);
  }
  const std::string small = Write("small.raw", Bytes(values, false).substr(0, 10));
  spec.big_endian = false;
  EXPECT_ERROR(ReadRawVolume(small, spec).status(), StatusCode::kDataLoss, small, "truncated");
  const std::string large = Write("large.raw", Bytes(values, false) + "xx");
  EXPECT_ERROR(ReadRawVolume(large, spec).status(), StatusCode::kInvalidArgument, large,
               "mismatch");
  RawVolumeSpec bad = spec;
  bad.nz = 1;
  EXPECT_ERROR(ReadRawVolume(small, bad).status(), StatusCode::kInvalidArgument, small, ">= 2");
  bad = spec;
  bad.sy = 0.0f;
  EXPECT_ERROR(ReadRawVolume(small, bad).status(), StatusCode::kInvalidArgument, small, "spacing");
  EXPECT_ERROR(ReadRawVolume(Path("none.raw"), spec).status(), StatusCode::kNotFound, "none.raw",
               "no such file");
}

TEST(DataTypes, NamesAndSizes) {
  struct Case {
    const char* name;
    DataType type;
  };
  for (const Case c : {Case{"u8", DataType::kU8}, Case{"uchar", DataType::kU8},
                       Case{"unsigned char", DataType::kU8}, Case{"unsigned_char", DataType::kU8},
                       Case{"uint8_t", DataType::kU8}, Case{"u16", DataType::kU16},
                       Case{"unsigned_short", DataType::kU16}, Case{"uint16", DataType::kU16},
                       Case{"short", DataType::kI16}, Case{"int16", DataType::kI16},
                       Case{"int", DataType::kI32}, Case{"i32", DataType::kI32},
                       Case{"float", DataType::kF32}, Case{"F32", DataType::kF32},
                       Case{"double", DataType::kF64}, Case{"f64", DataType::kF64}}) {
    StatusOr<DataType> t = ParseDataType(c.name);
    ASSERT_TRUE(t.ok()) << c.name;
    EXPECT_EQ(*t, c.type) << c.name;
  }
  StatusOr<DataType> bad = ParseDataType("uint64");
  ASSERT_FALSE(bad.ok());
  EXPECT_CONTAINS(bad.status().message(), "uint64");
  EXPECT_STREQ(DataTypeName(DataType::kI16), "i16");
  EXPECT_EQ(DataTypeSize(DataType::kF64), 8u);
  EXPECT_EQ(DataTypeSize(DataType::kU16), 2u);
  const uint8_t le[4] = {0x01, 0x02, 0xff, 0xff};
  float out[2];
  ConvertToFloat(le, DataType::kI16, 2, out);
  EXPECT_EQ(out[0], 513.0f);
  EXPECT_EQ(out[1], -1.0f);
}

// -------------------------------------------------------------- errors ----

std::string NrrdHeader(const std::string& fields) { return "NRRD0004\n" + fields + "\n"; }

TEST_F(IoTest, VolumeErrors) {
  const std::string ok_fields =
      "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  const std::string eight(8, '\x01');
  struct Case {
    const char* file;
    std::string contents;
    StatusCode code;
    const char* keyword;
  };
  const std::vector<Case> cases = {
      {"magic.nrrd", "P6\n2 2\n255\nxxxxxxxxxxxx", StatusCode::kInvalidArgument, "magic"},
      {"empty.nrrd", "", StatusCode::kInvalidArgument, "empty"},
      {"type.nrrd", NrrdHeader("type: uint64\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n") +
                        eight,
       StatusCode::kInvalidArgument, "uint64"},
      {"dim2.nrrd", NrrdHeader("type: uchar\ndimension: 2\nsizes: 2 2\nencoding: raw\n"),
       StatusCode::kInvalidArgument, "dimension"},
      {"size0.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 2 0 2\nencoding: raw\n"),
       StatusCode::kInvalidArgument, ">= 2"},
      {"size1.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 2 2 1\nencoding: raw\n"),
       StatusCode::kInvalidArgument, ">= 2"},
      {"sizeabc.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 2 abc 2\nencoding: raw\n"),
       StatusCode::kInvalidArgument, "abc"},
      {"sizeneg.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 2 -4 2\nencoding: raw\n"),
       StatusCode::kInvalidArgument, "-4"},
      {"sizes2.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 2 2\nencoding: raw\n"),
       StatusCode::kInvalidArgument, "3 numbers"},
      {"overflow.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 4294967296 4294967296 4294967296\n"
                  "encoding: raw\n") + eight,
       StatusCode::kInvalidArgument, "overflow"},
      {"absurd.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 4096 4096 2048\nencoding: raw\n") + eight,
       StatusCode::kInvalidArgument, "absurd"},
      {"short.nrrd",
       NrrdHeader("type: float\ndimension: 3\nsizes: 1000 1000 1000\nendian: little\n"
                  "encoding: raw\n") + eight,
       StatusCode::kDataLoss, "truncated"},
      {"noendian.nrrd",
       NrrdHeader("type: short\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n") + eight + eight,
       StatusCode::kInvalidArgument, "endian"},
      {"badendian.nrrd",
       NrrdHeader("type: short\ndimension: 3\nsizes: 2 2 2\nendian: middle\nencoding: raw\n"),
       StatusCode::kInvalidArgument, "middle"},
      {"notype.nrrd", NrrdHeader("dimension: 3\nsizes: 2 2 2\nencoding: raw\n") + eight,
       StatusCode::kInvalidArgument, "'type' missing"},
      {"nosizes.nrrd", NrrdHeader("type: uchar\ndimension: 3\nencoding: raw\n") + eight,
       StatusCode::kInvalidArgument, "'sizes' missing"},
      {"noenc.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 2 2 2\n") + eight,
       StatusCode::kInvalidArgument, "'encoding' missing"},
      {"bzip.nrrd", NrrdHeader(
                        "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: bzip2\n") + eight,
       StatusCode::kDataLoss, "bzip2 stream corrupt"},  // bzip2 is read now; these bytes are not bzip2
      {"unknown.nrrd", NrrdHeader(ok_fields + "colour: red\n") + eight,
       StatusCode::kInvalidArgument, "unknown field 'colour'"},
      {"malformed.nrrd", NrrdHeader(ok_fields + "this is not a field\n") + eight,
       StatusCode::kInvalidArgument, "malformed"},
      {"noblank.nrrd", "NRRD0004\n" + ok_fields, StatusCode::kInvalidArgument, "blank line"},
      {"spacing0.nrrd", NrrdHeader(ok_fields + "spacings: 1 0 1\n") + eight,
       StatusCode::kInvalidArgument, "spacing"},
      {"spacingnan.nrrd", NrrdHeader(ok_fields + "spacings: 1 nan 1\n") + eight,
       StatusCode::kInvalidArgument, "finite"},
      {"dirnone.nrrd",
       NrrdHeader(ok_fields + "space directions: none (1,0,0) (0,1,0)\n") + eight,
       StatusCode::kInvalidArgument, "none"},
      {"detached.nrrd", NrrdHeader(ok_fields + "data file: detached.raw\n"),
       StatusCode::kNotFound, "data file"},  // detached data is read now; this one is missing
      {"gzshort.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n") +
           Gzip(std::string(10, 'a')),
       StatusCode::kDataLoss, "truncated"},
      {"gzcut.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 64 64 64\nencoding: gzip\n") +
           Gzip(std::string(64 * 64 * 64, 'a')).substr(0, 40),
       StatusCode::kDataLoss, "truncated"},
      {"gzcrc.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n") + [] {
         std::string z = Gzip(std::string(64, 'a'));
         z[z.size() - 8] = static_cast<char>(z[z.size() - 8] ^ 0x01);  // the CRC-32's low byte
         return z;
       }(),
       StatusCode::kDataLoss, "incorrect data check"},
      {"gznotrailer.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n") +
           Gzip(std::string(64, 'a')).substr(0, Gzip(std::string(64, 'a')).size() - 8),
       StatusCode::kDataLoss, "checksum trailer"},
      {"gzcorrupt.nrrd",
       NrrdHeader("type: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n") +
           "\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03" + std::string(40, '\xff'),
       StatusCode::kDataLoss, "corrupt"},
      {"vtktoofew.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "POINT_DATA 8\nSCALARS v float\nLOOKUP_TABLE default\n1 2 3 4 5 6 7\n",
       StatusCode::kInvalidArgument, "too few"},
      {"vtkbadvalue.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "POINT_DATA 8\nSCALARS v float\nLOOKUP_TABLE default\n1 2 3 x4 5 6 7 8\n",
       StatusCode::kInvalidArgument, "not a number"},
      {"vtkncomp.vtk",
       "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "POINT_DATA 8\nSCALARS v unsigned_char 3\nLOOKUP_TABLE default\n" + std::string(24, 'a'),
       StatusCode::kInvalidArgument, "components"},
      {"vtkuint.vtk",
       "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "POINT_DATA 8\nSCALARS v unsigned_int\nLOOKUP_TABLE default\n" + std::string(32, 'a'),
       StatusCode::kInvalidArgument, "unsigned_int"},
      {"vtkgrid.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n",
       StatusCode::kInvalidArgument, "UNSTRUCTURED_GRID"},
      {"vtkcount.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "POINT_DATA 9\nSCALARS v float\n1 2 3 4 5 6 7 8 9\n",
       StatusCode::kInvalidArgument, "POINT_DATA"},
      {"vtkshort.vtk",
       "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "POINT_DATA 8\nSCALARS v float\nLOOKUP_TABLE default\n" + std::string(31, 'a'),
       StatusCode::kDataLoss, "truncated"},
      {"vtkmode.vtk", "# vtk DataFile Version 3.0\nt\nHEX\n", StatusCode::kInvalidArgument,
       "ASCII or BINARY"},
      {"vtkends.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n",
       StatusCode::kInvalidArgument, "POINT_DATA"},
      {"vtkunknown.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
       "COLOUR red\n",
       StatusCode::kInvalidArgument, "COLOUR"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const std::string path = Write(c.file, c.contents);
    EXPECT_ERROR(ReadVolume(path).status(), c.code, path, c.keyword);
  }
  const std::string missing = Path("missing.nrrd");
  EXPECT_ERROR(ReadVolume(missing).status(), StatusCode::kNotFound, missing, "no such file");
  EXPECT_ERROR(ReadVolume(dir_.string()).status(), StatusCode::kInvalidArgument, dir_.string(),
               "directory");
}

void IoTest::ExpectRefused(const std::vector<Refusal>& cases) const {
  for (const Refusal& c : cases) {
    SCOPED_TRACE(c.file);
    const std::string path = Write(c.file, c.contents);
    const Status s = ReadVolume(path).status();
    for (const std::string& k : c.keywords) EXPECT_ERROR(s, StatusCode::kInvalidArgument, path, k);
    for (char ch : s.message()) EXPECT_GE(static_cast<unsigned char>(ch), 0x20) << s.message();
  }
}

// Review finding: gzip NRRD with twice the declared data was accepted
// silently. Every encoding now refuses data past the declared size, naming
// both sizes.
TEST_F(IoTest, NrrdDataLongerThanDeclaredIsRefused) {
  const std::string u8 = "type: uchar\ndimension: 3\nsizes: 2 2 2\n";
  const std::string twice(16, '\x05');
  const std::string big = "type: uchar\ndimension: 3\nsizes: 128 128 64\nencoding: gzip\n";
  ExpectRefused({
      {"gz2x.nrrd", NrrdHeader(u8 + "encoding: gzip\n") + Gzip(twice),
       {"gzip data longer than declared", "expected 8 bytes", "holds 16 bytes"}},
      // Twice a declared size of one chunk and more: inflated past the old
      // one-chunk look-ahead.
      {"gz2xbig.nrrd", NrrdHeader(big) + Gzip(std::string(2 * 128 * 128 * 64, 'a')),
       {"gzip data longer than declared", "expected 1048576 bytes", "holds 2097152 bytes"}},
      {"gztrail.nrrd", NrrdHeader(u8 + "encoding: gzip\n") + Gzip(twice.substr(8)) + "junk",
       {"4 bytes follow the end of the gzip stream"}},
      {"gz2members.nrrd",
       NrrdHeader(u8 + "encoding: gzip\n") + Gzip(twice.substr(8)) + Gzip(twice.substr(8)),
       {"follow the end of the gzip stream", "only one gzip stream"}},
      {"raw2x.nrrd", NrrdHeader(u8 + "encoding: raw\n") + twice,
       {"data longer than declared", "8 u8 = 8 bytes", "16 bytes follow"}},
      {"rawskip.nrrd", NrrdHeader(u8 + "encoding: raw\nbyte skip: 4\n") + twice,
       {"data longer than declared", "8 u8 = 8 bytes", "12 bytes follow"}},
      {"ascii9.nrrd", NrrdHeader(u8 + "encoding: ascii\n") + "1 2 3 4 5 6 7 8 9\n",
       {"more ascii values than declared", "declares 8", "'9'"}},
  });
  // Detached raw data: the data file is named.
  Write("d.raw", twice);
  const std::string nhdr = Write("d.nhdr", "NRRD0004\n" + u8 + "encoding: raw\ndata file: d.raw\n");
  EXPECT_ERROR(ReadVolume(nhdr).status(), StatusCode::kInvalidArgument, "d.raw",
               "data longer than declared");
  // Exactly the declared size still reads; trailing whitespace after ascii is fine; byte
  // skip -1 takes the last bytes of a longer file.
  EXPECT_TRUE(ReadVolume(Write("ok.nrrd", NrrdHeader(u8 + "encoding: gzip\n") + Gzip(twice.substr(8))))
                  .ok());
  EXPECT_TRUE(ReadVolume(Write("ok.txt.nrrd", NrrdHeader(u8 + "encoding: ascii\n") + "1 2 3 4 5 6 7 8\n\n  "))
                  .ok());
  EXPECT_TRUE(ReadVolume(Write("end.nrrd", NrrdHeader(u8 + "encoding: raw\nbyte skip: -1\n") + twice))
                  .ok());
}

// Review finding: a malformed 'space directions' was accepted silently.
TEST_F(IoTest, NrrdMalformedSpaceDirectionsAreRefused) {
  const std::string u8 = "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  const std::string eight(8, '\x01');
  const auto file = [&](const std::string& fields) { return NrrdHeader(u8 + fields) + eight; };
  ExpectRefused({
      {"two.nrrd", file("space directions: (1,0,0) (0,1) (0,0,1)\n"),
       {"space directions '(1,0,0) (0,1) (0,0,1)'", "vector '(0,1)' has 2 components", "expected 3"}},
      {"one.nrrd", file("space directions: (1) (1) (1)\n"),
       {"space directions '(1) (1) (1)'", "vector '(1)' has 1 component"}},
      {"four.nrrd", file("space directions: (1,0,0,0) (0,1,0,0) (0,0,1,0)\n"),
       {"vector '(1,0,0,0)' has 4 components"}},
      {"ctl.nrrd", file("space directions: (1,0,0) (0,1,0) (0,0,1)\x1b[31m\n"),
       {"space directions '(1,0,0) (0,1,0) (0,0,1)\\x1b[31m'", "exactly 3 vectors"}},
      {"both.nrrd", file("spacings: 1 1 1\nspace directions: garbage\n"),
       {"spacings '1 1 1' and space directions 'garbage' both given"}},
      {"sdim.nrrd", file("space dimension: 2\nspace directions: (1,0) (0,1) (1,1)\n"),
       {"space dimension 2 unsupported"}},
      {"sdimx.nrrd", file("space dimension: three\n"), {"space dimension 'three'"}},
      {"space.nrrd", file("space: left-posterior-superior-time\n"),
       {"space 'left-posterior-superior-time' unsupported", "3-D space"}},
      {"origin2.nrrd", file("space origin: (1,2)\n"),
       {"space origin '(1,2)'", "vector '(1,2)' has 2 components"}},
  });
  // What ITK and Slicer write reads.
  StatusOr<Volume> v = ReadVolume(Write(
      "lps.nrrd", NrrdHeader(u8 + "space: LPS\nspace directions: (2,0,0)(0,3,0) (0,0,4)\n"
                                   "space origin: (1,2,3)\n") + eight));
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->sx, 2.0f);
  EXPECT_EQ(v->sz, 4.0f);
}

// Review finding: f64 values of +-1e308 were refused later as "-inf"; the
// readers now name the value itself.
TEST_F(IoTest, F64BeyondFloatRangeInFilesIsNamed) {
  std::vector<double> values = {1, 2, 3, -1e308, 5, 1e308, 7, 8};
  const std::string f64 = "type: double\ndimension: 3\nsizes: 2 2 2\n";
  const std::string raw = Write("raw.nrrd", NrrdHeader(f64 + "endian: little\nencoding: raw\n") +
                                                Bytes(values, false));
  EXPECT_ERROR(ReadVolume(raw).status(), StatusCode::kInvalidArgument, raw,
               "f64 value -1e+308 at element 3 exceeds float's range (magnitude at most 3.40282347e+38)");
  const std::string gz = Write("gz.nrrd", NrrdHeader(f64 + "endian: big\nencoding: gzip\n") +
                                              Gzip(Bytes(values, true)));
  EXPECT_ERROR(ReadVolume(gz).status(), StatusCode::kInvalidArgument, gz, "f64 value -1e+308 at element 3");
  values[3] = 4;
  const std::string pos = Write("pos.nrrd", NrrdHeader(f64 + "endian: little\nencoding: raw\n") +
                                                Bytes(values, false));
  EXPECT_ERROR(ReadVolume(pos).status(), StatusCode::kInvalidArgument, pos, "f64 value 1e+308 at element 5");
  RawVolumeSpec spec;
  spec.nx = spec.ny = spec.nz = 2;
  spec.dtype = DataType::kF64;
  const std::string headerless = Write("v.raw", Bytes(values, false));
  EXPECT_ERROR(ReadRawVolume(headerless, spec).status(), StatusCode::kInvalidArgument, headerless,
               "f64 value 1e+308 at element 5");
  // Text: the value as written (a float cast of it would be undefined).
  const std::string ascii = "type: float\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n";
  const std::string big = Write("big.nrrd", NrrdHeader(ascii) + "1 2 3 4 5 1e308 7 8\n");
  EXPECT_ERROR(ReadVolume(big).status(), StatusCode::kInvalidArgument, big,
               "ascii value 5 '1e308' exceeds float's range");
  const std::string huge = Write("huge.nrrd", NrrdHeader(ascii) + "1 2 -1e999 4 5 6 7 8\n");
  EXPECT_ERROR(ReadVolume(huge).status(), StatusCode::kInvalidArgument, huge,
               "ascii value 2 '-1e999' exceeds float's range");
  // The largest float and values that underflow to 0 still read.
  StatusOr<Volume> ok =
      ReadVolume(Write("ok.nrrd", NrrdHeader(ascii) + "3.4028234e38 1e-999 3 4 5 6 7 8\n"));
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->data[0], std::numeric_limits<float>::max());
  EXPECT_EQ(ok->data[1], 0.0f);
}

// Review finding: a voxel count past 2^64 was named only as "overflows";
// the count itself is said (computed in 128 bits).
TEST_F(IoTest, HugeDimsNameTheVoxelCount) {
  const std::string path = Write(
      "huge.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 4294967296 4294967296 4\n"
                              "encoding: raw\n"));
  EXPECT_ERROR(ReadVolume(path).status(), StatusCode::kInvalidArgument, path,
               "the voxel count 73786976294838206464 overflows 64 bits");
  const std::string beyond = Write(
      "beyond.nrrd",
      NrrdHeader("type: uchar\ndimension: 3\nsizes: 18446744073709551615 18446744073709551615 "
                 "18446744073709551615\nencoding: raw\n"));
  EXPECT_ERROR(ReadVolume(beyond).status(), StatusCode::kInvalidArgument, beyond,
               "more than 2^128");
  const std::string wrap = Write(
      "wrap.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 1073741824 1073741824 4\n"
                              "encoding: raw\n"));
  EXPECT_ERROR(ReadVolume(wrap).status(), StatusCode::kInvalidArgument, wrap,
               "4611686018427387904 voxels");
}

TEST_F(IoTest, WriteNrrdErrors) {
  Volume v = TestVolume();
  v.data.pop_back();
  const std::string path = Path("w.nrrd");
  EXPECT_ERROR(WriteNrrd(path, v, false), StatusCode::kInvalidArgument, path, "samples");
  // Dims whose product wraps to 0 at 2^64 with no data: refused naming the
  // count (a header without data was written).
  Volume wrap;
  wrap.nx = wrap.ny = 1 << 30;
  wrap.nz = 16;
  EXPECT_ERROR(WriteNrrd(path, wrap, false), StatusCode::kInvalidArgument, path,
               "the voxel count 18446744073709551616 overflows 64 bits");
  const std::string nodir = Path("no/such/dir/w.nrrd");
  EXPECT_ERROR(WriteNrrd(nodir, TestVolume(), false), StatusCode::kNotFound, nodir, "writing");
}

// ------------------------------------------------- transfer functions ----

TEST(TransferFunctionIo, ReadsRainbow) {
  StatusOr<TransferFunctionSpec> tf = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  EXPECT_EQ(tf->table_size, 256);
  EXPECT_EQ(tf->density, 1.0);
  ASSERT_EQ(tf->points.size(), 6u);
  EXPECT_EQ(tf->points[0].x, 0.0);
  EXPECT_EQ(tf->points[1].x, 0.15);
  EXPECT_EQ(tf->points[1].rgba, (std::array<double, 4>{0.1, 0.1, 0.6, 0.0}));
  EXPECT_EQ(tf->points[4].rgba, (std::array<double, 4>{1.0, 0.8, 0.1, 0.25}));
  EXPECT_EQ(tf->points[5].x, 1.0);
  EXPECT_EQ(tf->points[5].rgba[3], 0.6);
}

TEST(TransferFunctionIo, DefaultsAndSorting) {
  StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(
      R"({"points": [{"x": 1, "rgba": [1, 1, 1, 1]}, {"x": 0, "rgba": [0, 0, 0, 0]},
                     {"x": 0.5, "rgba": [0.2, 0, 0, 0]}, {"x": 0.5, "rgba": [0.8, 0, 0, 0]}]})",
      "t.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  EXPECT_EQ(tf->table_size, 256);
  EXPECT_EQ(tf->density, 1.0);
  ASSERT_EQ(tf->points.size(), 4u);
  EXPECT_EQ(tf->points[0].x, 0.0);
  EXPECT_EQ(tf->points[1].rgba[0], 0.2);  // stable among equal x
  EXPECT_EQ(tf->points[2].rgba[0], 0.8);
  EXPECT_EQ(tf->points[3].x, 1.0);

  tf = ParseTransferFunctionJson(
      R"({"table_size": 1024, "density": 2.5, "points": [{"x": 0.5, "rgba": [0, 0, 0, 0]}]})",
      "t.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  EXPECT_EQ(tf->table_size, 1024);
  EXPECT_EQ(tf->density, 2.5);
}

void ExpectPoint(const TfControlPoint& p, double x, std::array<double, 4> rgba) {
  EXPECT_NEAR(p.x, x, 1e-12);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(p.rgba[c], rgba[c], 1e-12) << "component " << c;
}

TEST(TransferFunctionIo, ParaViewPresetWithPoints) {
  // Colour knots at data values 0 and 100, opacity knots at 0, 25 and 100:
  // control points at the union {0, 0.25, 1}.
  StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(R"([
    {"ColorSpace": "RGB", "Name": "test",
     "RGBPoints": [100, 1, 0.5, 0,  0, 0, 0.5, 1],
     "Points": [0, 0, 0.5, 0,  25, 0.2, 0.5, 0,  100, 1, 0.5, 0]},
    {"Name": "ignored", "RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1]}
  ])", "preset.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->points.size(), 3u);
  ExpectPoint(tf->points[0], 0.0, {0.0, 0.5, 1.0, 0.0});
  ExpectPoint(tf->points[1], 0.25, {0.25, 0.5, 0.75, 0.2});
  ExpectPoint(tf->points[2], 1.0, {1.0, 0.5, 0.0, 1.0});

  // The opacity span wider than the colour span: colour is held at its ends.
  tf = ParseTransferFunctionJson(R"({"RGBPoints": [-10, 0, 0, 1,  10, 1, 0, 0],
                                     "Points": [-30, 0, 0.5, 0,  30, 1, 0.5, 0]})",
                                 "wide.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->points.size(), 4u);
  ExpectPoint(tf->points[0], 0.0, {0, 0, 1, 0});
  ExpectPoint(tf->points[1], 1.0 / 3.0, {0, 0, 1, 1.0 / 3.0});
  ExpectPoint(tf->points[2], 2.0 / 3.0, {1, 0, 0, 2.0 / 3.0});
  ExpectPoint(tf->points[3], 1.0, {1, 0, 0, 1});
}

TEST(TransferFunctionIo, ParaViewPresetWithoutPointsRamps) {
  StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(
      R"([{"Name": "rgb", "RGBPoints": [2, 1, 0, 0,  3, 0, 1, 0,  6, 0, 0, 1]}])", "ramp.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->points.size(), 3u);
  ExpectPoint(tf->points[0], 0.0, {1, 0, 0, 0});
  ExpectPoint(tf->points[1], 0.25, {0, 1, 0, 0.25});
  ExpectPoint(tf->points[2], 1.0, {0, 0, 1, 1});
}

TEST(TransferFunctionIo, ValidationErrors) {
  struct Case {
    const char* json;
    const char* keyword;
  };
  const std::vector<Case> cases = {
      {R"({"points": [{"x": 0, "rgba": [0, 0, 0, 0]}, {"x": 0.5, "rgba": [0, 0, 0, 0]},
                      {"x": 1, "rgba": [0, 0, 0, 1.5]}]})",
       "tf.json: points[2].rgba[3] = 1.5 out of range: every component must be in [0, 1]"},
      {R"({"points": []})", "points empty"},
      {R"({"density": 1})", "'points' missing"},
      {R"({"points": {}})", "points is object"},
      {R"({"points": [{"x": 1.5, "rgba": [0, 0, 0, 0]}]})", "points[0].x = 1.5 out of range"},
      {R"({"points": [{"x": -0.1, "rgba": [0, 0, 0, 0]}]})", "points[0].x = -0.1"},
      {R"({"points": [{"x": "0", "rgba": [0, 0, 0, 0]}]})", "points[0].x is string"},
      {R"({"points": [{"rgba": [0, 0, 0, 0]}]})", "points[0].x missing"},
      {R"({"points": [{"x": 0}]})", "points[0].rgba missing"},
      {R"({"points": [{"x": 0, "rgba": [0, 0, 0]}]})", "points[0].rgba is an array of 3"},
      {R"({"points": [{"x": 0, "rgba": [0, -1, 0, 0]}]})", "points[0].rgba[1] = -1 out of range"},
      {R"({"points": [{"x": 0, "rgba": [0, 0, null, 0]}]})", "points[0].rgba[2] is null"},
      {R"({"points": [{"x": 0, "rgb": [0, 0, 0]}]})", "unknown key 'rgb'"},
      {R"({"points": [3]})", "points[0] is number"},
      {R"({"table_size": 1, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "table_size = 1"},
      {R"({"table_size": 65537, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "table_size"},
      {R"({"table_size": 2.5, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "integer"},
      {R"({"table_size": "256", "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "table_size is"},
      {R"({"density": 0, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "density = 0"},
      {R"({"density": -2, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "must be > 0"},
      {R"({"tabel_size": 256, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "'tabel_size'"},
      {R"({"points": [{"x": 0, "rgba": [0, 0, 0, 0]}])", "malformed json"},
      {R"(42)", "top level is number"},
      {R"([])", "empty array"},
      {R"([{"Name": "x"}])", "RGBPoints"},
      {R"([{"RGBPoints": [0, 0, 0, 0, 1, 1, 1]}])", "[0].RGBPoints has 7 numbers"},
      {R"([{"RGBPoints": [0, 0, 0, 0, 1, 1, 2, 1]}])", "[0].RGBPoints[6] = 2 out of range"},
      {R"([{"RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1], "Points": [0, 1.5, 0.5, 0]}])",
       "[0].Points[1] = 1.5 out of range: every opacity"},
      {R"({"RGBPoints": [5, 0, 0, 0, 5, 1, 1, 1]})", "span"},
      {R"({"RGBPoints": "red"})", "RGBPoints is string"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.json);
    StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(c.json, "tf.json");
    ASSERT_FALSE(tf.ok());
    EXPECT_EQ(tf.status().code(), StatusCode::kInvalidArgument);
    EXPECT_CONTAINS(tf.status().message(), "tf.json: ");
    EXPECT_CONTAINS(tf.status().message(), c.keyword);
  }
}

TEST_F(IoTest, TransferFunctionFileErrors) {
  const std::string missing = Path("missing_tf.json");
  EXPECT_ERROR(ReadTransferFunction(missing).status(), StatusCode::kNotFound, missing,
               "no such file");
  const std::string bad = Write("bad_tf.json", "{\"points\": [");
  EXPECT_ERROR(ReadTransferFunction(bad).status(), StatusCode::kInvalidArgument, bad,
               "malformed json");
}

// ----------------------------------------------------------------- PNG ----

Image TestImage(int w, int h) {
  Image image;
  image.width = w;
  image.height = h;
  std::mt19937 rng(3);
  for (int i = 0; i < w * h * 4; ++i) image.rgba.push_back(static_cast<uint8_t>(rng()));
  return image;
}

TEST_F(IoTest, PngRoundTrip) {
  const Image image = TestImage(7, 5);
  StatusOr<std::vector<uint8_t>> bytes = EncodePng(image);
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  ASSERT_GT(bytes->size(), 8u);
  EXPECT_EQ(std::memcmp(bytes->data(), "\x89PNG\r\n\x1a\n", 8), 0);
  const std::string from_memory =
      Write("mem.png", std::string(bytes->begin(), bytes->end()));
  StatusOr<Image> a = ReadPng(from_memory);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->width, 7);
  EXPECT_EQ(a->height, 5);
  EXPECT_EQ(a->rgba, image.rgba);

  const std::string path = Path("w.png");
  ASSERT_TRUE(WritePng(path, image).ok());
  StatusOr<Image> b = ReadPng(path);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->rgba, image.rgba);
}

// A PNG built by hand: chunks with zlib's crc32, IDAT through compress2.
std::string Chunk(const char* type, const std::string& data) {
  std::string out;
  const uint32_t len = static_cast<uint32_t>(data.size());
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((len >> s) & 0xff));
  const std::string body = std::string(type, 4) + data;
  out += body;
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size())));
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((crc >> s) & 0xff));
  return out;
}

std::string HandPng(int w, int h, int depth, int colour_type, const std::string& rows,
                    const std::string& extra_chunks) {
  std::string ihdr;
  for (uint32_t v : {static_cast<uint32_t>(w), static_cast<uint32_t>(h)}) {
    for (int s = 24; s >= 0; s -= 8) ihdr.push_back(static_cast<char>((v >> s) & 0xff));
  }
  ihdr += {static_cast<char>(depth), static_cast<char>(colour_type), 0, 0, 0};
  std::string z(compressBound(rows.size()), '\0');
  uLongf zlen = z.size();
  compress2(reinterpret_cast<Bytef*>(z.data()), &zlen, reinterpret_cast<const Bytef*>(rows.data()),
            rows.size(), 6);
  z.resize(zlen);
  return std::string("\x89PNG\r\n\x1a\n", 8) + Chunk("IHDR", ihdr) + extra_chunks +
         Chunk("IDAT", z) + Chunk("IEND", "");
}

TEST_F(IoTest, PngConvertsGreyAndPalette) {
  // 2x1 16-bit grey: 0x1234 and 0xff00 (filter byte 0 per row).
  const std::string grey = Write(
      "grey16.png", HandPng(2, 1, 16, 0, std::string("\0\x12\x34\xff\x00", 5), ""));
  StatusOr<Image> g = ReadPng(grey);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->rgba, (std::vector<uint8_t>{0x12, 0x12, 0x12, 255, 0xff, 0xff, 0xff, 255}));

  // 2x1 palette with transparency on entry 1.
  const std::string palette = Write(
      "pal.png", HandPng(2, 1, 8, 3, std::string("\0\x01\x00", 3),
                         Chunk("PLTE", std::string("\x0a\x14\x1e\x28\x32\x3c", 6)) +
                             Chunk("tRNS", std::string("\xff\x80", 2))));
  StatusOr<Image> p = ReadPng(palette);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->rgba, (std::vector<uint8_t>{40, 50, 60, 128, 10, 20, 30, 255}));
}

TEST_F(IoTest, PngErrors) {
  const std::string missing = Path("missing.png");
  EXPECT_ERROR(ReadPng(missing).status(), StatusCode::kNotFound, missing, "no such file");
  const std::string text = Write("text.png", "hello, not a png at all");
  EXPECT_ERROR(ReadPng(text).status(), StatusCode::kInvalidArgument, text, "not a png");
  StatusOr<std::vector<uint8_t>> bytes = EncodePng(TestImage(16, 16));
  ASSERT_TRUE(bytes.ok());
  const std::string cut = Write("cut.png", std::string(bytes->begin(), bytes->begin() + 60));
  EXPECT_ERROR(ReadPng(cut).status(), StatusCode::kInvalidArgument, cut, "corrupt");
  std::string flipped(bytes->begin(), bytes->end());
  flipped[20] ^= 0x55;  // inside IHDR: the CRC no longer matches
  const std::string bad = Write("crc.png", flipped);
  EXPECT_ERROR(ReadPng(bad).status(), StatusCode::kInvalidArgument, bad, "corrupt");

  Image wrong = TestImage(4, 4);
  wrong.rgba.pop_back();
  EXPECT_FALSE(EncodePng(wrong).ok());
  const std::string nodir = Path("no/such/dir/out.png");
  EXPECT_ERROR(WritePng(nodir, TestImage(2, 2)), StatusCode::kNotFound, nodir, "writing");
}

// Every reader's message quotes file bytes escaped: ESC, CR, VT, DEL and TAB
// spliced in at each offset of every seed file's first 256 bytes (TF JSON:
// the same as \u escapes, first 1000 bytes) never reach the message raw
// (they would drive the terminal that prints it).
bool HasControlBytes(const std::string& m) {
  for (unsigned char c : m) {
    if (c < 0x20 || c == 0x7f) return true;
  }
  return false;
}

TEST_F(IoTest, ControlBytesInFilesEscapedInMessages) {
  const std::string splice = "\x1b[31m\r\x0b\x7f\t";
  // In JSON the same bytes as escapes, which decode inside strings (keys,
  // names, colour spaces).
  const std::string json_splice = R"(\u001b[31m\r\u000b\u007f)";
  int refusals = 0;
  for (const char* format : {"nrrd", "vtk_legacy", "vti", "metaimage", "tf"}) {
    const fs::path seeds = fs::path(VOPT_FUZZ_CORPUS_DIR) / format;
    ASSERT_TRUE(fs::is_directory(seeds)) << seeds;
    for (const auto& entry : fs::directory_iterator(seeds)) {
      std::ifstream in(entry.path(), std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      const std::string name = entry.path().filename().string();
      const bool tf = std::string(format) == "tf";
      const size_t end = std::min<size_t>(bytes.size(), tf ? 1000 : 256);
      for (size_t at = 0; at <= end; ++at) {
        const std::string mutated = bytes.substr(0, at) + (tf ? json_splice : splice) + bytes.substr(at);
        const Status s = tf ? LoadTransferFunctionJson(mutated, name).status() : ReadVolume(Write(name, mutated)).status();
        if (s.ok()) continue;
        ++refusals;
        ASSERT_FALSE(HasControlBytes(s.message())) << format << "/" << name << " at " << at << ": " << s.message();
      }
    }
  }
  EXPECT_GT(refusals, 1000);
  // Names the caller gives (a preset, an array) are quoted the same way.
  const std::string tf = Write("tf.json", R"([{"Name": "a", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}])");
  auto preset = LoadTransferFunction(tf, "b\x1b]0;x\a");
  ASSERT_FALSE(preset.ok());
  EXPECT_FALSE(HasControlBytes(preset.status().message())) << preset.status().message();
  EXPECT_NE(preset.status().message().find("\\x1b"), std::string::npos) << preset.status().message();
}

}  // namespace
}  // namespace vopt::engine
