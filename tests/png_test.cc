// PNG: round trip, grey and palette images converted, errors.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "io_test_util.h"
#include "test_util.h"
#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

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
  EXPECT_REFUSED(ReadPng(missing).status(), StatusCode::kNotFound, missing, "no such file");
  const std::string text = Write("text.png", "hello, not a png at all");
  EXPECT_REFUSED(ReadPng(text).status(), StatusCode::kInvalidArgument, text, "not a png");
  StatusOr<std::vector<uint8_t>> bytes = EncodePng(TestImage(16, 16));
  ASSERT_TRUE(bytes.ok());
  const std::string cut = Write("cut.png", std::string(bytes->begin(), bytes->begin() + 60));
  EXPECT_REFUSED(ReadPng(cut).status(), StatusCode::kInvalidArgument, cut, "corrupt");
  std::string flipped(bytes->begin(), bytes->end());
  flipped[20] ^= 0x55;  // inside IHDR: the CRC no longer matches
  const std::string bad = Write("crc.png", flipped);
  EXPECT_REFUSED(ReadPng(bad).status(), StatusCode::kInvalidArgument, bad, "corrupt");

  Image wrong = TestImage(4, 4);
  wrong.rgba.pop_back();
  EXPECT_FALSE(EncodePng(wrong).ok());
  const std::string nodir = Path("no/such/dir/out.png");
  EXPECT_REFUSED(WritePng(nodir, TestImage(2, 2)), StatusCode::kNotFound, nodir, "writing");
}

}  // namespace
}  // namespace vopt::engine
