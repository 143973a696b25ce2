// NRRD beyond attached raw/gzip: detached headers (one file, LIST, printf
// form), line skip and byte skip (-1 included), bzip2, kinds, origin.
#include <gtest/gtest.h>
#include <zlib.h>

#include <string>

#include "io_formats_util.h"

namespace vopt::engine {
namespace {

using vopt::testing::FormatsFile;
using vopt::testing::FormatsTest;

const std::string kRef = FormatsFile("ref.nrrd");

TEST(NrrdFormats, ReferenceHasTheGeneratorsVolume) {
  StatusOr<Volume> v = ReadVolume(kRef);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->nx, 8);
  EXPECT_EQ(v->ny, 6);
  EXPECT_EQ(v->nz, 5);
  EXPECT_EQ(v->sx, 0.5f);
  EXPECT_EQ(v->sy, 1.25f);
  EXPECT_EQ(v->sz, 2.0f);
  EXPECT_EQ(v->ox, 1.5);
  EXPECT_EQ(v->oy, -2.0);
  EXPECT_EQ(v->oz, 0.25);
  ASSERT_EQ(v->data.size(), 240u);
  for (size_t i : {0, 1, 77, 239}) {
    EXPECT_EQ(v->data[i], static_cast<float>(i) * 0.375f - 7.0f) << i;
  }
}

TEST(NrrdFormats, DetachedSingleFileWithLineAndByteSkip) {
  vopt::testing::ExpectMatchesReference(FormatsFile("single.nhdr"), kRef);
}

TEST(NrrdFormats, DetachedListOfGzipSlicesWithByteSkip) {
  vopt::testing::ExpectMatchesReference(FormatsFile("list.nhdr"), kRef);
}

TEST(NrrdFormats, DetachedPrintfFormWithByteSkipMinusOne) {
  vopt::testing::ExpectMatchesReference(FormatsFile("printf.nhdr"), kRef);
}

TEST(NrrdFormats, Bzip2) { vopt::testing::ExpectMatchesReference(FormatsFile("bzip2.nrrd"), kRef); }

TEST_F(FormatsTest, NrrdAttachedSkipsAsciiAndNewTypes) {
  // line skip and byte skip after an attached header.
  const std::string path = Write("skip.nrrd",
                                 "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n"
                                 "encoding: raw\nline skip: 1\nbyte skip: 2\n\n"
                                 "a line to skip\nxx\x01\x02\x03\x04\x05\x06\x07\x08");
  StatusOr<Volume> v = ReadVolume(path);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->data, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8}));
  // signed char and uint.
  StatusOr<Volume> c = ReadVolume(Write("i8.nrrd",
                                        "NRRD0004\ntype: signed char\ndimension: 3\nsizes: 2 2 2\n"
                                        "encoding: raw\n\n" +
                                            std::string("\xff\x80\x7f\x00\x01\x02\x03\x04", 8)));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->data, (std::vector<float>{-1, -128, 127, 0, 1, 2, 3, 4}));
  std::string u32 = "NRRD0004\ntype: uint\ndimension: 3\nsizes: 2 2 2\nendian: big\nencoding: raw\n\n";
  for (uint32_t x : {4000000000u, 1u, 2u, 3u, 4u, 5u, 6u, 7u}) {
    for (int s = 24; s >= 0; s -= 8) u32.push_back(static_cast<char>((x >> s) & 0xff));
  }
  StatusOr<Volume> u = ReadVolume(Write("u32.nrrd", u32));
  ASSERT_TRUE(u.ok()) << u.status().ToString();
  EXPECT_EQ(u->data[0], 4000000000.0f);
  EXPECT_EQ(u->data[7], 7.0f);
  // A detached ascii file, passed as its header.
  Write("a.txt", "1 2 3 4\n5 6 7 8\n");
  StatusOr<Volume> a = ReadVolume(Write("a.nhdr",
                                        "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\n"
                                        "kinds: space space space\nencoding: ascii\n"
                                        "data file: ./a.txt\n"));
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->data, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST_F(FormatsTest, WriteNrrdOriginRoundTrip) {
  Volume v;
  v.nx = 3;
  v.ny = 2;
  v.nz = 2;
  v.sx = 0.5f;
  v.sy = 1.25f;
  v.sz = 2.0f;
  v.ox = 0.1;
  v.oy = -2.0;
  v.oz = 1e-17;
  for (int i = 0; i < 12; ++i) v.data.push_back(static_cast<float>(i) * 0.3f);
  const std::string path = Path("o.nrrd");
  ASSERT_TRUE(WriteNrrd(path, v, false).ok());
  const std::string text = vopt::testing::ReadFileBytes(path);
  EXPECT_CONTAINS(text, "space origin: (0.1,-2,1e-17)\n");
  EXPECT_CONTAINS(text, "space directions: (0.5,0,0) (0,1.25,0) (0,0,2)\n");
  EXPECT_EQ(text.find("spacings"), std::string::npos);
  StatusOr<Volume> r = ReadVolume(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  vopt::testing::ExpectSameVolume(v, *r);
}

TEST(NrrdFormats, ThreeAxesOfSpaceKindsAreFine) {
  // dimension 3, every size >= 2, kinds domain/space: a volume even if thin.
  vopt::testing::ExpectMatchesReference(FormatsFile("ref.nrrd"), kRef);
}

TEST_F(FormatsTest, NrrdRefusals) {
  const std::string u8_16 = std::string(3 * 16 * 16, '\x07');
  struct Case {
    const char* file;
    std::string contents;
    StatusCode code;
    std::vector<std::string> keywords;
  };
  const std::vector<Case> cases = {
      {"rgb.nrrd",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 16 16\nencoding: raw\n\n" + u8_16,
       StatusCode::kInvalidArgument, {"kinds missing", "axis 0", "RGB", "kinds: domain domain domain"}},
      {"rgbkinds.nrrd",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 16 16\nkinds: RGB-color space space\n"
       "encoding: raw\n\n" + u8_16,
       StatusCode::kInvalidArgument, {"kinds 'RGB-color space space'", "axis 0", "'RGB-color'", "'domain' or 'space'"}},
      {"vector.nrrd",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 3\nkinds: domain domain 3-vector\n"
       "encoding: raw\n\n" + std::string(48, 'a'),
       StatusCode::kInvalidArgument, {"kinds", "axis 2", "'3-vector'"}},
      {"four.nrrd",
       "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 4 4 4\nencoding: raw\n\n" +
           std::string(192, 'a'),
       StatusCode::kInvalidArgument, {"dimension 4", "axis 0", "not a space axis"}},
      {"magic9.nrrd", "NRRD0009\ntype: uchar\n\n", StatusCode::kInvalidArgument,
       {"magic 'NRRD0009'", "NRRD0001 to NRRD0005"}},
      {"skipgz.nrrd",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: gzip\nbyte skip: -1\n\n",
       StatusCode::kInvalidArgument, {"byte skip -1", "gzip", "raw"}},
      {"missing.nhdr",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
       "data file: not_there.raw\n",
       StatusCode::kNotFound, {"data file", "not_there.raw", "no such file"}},
      {"list_short.nhdr",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\ndata file: LIST\n"
       "one.raw\n",
       StatusCode::kInvalidArgument, {"data file 'LIST'", "1 file(s)", "need 2"}},
      {"pattern.nhdr",
       "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
       "data file: s%s.raw 1 2 1\n",
       StatusCode::kInvalidArgument, {"data file 's%s.raw 1 2 1'", "%03d"}},
      {"control.nrrd", "NRRD0004\ntype: \x01\x1b[31mred\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n",
       StatusCode::kInvalidArgument, {"type '\\x01\\x1b[31mred'"}},
      {"hex.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: hex\n\n",
       StatusCode::kUnimplemented, {"encoding 'hex'", "raw, gzip, bzip2 or ascii"}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const std::string path = Write(c.file, c.contents);
    const Status s = ReadVolume(path).status();
    for (const std::string& k : c.keywords) EXPECT_REFUSED(s, c.code, path, k);
    for (char ch : s.message()) EXPECT_TRUE(static_cast<unsigned char>(ch) >= 0x20) << s.message();
  }
  // A missing file named by the printf form names that file.
  const std::string pf = Write("pf.nhdr",
                               "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
                               "data file: part%02d.raw 0 1 1\n");
  Write("part00.raw", "abcd");
  EXPECT_REFUSED(ReadVolume(pf).status(), StatusCode::kNotFound, pf, "part01.raw");
  // A NRRD has no named arrays.
  VolumeReadOptions options;
  options.array = "density";
  EXPECT_REFUSED(ReadVolume(kRef, options).status(), StatusCode::kInvalidArgument, kRef,
                 "array 'density'");
}

}  // namespace
}  // namespace vopt::engine
