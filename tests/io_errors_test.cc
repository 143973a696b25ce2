// Volume files refused: every malformed header, size and value gets a clear
// error naming the file and what was wrong, and no reader quotes control
// bytes raw into a message.
#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "io_test_util.h"
#include "test_util.h"
#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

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
    EXPECT_REFUSED(ReadVolume(path).status(), c.code, path, c.keyword);
  }
  const std::string missing = Path("missing.nrrd");
  EXPECT_REFUSED(ReadVolume(missing).status(), StatusCode::kNotFound, missing, "no such file");
  EXPECT_REFUSED(ReadVolume(dir_.string()).status(), StatusCode::kInvalidArgument, dir_.string(),
               "directory");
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
  EXPECT_REFUSED(ReadVolume(nhdr).status(), StatusCode::kInvalidArgument, "d.raw",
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
  EXPECT_REFUSED(ReadVolume(raw).status(), StatusCode::kInvalidArgument, raw,
               "f64 value -1e+308 at element 3 exceeds float's range (magnitude at most 3.40282347e+38)");
  const std::string gz = Write("gz.nrrd", NrrdHeader(f64 + "endian: big\nencoding: gzip\n") +
                                              Gzip(Bytes(values, true)));
  EXPECT_REFUSED(ReadVolume(gz).status(), StatusCode::kInvalidArgument, gz, "f64 value -1e+308 at element 3");
  values[3] = 4;
  const std::string pos = Write("pos.nrrd", NrrdHeader(f64 + "endian: little\nencoding: raw\n") +
                                                Bytes(values, false));
  EXPECT_REFUSED(ReadVolume(pos).status(), StatusCode::kInvalidArgument, pos, "f64 value 1e+308 at element 5");
  RawVolumeSpec spec;
  spec.nx = spec.ny = spec.nz = 2;
  spec.dtype = DataType::kF64;
  const std::string headerless = Write("v.raw", Bytes(values, false));
  EXPECT_REFUSED(ReadRawVolume(headerless, spec).status(), StatusCode::kInvalidArgument, headerless,
               "f64 value 1e+308 at element 5");
  // Text: the value as written (a float cast of it would be undefined).
  const std::string ascii = "type: float\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n";
  const std::string big = Write("big.nrrd", NrrdHeader(ascii) + "1 2 3 4 5 1e308 7 8\n");
  EXPECT_REFUSED(ReadVolume(big).status(), StatusCode::kInvalidArgument, big,
               "ascii value 5 '1e308' exceeds float's range");
  const std::string huge = Write("huge.nrrd", NrrdHeader(ascii) + "1 2 -1e999 4 5 6 7 8\n");
  EXPECT_REFUSED(ReadVolume(huge).status(), StatusCode::kInvalidArgument, huge,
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
  EXPECT_REFUSED(ReadVolume(path).status(), StatusCode::kInvalidArgument, path,
               "the voxel count 73786976294838206464 overflows 64 bits");
  const std::string beyond = Write(
      "beyond.nrrd",
      NrrdHeader("type: uchar\ndimension: 3\nsizes: 18446744073709551615 18446744073709551615 "
                 "18446744073709551615\nencoding: raw\n"));
  EXPECT_REFUSED(ReadVolume(beyond).status(), StatusCode::kInvalidArgument, beyond,
               "more than 2^128");
  const std::string wrap = Write(
      "wrap.nrrd", NrrdHeader("type: uchar\ndimension: 3\nsizes: 1073741824 1073741824 4\n"
                              "encoding: raw\n"));
  EXPECT_REFUSED(ReadVolume(wrap).status(), StatusCode::kInvalidArgument, wrap,
               "4611686018427387904 voxels");
}

TEST_F(IoTest, WriteNrrdErrors) {
  Volume v = TestVolume();
  v.data.pop_back();
  const std::string path = Path("w.nrrd");
  EXPECT_REFUSED(WriteNrrd(path, v, false), StatusCode::kInvalidArgument, path, "samples");
  // Dims whose product wraps to 0 at 2^64 with no data: refused naming the
  // count (a header without data was written).
  Volume wrap;
  wrap.nx = wrap.ny = 1 << 30;
  wrap.nz = 16;
  EXPECT_REFUSED(WriteNrrd(path, wrap, false), StatusCode::kInvalidArgument, path,
               "the voxel count 18446744073709551616 overflows 64 bits");
  const std::string nodir = Path("no/such/dir/w.nrrd");
  EXPECT_REFUSED(WriteNrrd(nodir, TestVolume(), false), StatusCode::kNotFound, nodir, "writing");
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
