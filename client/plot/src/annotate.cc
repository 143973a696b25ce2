// The annotated view (plot.h): over a render, the volume box's outline and
// an axes triad projected by the render's camera (docs/spec.md §2), the
// transfer function's colour bar and a title line.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "figure.h"
#include "vopt/plot/plot.h"

namespace vopt::plot {
namespace {

using detail::Figure;
using V3 = std::array<double, 3>;

constexpr double kPi = std::numbers::pi;
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kEdgeInk{235, 235, 235};
constexpr Rgb kHiddenEdgeInk{170, 170, 170};
constexpr Rgb kAxisInk[3] = {{235, 45, 45}, {60, 205, 70}, {70, 130, 255}};
constexpr const char* kAxisName[3] = {"x", "y", "z"};

V3 Sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 Lerp(const V3& a, const V3& b, double t) {
  return {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])};
}
double Dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 Cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 Normalised(const V3& a) {
  const double n = std::sqrt(Dot(a, a));
  return n > 0 ? V3{a[0] / n, a[1] / n, a[2] / n} : a;
}

// docs/spec.md §2's frame from the camera terms: fwd towards the focal
// point, up the view-up, right = fwd x up (so that up = right x fwd).
struct Frame3 {
  V3 eye, fwd, right, up;
  double a = 1.0;  // tan(fov_y / 2)
  double distance = 1.0;
};

Frame3 MakeFrame(const engine::CameraTerms& c) {
  Frame3 f;
  f.eye = c.eye;
  const V3 d = Sub(c.focal_point, c.eye);
  f.distance = std::sqrt(Dot(d, d));
  f.fwd = Normalised(d);
  f.up = Normalised(c.view_up);
  f.right = Normalised(Cross(f.fwd, f.up));
  f.a = std::tan(c.view_angle_deg * kPi / 360.0);
  return f;
}

// Image coordinates of p (in front of the eye).
std::array<double, 2> Project(const Frame3& f, int w, int h, const V3& p) {
  const V3 q = Sub(p, f.eye);
  const double z = Dot(q, f.fwd);
  const double u = Dot(q, f.right) / z, v = Dot(q, f.up) / z;
  return {w / 2.0 * (1.0 + u * h / (f.a * w)), h / 2.0 * (1.0 - v / f.a)};
}

// Liang-Barsky: the part of segment (a, b) inside [x0, x1] x [y0, y1].
bool ClipSegment(std::array<double, 2>& a, std::array<double, 2>& b, double x0, double y0, double x1, double y1) {
  double t0 = 0.0, t1 = 1.0;
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double p[4] = {-dx, dx, -dy, dy}, q[4] = {a[0] - x0, x1 - a[0], a[1] - y0, y1 - a[1]};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0.0) {
      t0 = std::max(t0, r);
    } else {
      t1 = std::min(t1, r);
    }
    if (t0 > t1) return false;
  }
  const std::array<double, 2> a0 = a;
  a = {a0[0] + t0 * dx, a0[1] + t0 * dy};
  b = {a0[0] + t1 * dx, a0[1] + t1 * dy};
  return true;
}

void DrawOutline(Figure& fig, const AnnotationLayout& l, const engine::CameraTerms& camera,
                 const std::array<V3, 2>& box) {
  const Frame3 f = MakeFrame(camera);
  const int w = fig.width(), h = fig.height();
  // A face is turned to the eye when the eye is on its outer side.
  bool facing[3][2];
  for (int ax = 0; ax < 3; ++ax) {
    facing[ax][0] = f.eye[ax] < box[0][ax];
    facing[ax][1] = f.eye[ax] > box[1][ax];
  }
  const double near = 1e-3 * std::max(f.distance, 1e-300);
  cairo_t* cr = fig.cr();
  for (int pass = 0; pass < 2; ++pass) {  // hidden edges first, the visible ones over them
    const bool visible_pass = pass == 1;
    for (int ax = 0; ax < 3; ++ax) {
      const int b = (ax + 1) % 3, c = (ax + 2) % 3;
      for (int sb = 0; sb < 2; ++sb) {
        for (int sc = 0; sc < 2; ++sc) {
          if ((facing[b][sb] || facing[c][sc]) != visible_pass) continue;
          V3 p{}, q{};
          p[ax] = box[0][ax];
          q[ax] = box[1][ax];
          p[b] = q[b] = box[sb][b];
          p[c] = q[c] = box[sc][c];
          const double zp = Dot(Sub(p, f.eye), f.fwd), zq = Dot(Sub(q, f.eye), f.fwd);
          if (zp < near && zq < near) continue;
          if (zp < near) p = Lerp(p, q, (near - zp) / (zq - zp));
          if (zq < near) q = Lerp(q, p, (near - zq) / (zp - zq));
          auto a0 = Project(f, w, h, p), a1 = Project(f, w, h, q);
          if (!ClipSegment(a0, a1, -w, -h, 2.0 * w, 2.0 * h)) continue;
          cairo_new_path(cr);
          if (visible_pass) {
            fig.SetColour(kEdgeInk, 0.9);
            cairo_set_line_width(cr, std::max(2.0, 1.6 * l.k));
            cairo_set_line_cap(cr, CAIRO_LINE_CAP_SQUARE);
            cairo_set_dash(cr, nullptr, 0, 0);
          } else {
            fig.SetColour(kHiddenEdgeInk, 0.75);
            cairo_set_line_width(cr, std::max(1.0, 1.1 * l.k));
            cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
            const double dash[2] = {4.0 * l.k, 3.0 * l.k};
            cairo_set_dash(cr, dash, 2, 0);
          }
          cairo_move_to(cr, a0[0], a0[1]);
          cairo_line_to(cr, a1[0], a1[1]);
          cairo_stroke(cr);
        }
      }
    }
  }
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
}

// The title's lines: one, or where it does not fit the width at 85 % size
// two, broken at the " · " nearest its middle (each line is then shrunk
// or cut to fit as a title is).
std::vector<std::string> TitleLines(Figure& fig, const std::string& title, double max_width, double size) {
  if (fig.TextWidth(title, 0.85 * size, true) <= max_width) return {title};
  const std::string sep = " \u00b7 ";
  size_t best = std::string::npos;
  for (size_t at = title.find(sep); at != std::string::npos; at = title.find(sep, at + 1)) {
    const double d = std::abs(static_cast<double>(at) - title.size() / 2.0);
    if (best == std::string::npos || d < std::abs(static_cast<double>(best) - title.size() / 2.0)) best = at;
  }
  if (best == std::string::npos) return {title};
  return {title.substr(0, best), title.substr(best + sep.size())};
}

constexpr double kTitleLine = 16.0;  // logical px per title line, the band 2 px more

void DrawTitle(Figure& fig, const AnnotationLayout& l, const std::string& title) {
  cairo_t* cr = fig.cr();
  fig.SetColour({0, 0, 0}, 0.6);
  cairo_rectangle(cr, l.title.x, l.title.y, l.title.width, l.title.height);
  cairo_fill(cr);
  const double m = 6.0 * l.k, size = 11.0 * l.k;
  const auto lines = TitleLines(fig, title, l.title.width - 2.0 * m, size);
  for (size_t i = 0; i < lines.size(); ++i) {
    fig.Title(lines[i], l.title.x + m, l.title.y + (1.0 + kTitleLine * (i + 0.5)) * l.k, l.title.width - 2.0 * m,
              size, kWhite, detail::HAlign::kLeft, detail::VAlign::kMiddle);
  }
}

// The triad: each world axis's direction on the image plane (right, -up),
// the axes farthest from the eye drawn first.
void DrawTriad(Figure& fig, const AnnotationLayout& l, const engine::CameraTerms& camera) {
  const Frame3 f = MakeFrame(camera);
  const double k = l.k, len = l.triad_length, ox = l.triad_x, oy = l.triad_y;
  cairo_t* cr = fig.cr();
  fig.SetColour({0, 0, 0}, 0.5);
  cairo_arc(cr, ox, oy, len + 10.0 * k, 0, 2 * kPi);
  cairo_fill(cr);
  struct Axis {
    int i;
    double sx, sy, depth;
  };
  std::array<Axis, 3> axes{};
  for (int i = 0; i < 3; ++i) {
    V3 e{};
    e[i] = 1.0;
    axes[static_cast<size_t>(i)] = {i, Dot(e, f.right), -Dot(e, f.up), Dot(e, f.fwd)};
  }
  std::array<Axis, 3> order = axes;
  std::stable_sort(order.begin(), order.end(), [](const Axis& a, const Axis& b) { return a.depth > b.depth; });
  const double line = std::max(1.5, 2.0 * k), head = 6.0 * k, half = 3.0 * k, label = 10.0 * k;
  for (const Axis& a : order) {
    const Rgb& ink = kAxisInk[a.i];
    const double n = std::hypot(a.sx, a.sy);
    if (n > 0.2) {
      const double ux = a.sx / n, uy = a.sy / n;
      const double tx = ox + len * a.sx, ty = oy + len * a.sy;
      const double hl = std::min(head, 0.6 * len * n);
      fig.Line(ox, oy, tx - hl * ux, ty - hl * uy, line, ink);
      cairo_new_path(cr);
      cairo_move_to(cr, tx, ty);
      cairo_line_to(cr, tx - hl * ux - half * uy, ty - hl * uy + half * ux);
      cairo_line_to(cr, tx - hl * ux + half * uy, ty - hl * uy - half * ux);
      cairo_close_path(cr);
      fig.SetColour(ink);
      cairo_fill(cr);
      fig.Text(kAxisName[a.i], tx + 0.8 * label * ux, ty + 0.8 * label * uy, label, detail::HAlign::kCentre,
               detail::VAlign::kMiddle, ink, true);
      continue;
    }
    // Along the view: a circle, with a dot when the axis points at the
    // viewer and a cross when it points away; its label on the side the
    // other axes leave free.
    const double r = 4.0 * k;
    cairo_new_path(cr);
    cairo_arc(cr, ox, oy, r, 0, 2 * kPi);
    fig.SetColour(ink);
    cairo_set_line_width(cr, line);
    cairo_stroke(cr);
    if (a.depth < 0) {
      cairo_arc(cr, ox, oy, 0.45 * r, 0, 2 * kPi);
      cairo_fill(cr);
    } else {
      const double c = 0.7 * r;
      fig.Line(ox - c, oy - c, ox + c, oy + c, line * 0.75, ink);
      fig.Line(ox - c, oy + c, ox + c, oy - c, line * 0.75, ink);
    }
    double fx = 0, fy = 0;
    for (const Axis& o : axes) {
      const double on = std::hypot(o.sx, o.sy);
      if (o.i != a.i && on > 0.2) fx -= o.sx / on, fy -= o.sy / on;
    }
    const double fn = std::hypot(fx, fy);
    if (fn < 1e-6) fx = -1, fy = 1; else fx /= fn, fy /= fn;
    fig.Text(kAxisName[a.i], ox + (r + 0.9 * label) * fx, oy + (r + 0.9 * label) * fy, label,
             detail::HAlign::kCentre, detail::VAlign::kMiddle, ink, true);
  }
}

}  // namespace

Rgb TfColour(const std::vector<std::array<float, 4>>& table, double v) {
  if (table.empty()) return {0, 0, 0};
  const int t = static_cast<int>(table.size());
  v = std::isnan(v) ? 0.0 : std::clamp(v, 0.0, 1.0);
  Rgb out{};
  for (size_t c = 0; c < 3; ++c) {
    double x = table[0][c];
    if (t >= 2) {
      const double f = v * (t - 1);
      const int m = std::min(static_cast<int>(std::floor(f)), t - 2);
      const double w = f - m;
      x = (1.0 - w) * table[static_cast<size_t>(m)][c] + w * table[static_cast<size_t>(m) + 1][c];
    }
    out[c] = static_cast<uint8_t>(std::lround(255.0 * std::clamp(x, 0.0, 1.0)));
  }
  return out;
}

std::optional<std::array<double, 2>> ProjectToImage(const engine::CameraTerms& camera, int width, int height,
                                                    const std::array<double, 3>& p) {
  const Frame3 f = MakeFrame(camera);
  if (!(Dot(Sub(p, f.eye), f.fwd) > 0.0)) return std::nullopt;
  return Project(f, width, height, p);
}

AnnotationLayout LayOutAnnotation(int width, int height, const ViewAnnotation& a) {
  AnnotationLayout l;
  const double k = std::clamp(std::sqrt(std::min(width, height) / 256.0), 0.7, 6.0);
  l.k = k;
  const int m = static_cast<int>(std::lround(6.0 * k));
  if (!a.title.empty() && width >= 100 && height >= 60) {
    Figure measure(1, 1, 1, true);
    const size_t lines = TitleLines(measure, a.title, width - 12.0 * k, 11.0 * k).size();
    l.title = {0, 0, width, static_cast<int>(std::lround((2.0 + kTitleLine * lines) * k))};
  }
  if (!a.bar.table.empty() && width >= 120 && height >= 80) {
    const int pad = static_cast<int>(std::lround(4.0 * k)), hpad = static_cast<int>(std::lround(7.0 * k));
    const int curve = static_cast<int>(std::lround(10.0 * k)), bh = std::max(4, static_cast<int>(std::lround(7.0 * k)));
    const int below = static_cast<int>(std::lround(13.0 * k));
    const int bw = static_cast<int>(std::lround(std::min(0.42 * width, 200.0 * k)));
    l.bar_panel.width = bw + 2 * hpad;
    l.bar_panel.height = pad + curve + bh + below + pad / 2;
    l.bar_panel.x = width - m - l.bar_panel.width;
    l.bar_panel.y = height - m - l.bar_panel.height;
    l.bar = {l.bar_panel.x + hpad, l.bar_panel.y + pad + curve, bw, bh};
  }
  if (a.camera && a.triad && std::min(width, height) >= 80) {
    l.triad_length = std::round(20.0 * k);
    l.triad_x = m + l.triad_length + 10.0 * k;
    l.triad_y = height - m - l.triad_length - 10.0 * k;
  }
  return l;
}

engine::Image AnnotateView(const engine::Image& render, const ViewAnnotation& a) {
  const int w = render.width, h = render.height;
  if (w <= 0 || h <= 0 || render.rgba.size() < static_cast<size_t>(w) * h * 4) return render;
  Figure fig(w, h, 1);
  fig.BeginPixels();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const uint8_t* p = &render.rgba[(static_cast<size_t>(y) * w + x) * 4];
      fig.SetPixel(x, y, Rgb{p[0], p[1], p[2]}, p[3]);  // a transparent render keeps its alpha
    }
  }
  fig.EndPixels();
  const AnnotationLayout l = LayOutAnnotation(w, h, a);
  if (a.camera && a.box) DrawOutline(fig, l, *a.camera, *a.box);
  if (l.title.width > 0) DrawTitle(fig, l, a.title);
  if (l.triad_length > 0) DrawTriad(fig, l, *a.camera);
  if (l.bar.width > 0) {
    fig.SetColour({0, 0, 0}, 0.6);
    cairo_rectangle(fig.cr(), l.bar_panel.x, l.bar_panel.y, l.bar_panel.width, l.bar_panel.height);
    cairo_fill(fig.cr());
    detail::DrawTfBar(fig, a.bar, l.bar, std::round(10.0 * l.k), 9.0 * l.k, kWhite);
  }
  return fig.ToImage();
}

namespace detail {

void DrawTfBar(Figure& fig, const TfBar& tf, const Frame& bar, double curve_height, double tick_size,
               const Rgb& ink) {
  if (tf.table.empty() || bar.width <= 0 || bar.height <= 0) return;
  const int bw = bar.width;
  auto at = [&](int i) { return bw == 1 ? 0.0 : static_cast<double>(i) / (bw - 1); };
  auto alpha = [&](double v) {  // §3's lookup of the opacity
    const auto& t = tf.table;
    const int n = static_cast<int>(t.size());
    if (n < 2) return static_cast<double>(t[0][3]);
    const double f = v * (n - 1);
    const int m = std::min(static_cast<int>(std::floor(f)), n - 2);
    const double w = f - m;
    return std::clamp((1.0 - w) * t[static_cast<size_t>(m)][3] + w * t[static_cast<size_t>(m) + 1][3], 0.0, 1.0);
  };
  cairo_t* cr = fig.cr();
  // The opacity curve: each column filled in its colour up to its opacity,
  // outlined in ink.
  cairo_new_path(cr);
  for (int i = 0; i < bw; ++i) {
    const double a = alpha(at(i)) * curve_height;
    if (a <= 0) continue;
    fig.FillRect(bar.x + i, bar.y - a, 1, a, TfColour(tf.table, at(i)));
  }
  cairo_new_path(cr);
  for (int i = 0; i < bw; ++i) {
    const double y = bar.y - alpha(at(i)) * curve_height;
    if (i == 0) {
      cairo_move_to(cr, bar.x + i + 0.5, y);
    } else {
      cairo_line_to(cr, bar.x + i + 0.5, y);
    }
  }
  fig.SetColour(ink, 0.9);
  cairo_set_line_width(cr, std::max(1.0, tick_size / 9.0));
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke(cr);
  // The bar: the TF's colours, pixel for pixel.
  fig.BeginPixels();
  for (int i = 0; i < bw; ++i) {
    const Rgb c = TfColour(tf.table, at(i));
    for (int y = 0; y < bar.height; ++y) fig.SetPixel(bar.x + i, bar.y + y, c);
  }
  fig.EndPixels();
  // Ticks: the range's 1-2-5 values, or its one value, or normalised 0 and 1.
  std::vector<std::pair<double, std::string>> ticks;  // (column offset, label)
  auto col = [&](double t) { return t * (bw - 1) + 0.5; };
  if (tf.range && std::isfinite(tf.range->first) && std::isfinite(tf.range->second) &&
      tf.range->second > tf.range->first) {
    const auto [lo, hi] = *tf.range;
    // LinearAxis fits kTickSize labels: scale the length to the size drawn.
    const AxisScale axis = LinearAxis(fig, lo, hi, false, false, bw * kTickSize / tick_size, true);
    for (size_t i = 0; i < axis.ticks.size(); ++i) {
      ticks.emplace_back(col((axis.ticks[i] - lo) / (hi - lo)), axis.labels[i]);
    }
  } else if (tf.range && std::isfinite(tf.range->first)) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", tf.range->first);
    ticks.emplace_back(col(0.0), b);
  } else {
    ticks.emplace_back(col(0.0), "0");
    ticks.emplace_back(col(1.0), "1");
    const std::string note = "normalised";
    if (fig.TextWidth(note, tick_size) < bw * 0.6) {
      fig.Text(note, bar.x + bw / 2.0, bar.y + bar.height + tick_size * 0.45, tick_size, HAlign::kCentre, VAlign::kTop,
               ink);
    }
  }
  const double bottom = bar.y + bar.height;
  for (const auto& [x, label] : ticks) {
    const double px = std::round(bar.x + x - 0.5) + 0.5;
    fig.Line(px, bottom, px, bottom + tick_size / 3.0, std::max(1.0, tick_size / 9.0), ink);
    const double half = fig.TextWidth(label, tick_size) / 2.0, slack = tick_size * 0.7;
    const double cx = std::clamp(px, bar.x - slack + half, bar.x + bw + slack - half);
    fig.Text(label, cx, bottom + tick_size * 0.45, tick_size, HAlign::kCentre, VAlign::kTop, ink);
  }
}

}  // namespace detail
}  // namespace vopt::plot
