// Volume files read and written: the shipped volumes against their raw
// bytes, NRRD (raw and gzip, space directions, byte orders and types), VTK
// legacy (binary and ASCII), raw with a spec, and the data types.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "io_test_util.h"
#include "test_util.h"
#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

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
    const std::string file = ReadFileBytes(path);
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

TEST_F(IoTest, NrrdRoundTripRawAndGzip) {
  const Volume v = TestVolume();
  for (bool gzip : {false, true}) {
    SCOPED_TRACE(gzip ? "gzip" : "raw");
    const std::string path = Path(gzip ? "v.nrrd.gz" : "v.nrrd");
    ASSERT_TRUE(WriteNrrd(path, v, gzip).ok());
    const std::string file = ReadFileBytes(path);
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
  EXPECT_REFUSED(ReadRawVolume(small, spec).status(), StatusCode::kDataLoss, small, "truncated");
  const std::string large = Write("large.raw", Bytes(values, false) + "xx");
  EXPECT_REFUSED(ReadRawVolume(large, spec).status(), StatusCode::kInvalidArgument, large,
               "mismatch");
  RawVolumeSpec bad = spec;
  bad.nz = 1;
  EXPECT_REFUSED(ReadRawVolume(small, bad).status(), StatusCode::kInvalidArgument, small, ">= 2");
  bad = spec;
  bad.sy = 0.0f;
  EXPECT_REFUSED(ReadRawVolume(small, bad).status(), StatusCode::kInvalidArgument, small, "spacing");
  EXPECT_REFUSED(ReadRawVolume(Path("none.raw"), spec).status(), StatusCode::kNotFound, "none.raw",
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

}  // namespace
}  // namespace vopt::engine
