#include "sphere_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

namespace vopt::cli {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::array<uint8_t, 3> kEmptyColour{40, 40, 40};
constexpr std::array<uint8_t, 3> kNonFiniteColour{128, 128, 128};
constexpr std::array<uint8_t, 3> kBarBackground{24, 24, 24};
constexpr std::array<uint8_t, 3> kTextColour{230, 230, 230};
constexpr std::array<uint8_t, 3> kOutline{0, 0, 0};

// Viridis at t = 0, 1/8, ..., 1.
constexpr std::array<std::array<double, 3>, 9> kViridis{{
    {68, 1, 84},
    {71, 44, 122},
    {59, 81, 139},
    {44, 113, 142},
    {33, 144, 141},
    {39, 173, 129},
    {92, 200, 99},
    {170, 220, 50},
    {253, 231, 37},
}};

struct Vec3 {
  double x, y, z;
};

Vec3 Direction(double theta, double phi) {
  const double c = std::cos(phi);
  return {c * std::sin(theta), std::sin(phi), c * std::cos(theta)};
}

// Nearest view by great-circle angle, which on unit vectors is nearest by
// chord length: views are bucketed in a G^3 grid over [-1, 1]^3 and a query
// searches shells of cells outward until no unvisited cell can hold a closer
// view.
class NearestView {
 public:
  explicit NearestView(const std::vector<Vec3>& dirs) : dirs_(dirs) {
    const double n = static_cast<double>(dirs.size());
    grid_ = std::clamp(static_cast<int>(std::lround(std::sqrt(n) / 2.0)), 1, 64);
    cell_ = 2.0 / grid_;
    std::vector<int> count(static_cast<size_t>(grid_) * grid_ * grid_ + 1, 0);
    std::vector<int> cell_of(dirs.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      cell_of[i] = CellIndex(Cell(dirs[i].x), Cell(dirs[i].y), Cell(dirs[i].z));
      ++count[static_cast<size_t>(cell_of[i]) + 1];
    }
    for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
    start_ = count;
    members_.resize(dirs.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      members_[static_cast<size_t>(count[static_cast<size_t>(cell_of[i])]++)] =
          static_cast<int>(i);
    }
  }

  int Find(const Vec3& q) const {
    const int cx = Cell(q.x), cy = Cell(q.y), cz = Cell(q.z);
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    for (int r = 0; r < grid_; ++r) {
      for (int x = std::max(0, cx - r); x <= std::min(grid_ - 1, cx + r); ++x) {
        for (int y = std::max(0, cy - r); y <= std::min(grid_ - 1, cy + r); ++y) {
          const bool edge_xy = std::abs(x - cx) == r || std::abs(y - cy) == r;
          for (int z = std::max(0, cz - r); z <= std::min(grid_ - 1, cz + r); ++z) {
            // Only the shell at Chebyshev distance r.
            if (!edge_xy && std::abs(z - cz) != r) {
              z = (z < cz + r) ? cz + r - 1 : z;  // jump to the far face
              continue;
            }
            const int c = CellIndex(x, y, z);
            for (int k = start_[c]; k < start_[c + 1]; ++k) {
              const int i = members_[static_cast<size_t>(k)];
              const Vec3& d = dirs_[static_cast<size_t>(i)];
              const double dx = d.x - q.x, dy = d.y - q.y, dz = d.z - q.z;
              const double d2 = dx * dx + dy * dy + dz * dz;
              if (d2 < best_d2 || (d2 == best_d2 && i < best)) {
                best_d2 = d2;
                best = i;
              }
            }
          }
        }
      }
      // Every unvisited cell is at least r cells beyond q's cell.
      const double reach = r * cell_;
      if (best >= 0 && best_d2 <= reach * reach) break;
    }
    return best;
  }

 private:
  int Cell(double v) const {
    return std::clamp(static_cast<int>(std::floor((v + 1.0) / cell_)), 0, grid_ - 1);
  }
  int CellIndex(int x, int y, int z) const { return (x * grid_ + y) * grid_ + z; }

  const std::vector<Vec3>& dirs_;
  int grid_ = 1;
  double cell_ = 2.0;
  std::vector<int> start_;
  std::vector<int> members_;
};

double WrapTheta(double theta) {
  double t = std::fmod(theta + kPi, 2.0 * kPi);
  if (t < 0.0) t += 2.0 * kPi;
  return t - kPi;  // [-pi, pi)
}

class Canvas {
 public:
  Canvas(engine::Image* image, int map_height) : image_(image), map_height_(map_height) {}

  void Set(int x, int y, const std::array<uint8_t, 3>& c) {
    if (y < 0 || y >= image_->height || x < 0 || x >= image_->width) return;
    uint8_t* p = &image_->rgba[(static_cast<size_t>(y) * image_->width + x) * 4];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
    p[3] = 255;
  }
  // On the map: wraps in x, clips in y to the map rows.
  void SetMap(int x, int y, const std::array<uint8_t, 3>& c) {
    if (y < 0 || y >= map_height_) return;
    const int w = image_->width;
    Set(((x % w) + w) % w, y, c);
  }

 private:
  engine::Image* image_;
  int map_height_;
};

// 5x7 glyphs, one row per byte, bit 4 the leftmost column.
struct Glyph {
  char c;
  std::array<uint8_t, 7> rows;
};
constexpr std::array<Glyph, 14> kFont{{
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
    {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
    {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
    {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
    {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
    {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}},
    {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}},
    {'+', {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00}},
    {'e', {0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E}},
}};
constexpr int kGlyphAdvance = 6;

// Draws text (unknown characters leave a gap) with its top-left at (x, y).
void DrawText(Canvas* canvas, const std::string& text, int x, int y) {
  for (char ch : text) {
    for (const Glyph& g : kFont) {
      if (g.c != ch) continue;
      for (int row = 0; row < 7; ++row) {
        for (int col = 0; col < 5; ++col) {
          if (g.rows[static_cast<size_t>(row)] & (0x10 >> col)) {
            canvas->Set(x + col, y + row, kTextColour);
          }
        }
      }
    }
    x += kGlyphAdvance;
  }
}

std::string FormatValue(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", v);
  return buf;
}

bool InMarker(int kind, int dx, int dy) {
  switch (kind) {
    case kMarkerCross:
      return (std::abs(dx) <= 1 && std::abs(dy) <= 5) || (std::abs(dy) <= 1 && std::abs(dx) <= 5);
    case kMarkerSquare:
      return std::abs(dx) <= 4 && std::abs(dy) <= 4;
    case kMarkerCircle:
    default:
      return dx * dx + dy * dy <= 20;
  }
}

void DrawMarker(Canvas* canvas, const MapMarker& m, int width, int height) {
  const auto [px, py] = SphereMapPixel(m.theta, m.phi, width, height);
  constexpr int kReach = 7;
  for (int dy = -kReach; dy <= kReach; ++dy) {
    for (int dx = -kReach; dx <= kReach; ++dx) {
      if (InMarker(m.kind, dx, dy)) {
        canvas->SetMap(px + dx, py + dy, m.colour);
        continue;
      }
      bool next_to = false;
      for (int ey = -1; ey <= 1 && !next_to; ++ey) {
        for (int ex = -1; ex <= 1 && !next_to; ++ex) {
          next_to = InMarker(m.kind, dx + ex, dy + ey);
        }
      }
      if (next_to) canvas->SetMap(px + dx, py + dy, kOutline);
    }
  }
}

// Continuous map coordinates: x in [0, width) across theta, y in [0, height]
// down from phi = pi/2.
std::pair<double, double> MapCoords(double theta, double phi, int width, int height) {
  const double x = (WrapTheta(theta) + kPi) / (2.0 * kPi) * width;
  const double p = std::clamp(phi, -kPi / 2.0, kPi / 2.0);
  const double y = (kPi / 2.0 - p) / kPi * height;
  return {x, y};
}

void DrawPath(Canvas* canvas, const std::vector<std::pair<double, double>>& path, int width,
              int height, const std::array<uint8_t, 3>& colour) {
  for (size_t i = 0; i < path.size(); ++i) {
    auto [x0, y0] = MapCoords(path[i].first, path[i].second, width, height);
    if (i + 1 == path.size()) {
      if (path.size() == 1) {
        canvas->SetMap(static_cast<int>(std::floor(x0)),
                       std::min(height - 1, static_cast<int>(std::floor(y0))), colour);
      }
      break;
    }
    auto [x1, y1] = MapCoords(path[i + 1].first, path[i + 1].second, width, height);
    // The short way round: a step across the seam leaves one edge and comes
    // in at the other instead of crossing the whole image.
    if (x1 - x0 > width / 2.0) x1 -= width;
    if (x0 - x1 > width / 2.0) x1 += width;
    const double span = std::max(std::abs(x1 - x0), std::abs(y1 - y0));
    const int steps = std::max(1, static_cast<int>(std::ceil(span * 2.0)));
    for (int s = 0; s <= steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      const double x = x0 + t * (x1 - x0);
      const double y = y0 + t * (y1 - y0);
      canvas->SetMap(static_cast<int>(std::floor(x)),
                     std::min(height - 1, static_cast<int>(std::floor(y))), colour);
    }
  }
}

}  // namespace

std::array<uint8_t, 3> ViridisColour(double t) {
  if (std::isnan(t)) return kNonFiniteColour;
  t = std::clamp(t, 0.0, 1.0);
  const double f = t * (kViridis.size() - 1);
  const size_t i = std::min(static_cast<size_t>(f), kViridis.size() - 2);
  const double u = f - static_cast<double>(i);
  std::array<uint8_t, 3> out{};
  for (size_t c = 0; c < 3; ++c) {
    const double v = kViridis[i][c] + u * (kViridis[i + 1][c] - kViridis[i][c]);
    out[c] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
  }
  return out;
}

std::pair<int, int> SphereMapPixel(double theta, double phi, int width, int height) {
  const auto [x, y] = MapCoords(theta, phi, width, height);
  return {std::clamp(static_cast<int>(std::floor(x)), 0, width - 1),
          std::clamp(static_cast<int>(std::floor(y)), 0, height - 1)};
}

engine::Image DrawSphereMap(const std::vector<MapPoint>& views,
                            const std::vector<MapMarker>& markers,
                            const std::vector<std::pair<double, double>>& path,
                            const SphereMapStyle& style) {
  const int width = std::clamp(style.width, 1, 16384);
  const int height = std::clamp(style.height, 1, 16384);
  engine::Image image;
  image.width = width;
  image.height = height + (style.colour_bar ? kColourBarHeight : 0);
  image.rgba.assign(static_cast<size_t>(image.width) * image.height * 4, 255);
  Canvas canvas(&image, height);

  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  for (const MapPoint& v : views) {
    if (!std::isfinite(v.value)) continue;
    lo = std::min(lo, v.value);
    hi = std::max(hi, v.value);
  }
  const bool have_range = lo <= hi;

  // The heat map.
  if (views.empty()) {
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) canvas.Set(x, y, kEmptyColour);
    }
  } else {
    std::vector<Vec3> dirs;
    dirs.reserve(views.size());
    for (const MapPoint& v : views) dirs.push_back(Direction(v.theta, v.phi));
    std::vector<std::array<uint8_t, 3>> colours(views.size());
    for (size_t i = 0; i < views.size(); ++i) {
      const double value = views[i].value;
      if (!std::isfinite(value)) {
        colours[i] = kNonFiniteColour;
      } else {
        colours[i] = ViridisColour(hi > lo ? (value - lo) / (hi - lo) : 0.5);
      }
    }
    const NearestView nearest(dirs);
    std::vector<double> sin_t(static_cast<size_t>(width)), cos_t(static_cast<size_t>(width));
    for (int x = 0; x < width; ++x) {
      const double theta = -kPi + (x + 0.5) * (2.0 * kPi / width);
      sin_t[static_cast<size_t>(x)] = std::sin(theta);
      cos_t[static_cast<size_t>(x)] = std::cos(theta);
    }
    for (int y = 0; y < height; ++y) {
      const double phi = kPi / 2.0 - (y + 0.5) * (kPi / height);
      const double sp = std::sin(phi), cp = std::cos(phi);
      for (int x = 0; x < width; ++x) {
        const Vec3 q{cp * sin_t[static_cast<size_t>(x)], sp, cp * cos_t[static_cast<size_t>(x)]};
        const int i = nearest.Find(q);
        canvas.Set(x, y, colours[static_cast<size_t>(i)]);
      }
    }
  }

  DrawPath(&canvas, path, width, height, style.path_colour);
  for (const MapMarker& m : markers) DrawMarker(&canvas, m, width, height);

  // The colour bar: a gradient, then min at the left and max at the right.
  if (style.colour_bar) {
    for (int y = height; y < image.height; ++y) {
      for (int x = 0; x < width; ++x) canvas.Set(x, y, kBarBackground);
    }
    const int x0 = std::min(4, width / 4), x1 = width - 1 - x0;
    for (int x = x0; x <= x1; ++x) {
      const double t = x1 > x0 ? static_cast<double>(x - x0) / (x1 - x0) : 0.5;
      const auto c = ViridisColour(t);
      for (int y = height + 2; y < height + 12; ++y) canvas.Set(x, y, c);
    }
    if (have_range) {
      const std::string lo_text = FormatValue(lo), hi_text = FormatValue(hi);
      const int hi_width = static_cast<int>(hi_text.size()) * kGlyphAdvance - 1;
      if ((static_cast<int>(lo_text.size()) + 1) * kGlyphAdvance + hi_width + 2 * x0 <= width) {
        DrawText(&canvas, lo_text, x0, height + 15);
        DrawText(&canvas, hi_text, x1 - hi_width + 1, height + 15);
      }
    }
  }
  return image;
}

}  // namespace vopt::cli
