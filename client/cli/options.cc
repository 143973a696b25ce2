#include "options.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace vopt::cli {
namespace {

// 3x5 glyphs, rows top to bottom, '#' set.
const char* Glyph(char c) {
  switch (c) {
    case '0': return "####.##.##.####";
    case '1': return ".#.##..#..#.###";
    case '2': return "###..#####..###";
    case '3': return "###..####..####";
    case '4': return "#.##.####..#..#";
    case '5': return "####..###..####";
    case '6': return "####..####.####";
    case '7': return "###..#..#..#..#";
    case '8': return "####.#####.####";
    case '9': return "####.####..####";
    case 'a': return ".#.#.####.##.##";
    case 'b': return "##.#.###.#.###.";
    case 'c': return ".###..#..#...##";
    case 'd': return "##.#.##.##.###.";
    case 'e': return "####..####..###";
    case 'f': return "####..##.#..#..";
    case 'g': return ".###..#.##.#.##";
    case 'h': return "#.##.####.##.##";
    case 'i': return "###.#..#..#.###";
    case 'j': return "..#..#..##.#.#.";
    case 'k': return "#.##.###.#.##.#";
    case 'l': return "#..#..#..#..###";
    case 'm': return "#.#####.##.##.#";
    case 'n': return "##.#.##.##.##.#";
    case 'o': return ".#.#.##.##.#.#.";
    case 'p': return "##.#.###.#..#..";
    case 'q': return ".#.#.##.##.#.##";
    case 'r': return "##.#.###.#.##.#";
    case 's': return ".###...#...###.";
    case 't': return "###.#..#..#..#.";
    case 'u': return "#.##.##.##.####";
    case 'v': return "#.##.##.##.#.#.";
    case 'w': return "#.##.##.######.";
    case 'x': return "#.##.#.#.#.##.#";
    case 'y': return "#.##.#.#..#..#.";
    case 'z': return "###..#.#.#..###";
    case '.': return "............#..";
    case ',': return "..........#.#..";
    case '-': return "......###......";
    case '+': return "....#.###.#....";
    case ':': return "....#.....#....";
    case '%': return "#.#..#.#.#..#.#";
    case '(': return ".#.#..#..#...#.";
    case ')': return ".#...#..#..#.#.";
    case '/': return "..#..#.#.#..#..";
    case '=': return "...###...###...";
    case '^': return ".#.#.#.........";
    case '<': return "..#.#.#...#...#";
    case '>': return "#...#...#.#.#..";
    case '_': return "............###";
    default: return "...............";
  }
}

struct Canvas {
  engine::Image* img;
  void Set(int x, int y, std::array<uint8_t, 3> c) {
    if (x < 0 || y < 0 || x >= img->width || y >= img->height) return;
    uint8_t* p = &img->rgba[(static_cast<size_t>(y) * img->width + x) * 4];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
    p[3] = 255;
  }
  void Rect(int x0, int y0, int x1, int y1, std::array<uint8_t, 3> c) {
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) Set(x, y, c);
  }
  void Line(int x0, int y0, int x1, int y1, std::array<uint8_t, 3> c, int thick = 1) {
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    for (int guard = 0; guard < 100000; ++guard) {
      Rect(x0 - thick / 2, y0 - thick / 2, x0 + (thick - 1) / 2, y0 + (thick - 1) / 2, c);
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) { err += dy; x0 += sx; }
      if (e2 <= dx) { err += dx; y0 += sy; }
    }
  }
  // Text at scale 2: 8 pixels per character, 10 rows.
  void Text(int x, int y, const std::string& s, std::array<uint8_t, 3> c, bool vertical = false) {
    int pos = 0;
    for (char ch : s) {
      const char lc = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      const char* g = Glyph(lc);
      for (int r = 0; r < 5; ++r) {
        for (int q = 0; q < 3; ++q) {
          if (g[r * 3 + q] != '#') continue;
          for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) {
              if (vertical) {
                Set(x + r * 2 + a, y - (pos + q * 2 + b), c);
              } else {
                Set(x + pos + q * 2 + a, y + r * 2 + b, c);
              }
            }
        }
      }
      pos += 8;
    }
  }
};

int TextWidth(const std::string& s) { return static_cast<int>(s.size()) * 8; }

std::string TickLabel(double v, bool log) {
  char buf[32];
  if (log) {
    const int e = static_cast<int>(std::lround(std::log10(v)));
    if (e >= -2 && e <= 3) {
      std::snprintf(buf, sizeof buf, "%g", std::pow(10.0, e));
    } else {
      std::snprintf(buf, sizeof buf, "1e%d", e);
    }
  } else {
    std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
  }
  return buf;
}

// Nice linear ticks over [lo, hi].
std::vector<double> LinearTicks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 5;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) { step = m * mag; break; }
  }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) t.push_back(v);
  return t;
}

}  // namespace

std::array<uint8_t, 3> PlotColour(int i) {
  static const std::array<uint8_t, 3> kPalette[] = {
      {31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189},
      {140, 86, 75}, {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
  return kPalette[((i % 10) + 10) % 10];
}

engine::Image DrawLinePlot(const std::vector<PlotSeries>& series, const PlotStyle& style) {
  engine::Image img;
  img.width = std::max(200, style.width);
  img.height = std::max(150, style.height);
  img.rgba.assign(static_cast<size_t>(img.width) * img.height * 4, 255);
  Canvas cv{&img};
  const std::array<uint8_t, 3> black{0, 0, 0}, grid{225, 225, 225}, grey{90, 90, 90};
  // Legend to the right, axes to the left.
  int legend_w = 0;
  for (const auto& s : series) legend_w = std::max(legend_w, TextWidth(s.label) + 24);
  const int left = 70, right = img.width - 12 - legend_w, top = 30, bottom = img.height - 46;
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!style.log_x || x > 0) && (!style.log_y || y > 0);
  };
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const auto& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!usable(s.x[i], s.y[i])) continue;
      const double x = style.log_x ? std::log10(s.x[i]) : s.x[i];
      const double y = style.log_y ? std::log10(s.y[i]) : s.y[i];
      x0 = std::min(x0, x); x1 = std::max(x1, x);
      y0 = std::min(y0, y); y1 = std::max(y1, y);
    }
  if (!(x0 <= x1)) { x0 = 0; x1 = 1; }
  if (!(y0 <= y1)) { y0 = 0; y1 = 1; }
  if (style.log_x) { x0 = std::floor(x0); x1 = std::max(std::ceil(x1), x0 + 1); }
  if (style.log_y) { y0 = std::floor(y0); y1 = std::max(std::ceil(y1), y0 + 1); }
  if (x1 - x0 < 1e-12) { x0 -= 0.5; x1 += 0.5; }
  if (y1 - y0 < 1e-12) { y0 -= 0.5; y1 += 0.5; }
  if (!style.log_x) { const double m = 0.04 * (x1 - x0); x0 -= m; x1 += m; }
  if (!style.log_y) { const double m = 0.06 * (y1 - y0); y0 -= m; y1 += m; }
  auto px = [&](double x) { return left + static_cast<int>(std::lround((x - x0) / (x1 - x0) * (right - left))); };
  auto py = [&](double y) { return bottom - static_cast<int>(std::lround((y - y0) / (y1 - y0) * (bottom - top))); };
  std::vector<double> xt, yt;
  if (style.log_x) { for (double e = x0; e <= x1 + 1e-9; e += 1) xt.push_back(e); } else { xt = LinearTicks(x0, x1); }
  if (style.log_y) { for (double e = y0; e <= y1 + 1e-9; e += 1) yt.push_back(e); } else { yt = LinearTicks(y0, y1); }
  for (double t : xt) {
    cv.Line(px(t), top, px(t), bottom, grid);
    const std::string l = TickLabel(style.log_x ? std::pow(10.0, t) : t, style.log_x);
    cv.Text(px(t) - TextWidth(l) / 2, bottom + 6, l, grey);
  }
  for (double t : yt) {
    cv.Line(left, py(t), right, py(t), grid);
    const std::string l = TickLabel(style.log_y ? std::pow(10.0, t) : t, style.log_y);
    cv.Text(left - 6 - TextWidth(l), py(t) - 5, l, grey);
  }
  cv.Line(left, top, left, bottom, black);
  cv.Line(left, bottom, right, bottom, black);
  cv.Text((left + right - TextWidth(style.x_label)) / 2, bottom + 24, style.x_label, black);
  cv.Text(8, (top + bottom + TextWidth(style.y_label)) / 2, style.y_label, black, true);
  cv.Text((img.width - TextWidth(style.title)) / 2, 8, style.title, black);
  int ly = top;
  for (const auto& s : series) {
    std::vector<std::pair<int, int>> pts;
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!usable(s.x[i], s.y[i])) continue;
      pts.emplace_back(px(style.log_x ? std::log10(s.x[i]) : s.x[i]), py(style.log_y ? std::log10(s.y[i]) : s.y[i]));
    }
    for (size_t i = 0; i + 1 < pts.size(); ++i) cv.Line(pts[i].first, pts[i].second, pts[i + 1].first, pts[i + 1].second, s.colour, 2);
    for (const auto& [x, y] : pts) {
      cv.Rect(x - 3, y - 3, x + 3, y + 3, black);
      cv.Rect(x - 2, y - 2, x + 2, y + 2, s.colour);
    }
    if (!s.label.empty()) {
      cv.Rect(right + 10, ly + 1, right + 20, ly + 9, s.colour);
      cv.Text(right + 24, ly, s.label, black);
      ly += 16;
    }
  }
  return img;
}

}  // namespace vopt::cli
