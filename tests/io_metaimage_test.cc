// MetaImage (.mha, .mhd + data file) from vtkMetaImageWriter, raw and zlib.
#include <gtest/gtest.h>

#include <string>

#include "io_formats_util.h"

namespace vopt::engine {
namespace {

using vopt::testing::FormatsFile;
using vopt::testing::FormatsTest;

TEST(MetaImageFormats, CommittedFilesMatchTheReference) {
  for (const char* name : {"raw.mha", "zlib.mha", "raw.mhd", "zlib.mhd"}) {
    vopt::testing::ExpectMatchesReference(FormatsFile(name), FormatsFile("ref.nrrd"));
  }
}

TEST_F(FormatsTest, MetaImageHandWritten) {
  // Big-endian shorts after 3 bytes in a detached file; HeaderSize -1 in another.
  Write("be.raw", std::string("xyz\x00\x01\x01\x00\xff\xff\x00\x02\x00\x03\x00\x04\x00\x05\x00\x06", 19));
  const std::string mhd = Write("be.mhd",
                                "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\n"
                                "ElementSize = 1 2 3\nPosition = 4 5 6\n"
                                "ElementByteOrderMSB = True\nElementType = MET_SHORT\n"
                                "HeaderSize = 3\nElementDataFile = be.raw\n");
  StatusOr<Volume> v = ReadVolume(mhd);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->data, (std::vector<float>{1, 256, -1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(v->sy, 2.0f);
  EXPECT_EQ(v->oz, 6.0);
  const std::string tail = Write("tail.mha",
                                 "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
                                 "HeaderSize = -1\nElementDataFile = LOCAL\n"
                                 "junk\x01\x02\x03\x04\x05\x06\x07\x08");
  StatusOr<Volume> t = ReadVolume(tail);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->data, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8}));
}

TEST_F(FormatsTest, MetaImageRefusals) {
  struct Case {
    std::string path;
    StatusCode code;
    std::string keyword;
  };
  const std::vector<Case> cases = {
      {Edited("raw.mha", "ElementType = MET_FLOAT", "ElementType = MET_LONG_LONG"),
       StatusCode::kInvalidArgument, "ElementType \"MET_LONG_LONG\" not supported (MET_UCHAR"},
      {Edited("raw.mha", "NDims = 3", "ElementNumberOfChannels = 3\nNDims = 3"),
       StatusCode::kInvalidArgument, "ElementNumberOfChannels \"3\" not supported"},
      {Edited("raw.mha", "NDims = 3", "NDims = 2"), StatusCode::kInvalidArgument,
       "NDims \"2\" not supported"},
      {Edited("raw.mhd", "ElementDataFile = raw.raw", "ElementDataFile = gone.raw"),
       StatusCode::kNotFound, "ElementDataFile"},
      {Edited("raw.mhd", "ElementDataFile = raw.raw", "ElementDataFile = gone.raw"),
       StatusCode::kNotFound, "gone.raw"},
      {Edited("zlib.mha", "CompressedData = True", "CompressedData = True\nHeaderSize = -1"),
       StatusCode::kInvalidArgument, "HeaderSize -1 with CompressedData"},
      {Write("cut.mha", vopt::testing::ReadFileBytes(FormatsFile("zlib.mha")).substr(0, 500)),
       StatusCode::kDataLoss, "zlib data truncated"},
      {Edited("raw.mha", "DimSize = 8 6 5", "DimSize = 8 6 50"), StatusCode::kDataLoss,
       "truncated"},
      // A zlib stream holding more than DimSize declares (it was read silently).
      {Edited("zlib.mha", "DimSize = 8 6 5", "DimSize = 8 6 4"), StatusCode::kInvalidArgument,
       "zlib data longer than declared: expected 768 bytes of f32 data but the stream holds 960 bytes"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.path);
    EXPECT_REFUSED(ReadVolume(c.path).status(), c.code, c.path, c.keyword);
  }
}

}  // namespace
}  // namespace vopt::engine
