// The contact sheet (plot.h): views side by side, each captioned, under a
// title; every tile's pixels copied as they are.
#include <algorithm>
#include <cmath>

#include "figure.h"
#include "vopt/plot/plot.h"

namespace vopt::plot {
namespace {

constexpr int kPad = 10;        // pixels around and between the cells
constexpr int kCaption = 22;    // the caption's band under a tile
constexpr int kTitleBand = 28;  // the title's band over the grid

struct SheetLayout {
  int columns = 1, rows = 1, cell_w = 0, cell_h = 0, top = kPad, width = 0, height = 0;
};

SheetLayout LayOut(const std::vector<SheetTile>& tiles, const SheetStyle& style) {
  SheetLayout l;
  const int n = std::max<int>(1, static_cast<int>(tiles.size()));
  l.columns = style.columns > 0 ? style.columns : std::min(4, static_cast<int>(std::ceil(std::sqrt(n))));
  l.columns = std::clamp(l.columns, 1, n);
  l.rows = (n + l.columns - 1) / l.columns;
  for (const auto& t : tiles) {
    l.cell_w = std::max(l.cell_w, t.image.width);
    l.cell_h = std::max(l.cell_h, t.image.height);
  }
  l.cell_w = std::max(l.cell_w, 64);
  l.cell_h += kCaption;
  l.top = kPad + (style.title.empty() ? 0 : kTitleBand);
  l.width = kPad + l.columns * (l.cell_w + kPad);
  l.height = l.top + l.rows * (l.cell_h + kPad);
  if (!style.bar.table.empty()) l.height += kSheetBarBand;
  return l;
}

}  // namespace

std::pair<int, int> SheetTileOrigin(const std::vector<SheetTile>& tiles, size_t i, const SheetStyle& style) {
  const SheetLayout l = LayOut(tiles, style);
  const int col = static_cast<int>(i) % l.columns, row = static_cast<int>(i) / l.columns;
  const int x = kPad + col * (l.cell_w + kPad), y = l.top + row * (l.cell_h + kPad);
  const int w = i < tiles.size() ? tiles[i].image.width : 0;
  return {x + (l.cell_w - w) / 2, y};
}

engine::Image DrawContactSheet(const std::vector<SheetTile>& tiles, const SheetStyle& style) {
  const SheetLayout l = LayOut(tiles, style);
  detail::Figure fig(l.width, l.height, 1);
  if (!style.title.empty()) fig.Title(style.title, l.width / 2.0, kPad, l.width - 2.0 * kPad);
  fig.BeginPixels();
  for (size_t i = 0; i < tiles.size(); ++i) {
    const engine::Image& im = tiles[i].image;
    const auto [x0, y0] = SheetTileOrigin(tiles, i, style);
    for (int y = 0; y < im.height; ++y) {
      for (int x = 0; x < im.width; ++x) {
        const uint8_t* p = &im.rgba[(static_cast<size_t>(y) * im.width + x) * 4];
        fig.SetPixel(x0 + x, y0 + y, Rgb{p[0], p[1], p[2]}, p[3]);
      }
    }
  }
  fig.EndPixels();
  for (size_t i = 0; i < tiles.size(); ++i) {
    const auto [x0, y0] = SheetTileOrigin(tiles, i, style);
    const double cx = x0 + tiles[i].image.width / 2.0;
    const double w = fig.TextWidth(tiles[i].caption, detail::kLabelSize);
    const double size = w > l.cell_w ? detail::kLabelSize * l.cell_w / w : detail::kLabelSize;
    fig.Text(tiles[i].caption, cx, y0 + tiles[i].image.height + 5, size, detail::HAlign::kCentre, detail::VAlign::kTop,
             detail::kInk);
  }
  if (!style.bar.table.empty()) {  // the band under the grid: the colour bar, centred
    const int bw = std::max(16, std::min(l.width - 4 * kPad, 320));
    const Frame bar{(l.width - bw) / 2, l.height - kSheetBarBand + 16, bw, 8};
    detail::DrawTfBar(fig, style.bar, bar, 10.0, 9.0, detail::kInk);
  }
  return fig.ToImage();
}

}  // namespace vopt::plot
