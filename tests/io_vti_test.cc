// VTK XML ImageData (.vti) and legacy VTK files with several arrays, from
// VTK's own writers: the committed files, and (when VTK's Python module is there)
// files generated now by tests/data/formats/make_files.py.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "io_formats_util.h"

namespace vopt::engine {
namespace {

using vopt::testing::ExpectMatchesReference;
using vopt::testing::FormatsFile;
using vopt::testing::FormatsTest;

const char* const kVtiFiles[] = {"ascii.vti",         "binary.vti",         "appended_raw.vti",
                                 "appended_base64.vti", "zlib_binary.vti",  "zlib_appended.vti",
                                 "zlib_base64.vti",   "big_endian.vti"};
const char* const kLegacyFiles[] = {"arrays.vtk", "arrays_ascii.vtk"};

VolumeReadOptions Array(const std::string& name) {
  VolumeReadOptions o;
  o.array = name;
  return o;
}

// Every .vti / legacy file of dir against dir's reference NRRDs.
void ExpectVtkFilesMatch(const std::string& dir) {
  const std::string ref = dir + "/ref.nrrd";
  const std::string ref_label = dir + "/ref_label.nrrd";
  for (const char* name : kVtiFiles) {
    ExpectMatchesReference(dir + "/" + name, ref);                       // PointData Scalars
    ExpectMatchesReference(dir + "/" + name, ref, Array("density"));
    ExpectMatchesReference(dir + "/" + name, ref_label, Array("label"));
  }
  for (const char* name : kLegacyFiles) {
    ExpectMatchesReference(dir + "/" + name, ref);                       // the SCALARS
    ExpectMatchesReference(dir + "/" + name, ref_label, Array("label"));  // a FIELD array
  }
}

TEST(VtkFormats, CommittedFilesMatchTheReference) {
  ExpectVtkFilesMatch(std::string(VOPT_TEST_FILES_DIR) + "/formats");
}

TEST_F(FormatsTest, FilesWrittenNowByVtkMatch) {
  std::string why;
  if (!vopt::testing::VtkPythonWorks(&why)) GTEST_SKIP() << why;
  const std::string cmd = std::string(VOPT_TEST_PYTHON) + " " + FormatsFile("make_files.py") +
                          " " + dir_.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  ExpectVtkFilesMatch(dir_.string());
  for (const char* name : {"raw.mha", "zlib.mha", "raw.mhd", "zlib.mhd", "single.nhdr",
                           "list.nhdr", "printf.nhdr", "bzip2.nrrd"}) {
    ExpectMatchesReference(Path(name), Path("ref.nrrd"));
  }
}

TEST(VtkFormats, ArrayChoiceRefusals) {
  for (const char* name : {"appended_raw.vti", "arrays.vtk", "arrays_ascii.vtk"}) {
    SCOPED_TRACE(name);
    const std::string path = FormatsFile(name);
    EXPECT_REFUSED(ReadVolume(path, Array("pressure")).status(), StatusCode::kNotFound, path,
                   "array 'pressure' not found: the file has 'density', 'label', 'velocity'");
    EXPECT_REFUSED(ReadVolume(path, Array("velocity")).status(), StatusCode::kInvalidArgument,
                   path, "array 'velocity' has 3 components: only scalar arrays");
  }
}

TEST_F(FormatsTest, VtiRefusals) {
  struct Case {
    std::string path;
    StatusCode code;
    std::string keyword;
  };
  // ascii.vti with its WholeExtent and Piece Extent replaced.
  const auto WithExtent = [&](const std::string& name, const std::string& extent) {
    std::string b = vopt::testing::ReadFileBytes(FormatsFile("ascii.vti"));
    for (size_t at; (at = b.find("\"0 7 0 5 0 4\"")) != std::string::npos;) {
      b.replace(at, 13, "\"" + extent + "\"");
    }
    return Write(name, b);
  };
  const std::string raw = vopt::testing::ReadFileBytes(FormatsFile("zlib_appended.vti"));
  const size_t data = raw.find("_", raw.find("<AppendedData"));
  ASSERT_NE(data, std::string::npos);
  const std::vector<Case> cases = {
      {Edited("appended_raw.vti", "header_type=\"UInt32\"", "header_type=\"UInt17\""),
       StatusCode::kInvalidArgument,
       "VTKFile header_type \"UInt17\" not supported (UInt32, UInt64)"},
      {Edited("appended_raw.vti", "type=\"Float32\" Name=\"density\"",
              "type=\"Float16\" Name=\"density\""),
       StatusCode::kInvalidArgument,
       "DataArray 'density' type \"Float16\" not supported (Int8, UInt8, Int16, UInt16, Int32, "
       "UInt32, Float32, Float64)"},
      {Edited("appended_raw.vti", "header_type=\"UInt32\"",
              "header_type=\"UInt32\" compressor=\"vtkLZ4DataCompressor\""),
       StatusCode::kInvalidArgument, "compressor \"vtkLZ4DataCompressor\""},
      {Edited("appended_raw.vti", "type=\"ImageData\"", "type=\"PolyData\""),
       StatusCode::kInvalidArgument, "VTKFile type \"PolyData\" not supported (ImageData)"},
      {Edited("ascii.vti", "</Piece>", "</Piece><Piece Extent=\"0 7 0 5 0 4\">"),
       StatusCode::kUnimplemented, "several Pieces"},
      {Edited("ascii.vti", "Scalars=\"density\"", "Scalars=\"rho\""),
       StatusCode::kInvalidArgument, "PointData Scalars \"rho\" names no DataArray"},
      // The first array's blocks cut off.
      {Write("cut.vti", raw.substr(0, data + 60)), StatusCode::kDataLoss, "zlib block"},
      {Write("cut2.vti", raw.substr(0, data + 60)), StatusCode::kDataLoss, "truncated"},
      // A flipped bit inside a block: zlib's checksum or its decoder notices.
      {Write("flip.vti", [&] {
         std::string b = raw;
         b[data + 1 + 40] = static_cast<char>(b[data + 1 + 40] ^ 0x10);
         return b;
       }()),
       StatusCode::kDataLoss, "zlib"},
      // An extent beyond int's range (found by fuzz_vti: the double to int64
      // conversion was undefined), and one past int's range.
      {WithExtent("big.vti", "0 7 0 5 77777777777777777777777777 4"), StatusCode::kInvalidArgument,
       "WholeExtent invalid on axis z ("},
      {WithExtent("int.vti", "0 7 0 5 0 3e9"), StatusCode::kInvalidArgument, "within int's range"},
      {Edited("binary.vti", "format=\"binary\"", "format=\"hex\""),
       StatusCode::kInvalidArgument, "format \"hex\" not supported (ascii, binary, appended)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path);
    EXPECT_REFUSED(ReadVolume(c.path).status(), c.code, c.path, c.keyword);
  }
}

TEST_F(FormatsTest, LegacyVtkWithoutScalarsNamesItsArrays) {
  // Only a 3-component VECTORS array: nothing to read by default.
  const std::string path = Write("vec.vtk",
                                 "# vtk DataFile Version 3.0\nt\nASCII\n"
                                 "DATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
                                 "POINT_DATA 8\nVECTORS wind float\n"
                                 "1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3\n");
  EXPECT_REFUSED(ReadVolume(path).status(), StatusCode::kInvalidArgument, path,
                 "no one-component point array to read: the file has 'wind'");
}

}  // namespace
}  // namespace vopt::engine
