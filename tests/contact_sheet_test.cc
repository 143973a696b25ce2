// The contact sheet (plot.h): tiles copied pixel for pixel where
// SheetTileOrigin says, in a grid as square as can be, each with a caption
// drawn under it and the title over them; and PNG bytes decoded in memory.
#include <gtest/gtest.h>

#include "vopt/engine/io.h"
#include "vopt/plot/plot.h"

namespace vopt::plot {
namespace {

// A w x h image of one colour but for a marked top-left pixel.
engine::Image Solid(int w, int h, uint8_t r, uint8_t g, uint8_t b) {
  engine::Image im;
  im.width = w;
  im.height = h;
  im.rgba.resize(static_cast<size_t>(w) * h * 4);
  for (size_t i = 0; i < im.rgba.size(); i += 4) {
    im.rgba[i] = r;
    im.rgba[i + 1] = g;
    im.rgba[i + 2] = b;
    im.rgba[i + 3] = 255;
  }
  im.rgba[0] = 1;  // the marked corner
  return im;
}

const uint8_t* At(const engine::Image& im, int x, int y) { return &im.rgba[(static_cast<size_t>(y) * im.width + x) * 4]; }

// Whether any pixel of the rectangle is darker than the white background.
bool Inked(const engine::Image& im, int x0, int y0, int w, int h) {
  for (int y = y0; y < y0 + h; ++y) {
    for (int x = x0; x < x0 + w; ++x) {
      if (At(im, x, y)[0] < 200) return true;
    }
  }
  return false;
}

TEST(ContactSheet, TilesLandWhereTheOriginSaysWithCaptionsAndTitle) {
  std::vector<SheetTile> tiles;
  const uint8_t colours[4][3] = {{200, 0, 0}, {0, 200, 0}, {0, 0, 200}, {200, 200, 0}};
  for (int i = 0; i < 4; ++i) tiles.push_back({Solid(80, 60, colours[i][0], colours[i][1], colours[i][2]), "view"});
  SheetStyle style;
  style.title = "four views";
  const engine::Image sheet = DrawContactSheet(tiles, style);
  // Two columns of two: 10 + 2 * (80 + 10) across, 10 + 28 + 2 * (60 + 22 + 10) down.
  EXPECT_EQ(sheet.width, 190);
  EXPECT_EQ(sheet.height, 222);
  for (size_t i = 0; i < tiles.size(); ++i) {
    const auto [x, y] = SheetTileOrigin(tiles, i, style);
    EXPECT_EQ(x, 10 + static_cast<int>(i % 2) * 90) << i;
    EXPECT_EQ(y, 38 + static_cast<int>(i / 2) * 92) << i;
    EXPECT_EQ(At(sheet, x, y)[0], 1) << "the marked corner of tile " << i;
    for (int c = 0; c < 3; ++c) EXPECT_EQ(At(sheet, x + 40, y + 30)[c], colours[i][c]) << i;
    EXPECT_TRUE(Inked(sheet, x, y + 60, 80, 22)) << "no caption under tile " << i;
  }
  EXPECT_TRUE(Inked(sheet, 10, 10, 170, 20)) << "no title";
  // Without a title the grid starts at the margin; three tiles: two columns.
  tiles.pop_back();
  const engine::Image plain = DrawContactSheet(tiles);
  EXPECT_EQ(plain.height, 10 + 2 * 92);
  EXPECT_EQ(SheetTileOrigin(tiles, 2).second, 10 + 92);
  EXPECT_FALSE(Inked(plain, 10, 0, 170, 10)) << "a title band without a title";
}

TEST(ContactSheet, ColourBarBandUnderTheGrid) {
  std::vector<SheetTile> tiles;
  for (int i = 0; i < 2; ++i) tiles.push_back({Solid(80, 60, 0, 0, 0), "view"});
  SheetStyle style;
  const int bare = DrawContactSheet(tiles, style).height;
  style.bar.table = {{0.0f, 0.2f, 1.0f, 0.0f}, {1.0f, 0.6f, 0.0f, 1.0f}};
  style.bar.range = std::make_pair(-1.0, 1.0);
  const engine::Image sheet = DrawContactSheet(tiles, style);
  EXPECT_EQ(sheet.height, bare + kSheetBarBand);
  EXPECT_EQ(SheetTileOrigin(tiles, 1, style), SheetTileOrigin(tiles, 1));  // the grid stays where it was
  // The band's bar runs from the TF's low-end colour to its high-end one.
  int lo_x = -1, hi_x = -1;
  for (int y = bare; y < sheet.height && lo_x < 0; ++y) {
    for (int x = 0; x < sheet.width; ++x) {
      const uint8_t* p = At(sheet, x, y);
      if (p[0] == 0 && p[1] == 51 && p[2] == 255) {
        lo_x = x;
        for (int e = x; e < sheet.width; ++e) {
          const uint8_t* q = At(sheet, e, y);
          if (q[0] == 255 && q[1] == 153 && q[2] == 0) hi_x = e;
        }
        break;
      }
    }
  }
  EXPECT_GE(lo_x, 0) << "no low-end colour in the band";
  EXPECT_GT(hi_x, lo_x + 50) << "no high-end colour right of it";
  EXPECT_TRUE(Inked(sheet, 10, sheet.height - 20, sheet.width - 20, 18)) << "no tick labels";
}

TEST(ContactSheet, PngBytesDecodeInMemory) {
  const engine::Image im = Solid(7, 5, 10, 20, 30);
  auto bytes = engine::EncodePng(im);
  ASSERT_TRUE(bytes.ok());
  auto back = engine::DecodePng(*bytes, "the test's png");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->width, 7);
  EXPECT_EQ(back->height, 5);
  EXPECT_EQ(back->rgba, im.rgba);
  std::vector<uint8_t> cut(bytes->begin(), bytes->begin() + 20);
  auto bad = engine::DecodePng(cut, "a cut png");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("a cut png: corrupt png"), std::string::npos) << bad.status().message();
  EXPECT_NE(engine::DecodePng({1, 2, 3}, "three bytes").status().message().find("three bytes: not a png"),
            std::string::npos);
}

}  // namespace
}  // namespace vopt::plot
