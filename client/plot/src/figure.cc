#include "figure.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace vopt::plot {
namespace {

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

}  // namespace

Rgb ViridisColour(double t) {
  if (std::isnan(t)) return kNonFiniteColour;
  t = std::clamp(t, 0.0, 1.0);
  const double f = t * (kViridis.size() - 1);
  const size_t i = std::min(static_cast<size_t>(f), kViridis.size() - 2);
  const double u = f - static_cast<double>(i);
  Rgb out{};
  for (size_t c = 0; c < 3; ++c) {
    const double v = kViridis[i][c] + u * (kViridis[i + 1][c] - kViridis[i][c]);
    out[c] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
  }
  return out;
}

Rgb PlotColour(int i) {
  static constexpr Rgb kPalette[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},  {214, 39, 40},
                                     {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127},
                                     {188, 189, 34}, {23, 190, 207}};
  return kPalette[((i % 10) + 10) % 10];
}

}  // namespace vopt::plot

namespace vopt::plot::detail {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kCapHeight = 0.73;  // DejaVu Sans cap height, in em

// Drops the last UTF-8 code point of s.
void PopCodePoint(std::string* s) {
  while (!s->empty()) {
    const unsigned char c = static_cast<unsigned char>(s->back());
    s->pop_back();
    if ((c & 0xC0) != 0x80) break;
  }
}

std::string ReplaceMinus(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '-') {
      out += "\u2212";
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

Figure::Figure(int width, int height, int scale, bool measure_only) : scale_(std::clamp(scale, 1, 8)) {
  width_ = measure_only ? 1 : width * scale_;
  height_ = measure_only ? 1 : height * scale_;
  surface_ = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width_, height_);
  cr_ = cairo_create(surface_);
  cairo_font_options_t* fo = cairo_font_options_create();
  cairo_font_options_set_antialias(fo, CAIRO_ANTIALIAS_GRAY);
  cairo_font_options_set_hint_style(fo, CAIRO_HINT_STYLE_SLIGHT);
  cairo_font_options_set_hint_metrics(fo, CAIRO_HINT_METRICS_ON);
  cairo_set_font_options(cr_, fo);
  cairo_font_options_destroy(fo);
  SetColour(kBackground);
  cairo_paint(cr_);
  data_ = cairo_image_surface_get_data(surface_);
  stride_ = cairo_image_surface_get_stride(surface_);
}

Figure::~Figure() {
  cairo_destroy(cr_);
  cairo_surface_destroy(surface_);
}

void Figure::Font(double size, bool bold) {
  cairo_select_font_face(cr_, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr_, S(size));
}

double Figure::TextWidth(const std::string& text, double size, bool bold) {
  Font(size, bold);
  cairo_text_extents_t e;
  cairo_text_extents(cr_, text.c_str(), &e);
  return e.x_advance;
}

void Figure::Text(const std::string& text, double x, double y, double size, HAlign h, VAlign v,
                  const Rgb& colour, bool bold, bool vertical) {
  if (text.empty()) return;
  const double w = TextWidth(text, size, bold);  // selects the font too
  double dx = 0.0, dy = 0.0;
  if (h == HAlign::kCentre) dx = -w / 2.0;
  if (h == HAlign::kRight) dx = -w;
  if (v == VAlign::kTop) dy = kCapHeight * S(size);
  if (v == VAlign::kMiddle) dy = kCapHeight * S(size) / 2.0;
  cairo_save(cr_);
  cairo_translate(cr_, x, y);
  if (vertical) cairo_rotate(cr_, -kPi / 2.0);
  SetColour(colour);
  cairo_move_to(cr_, dx, dy);
  cairo_show_text(cr_, text.c_str());
  cairo_restore(cr_);
}

void Figure::Title(const std::string& text, double x, double y, double max_width, double full_size,
                   const Rgb& colour, HAlign h, VAlign v) {
  if (text.empty()) return;
  double size = full_size;
  const double w = TextWidth(text, size, true);
  if (w > max_width) size = std::max(full_size * 0.7, size * max_width / w);
  std::string t = text;
  while (!t.empty() && TextWidth(t + "\u2026", size, true) > max_width && TextWidth(t, size, true) > max_width) {
    PopCodePoint(&t);
  }
  if (t != text) t += "\u2026";
  Text(t, x, y, size, h, v, colour, true);
}

void Figure::SetColour(const Rgb& c, double alpha) {
  cairo_set_source_rgba(cr_, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, alpha);
}

void Figure::Line(double x0, double y0, double x1, double y1, double width, const Rgb& colour) {
  SetColour(colour);
  cairo_set_line_width(cr_, width);
  cairo_set_line_cap(cr_, CAIRO_LINE_CAP_BUTT);
  cairo_move_to(cr_, x0, y0);
  cairo_line_to(cr_, x1, y1);
  cairo_stroke(cr_);
}

void Figure::FillRect(double x, double y, double w, double h, const Rgb& colour) {
  SetColour(colour);
  cairo_rectangle(cr_, x, y, w, h);
  cairo_fill(cr_);
}

void Figure::StrokeRect(double x, double y, double w, double h, double width, const Rgb& colour) {
  SetColour(colour);
  cairo_set_line_width(cr_, width);
  cairo_set_line_join(cr_, CAIRO_LINE_JOIN_MITER);
  cairo_rectangle(cr_, x, y, w, h);
  cairo_stroke(cr_);
}

void Figure::BeginPixels() { cairo_surface_flush(surface_); }

void Figure::SetPixel(int x, int y, const Rgb& c, uint8_t alpha) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_) return;
  auto* p = reinterpret_cast<uint32_t*>(data_ + static_cast<size_t>(y) * stride_) + x;
  // cairo's ARGB32 is premultiplied.
  const uint32_t a = alpha;
  auto pm = [a](uint8_t v) { return (uint32_t{v} * a + 127u) / 255u; };
  *p = (a << 24) | (pm(c[0]) << 16) | (pm(c[1]) << 8) | pm(c[2]);
}

void Figure::EndPixels() { cairo_surface_mark_dirty(surface_); }

engine::Image Figure::ToImage() {
  cairo_surface_flush(surface_);
  engine::Image image;
  image.width = width_;
  image.height = height_;
  image.rgba.resize(static_cast<size_t>(width_) * height_ * 4);
  for (int y = 0; y < height_; ++y) {
    const auto* row = reinterpret_cast<const uint32_t*>(data_ + static_cast<size_t>(y) * stride_);
    uint8_t* out = &image.rgba[static_cast<size_t>(y) * width_ * 4];
    for (int x = 0; x < width_; ++x) {
      const uint32_t p = row[x];
      const uint32_t a = p >> 24;
      const uint32_t rgb[3] = {(p >> 16) & 0xFF, (p >> 8) & 0xFF, p & 0xFF};
      for (int c = 0; c < 3; ++c) {
        out[4 * x + c] = static_cast<uint8_t>(a == 0 ? 0 : std::min<uint32_t>(255, (rgb[c] * 255 + a / 2) / a));
      }
      out[4 * x + 3] = static_cast<uint8_t>(a);
    }
  }
  return image;
}

void DrawMarkerShape(Figure& fig, int kind, double x, double y, const Rgb& colour) {
  cairo_t* cr = fig.cr();
  cairo_new_path(cr);
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
  switch (kind) {
    case kMarkerCross: {  // an X of two thick bars
      const double a = fig.S(6.5), t = fig.S(1.6);
      cairo_save(cr);
      cairo_translate(cr, x, y);
      cairo_rotate(cr, kPi / 4.0);
      const double pts[12][2] = {{-t, -a}, {t, -a}, {t, -t}, {a, -t}, {a, t},   {t, t},
                                 {t, a},   {-t, a}, {-t, t}, {-a, t}, {-a, -t}, {-t, -t}};
      cairo_move_to(cr, pts[0][0], pts[0][1]);
      for (int i = 1; i < 12; ++i) cairo_line_to(cr, pts[i][0], pts[i][1]);
      cairo_close_path(cr);
      cairo_restore(cr);
      break;
    }
    case kMarkerSquare: {
      const double h = fig.S(4.5);
      cairo_rectangle(cr, x - h, y - h, 2 * h, 2 * h);
      break;
    }
    case kMarkerDiamond: {  // hollow: the even-odd ring between two diamonds
      const double o = fig.S(10.0), i = fig.S(6.8);
      for (double r : {o, i}) {
        cairo_move_to(cr, x, y - r);
        cairo_line_to(cr, x + r, y);
        cairo_line_to(cr, x, y + r);
        cairo_line_to(cr, x - r, y);
        cairo_close_path(cr);
      }
      cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
      break;
    }
    case kMarkerCircle:
    default:
      cairo_arc(cr, x, y, fig.S(5.0), 0, 2 * kPi);
      break;
  }
  fig.SetColour(colour);
  cairo_fill_preserve(cr);
  fig.SetColour({0, 0, 0});
  cairo_set_line_width(cr, fig.S(1.2));
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_MITER);
  cairo_stroke(cr);
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_WINDING);
}

std::string FormatTick(double v, double step) {
  if (std::abs(v) < step * 1e-6) v = 0.0;
  char buf[64];
  if (step >= 1e6 || step < 1e-5) {
    std::snprintf(buf, sizeof buf, "%.4g", v);
  } else {
    const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  }
  return ReplaceMinus(buf);
}

std::string FormatDecade(int e) {
  if (e >= -3 && e <= 4) {
    std::string out = e >= 0 ? "1" : "0.";
    out.append(static_cast<size_t>(e >= 0 ? e : -e - 1), '0');
    if (e < 0) out += '1';
    return out;
  }
  static const char* kSuper[] = {"\u2070", "\u00b9", "\u00b2", "\u00b3", "\u2074",
                                 "\u2075", "\u2076", "\u2077", "\u2078", "\u2079"};
  std::string out = "10";
  if (e < 0) out += "\u207b";
  for (char c : std::to_string(std::abs(e))) out += kSuper[c - '0'];
  return out;
}

std::string FormatDecadeMultiple(int m, int e) {
  if (m == 1) return FormatDecade(e);
  if (e >= -3 && e <= 4) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", std::max(0, -e), m * std::pow(10.0, e));
    return buf;
  }
  return std::to_string(m) + "\u00d7" + FormatDecade(e);
}

namespace {

// Whether labels `spacing` pixels apart fit.
bool LabelsFit(Figure& fig, const std::vector<std::string>& labels, double spacing, bool horizontal) {
  if (labels.size() <= 1) return true;
  if (!horizontal) return spacing >= fig.S(kTickSize) * 2.0;
  double widest = 0.0;
  for (const auto& l : labels) widest = std::max(widest, fig.TextWidth(l, kTickSize));
  return spacing >= widest + fig.S(12.0);
}

}  // namespace

AxisScale LinearAxis(Figure& fig, double lo, double hi, bool pad, bool integer, double length,
                     bool horizontal) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
    lo = 0.0;
    hi = 1.0;
  }
  const double size = std::max({1.0, std::abs(lo), std::abs(hi)});
  if (hi - lo <= 1e-12 * size) {
    double d = lo != 0.0 ? 0.1 * std::abs(lo) : 1.0;
    if (integer) d = std::max(d, 1.0);
    lo -= d;
    hi += d;
  } else if (pad) {
    const double m = 0.05 * (hi - lo);
    lo -= m;
    hi += m;
  }
  AxisScale a;
  a.lo = lo;
  a.hi = hi;
  const double span = hi - lo;
  const double base = std::pow(10.0, std::floor(std::log10(span / 50.0)));
  static constexpr double kMantissa[] = {1.0, 2.0, 5.0};
  for (int i = 0; i < 60; ++i) {
    const double step = kMantissa[i % 3] * base * std::pow(10.0, i / 3);
    if (integer && step < 1.0) continue;
    const double k0 = std::ceil(lo / step - 1e-9), k1 = std::floor(hi / step + 1e-9);
    const double count = k1 - k0 + 1.0;
    if (count > 11) continue;
    std::vector<double> ticks;
    std::vector<std::string> labels;
    for (double k = k0; k <= k1; k += 1.0) {
      const double v = std::abs(k) < 0.5 ? 0.0 : k * step;
      ticks.push_back(v);
      labels.push_back(FormatTick(v, step));
    }
    a.ticks = ticks;
    a.labels = labels;
    if (count <= 2 || LabelsFit(fig, labels, step / span * std::abs(length), horizontal)) break;
  }
  return a;
}

AxisScale LogAxis(Figure& fig, double lo, double hi, double length, bool horizontal) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo <= 0.0 || hi < lo) {
    lo = 1.0;
    hi = 10.0;
  }
  const int e0 = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
  int e1 = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
  if (e1 <= e0) e1 = e0 + 1;
  AxisScale a;
  a.log = true;
  a.lo = std::pow(10.0, e0);
  a.hi = std::pow(10.0, e1);
  // Over at most two decades, 2 and 5 times each decade are labelled too
  // where they fit.
  if (e1 - e0 <= 2) {
    for (int e = e0; e <= e1; ++e) {
      for (int m : {1, 2, 5}) {
        if (e == e1 && m > 1) break;
        a.ticks.push_back(m * std::pow(10.0, e));
        a.labels.push_back(FormatDecadeMultiple(m, e));
      }
    }
    const double spacing = std::log10(2.5) / (e1 - e0) * std::abs(length);  // the closest pair, 2 and 5
    if (LabelsFit(fig, a.labels, spacing, horizontal)) return a;
  }
  for (int k = 1; k <= e1 - e0; ++k) {
    a.ticks.clear();
    a.labels.clear();
    for (int e = e0; e <= e1; ++e) {
      if ((e - e0) % k != 0) continue;
      a.ticks.push_back(std::pow(10.0, e));
      a.labels.push_back(FormatDecade(e));
    }
    if (LabelsFit(fig, a.labels, k * std::abs(length) / (e1 - e0), horizontal)) break;
  }
  return a;
}

double AxisPos(const AxisScale& a, double v, double start, double length) {
  const double t = a.log ? (std::log10(v) - std::log10(a.lo)) / (std::log10(a.hi) - std::log10(a.lo))
                         : (v - a.lo) / (a.hi - a.lo);
  return start + t * length;
}

namespace {

// Minor ticks of a log axis: 2..9 times each decade.
std::vector<double> MinorTicks(const AxisScale& a) {
  std::vector<double> out;
  if (!a.log) return out;
  for (double d = a.lo; d < a.hi * 0.999; d *= 10.0) {
    for (int m = 2; m <= 9; ++m) out.push_back(d * m);
  }
  return out;
}

}  // namespace

void DrawXAxis(Figure& fig, const Frame& f, const AxisScale& a, const std::string& label, bool grid) {
  const double bottom = f.y + f.height;
  const double hair = std::max(1.0, fig.S(0.5));
  for (double t : MinorTicks(a)) {
    const double x = std::round(AxisPos(a, t, f.x, f.width)) + 0.5;
    if (grid) fig.Line(x, f.y, x, bottom, hair, kMinorGridInk);
    fig.Line(x, bottom, x, bottom + fig.S(3), hair, kTickInk);
  }
  for (size_t i = 0; i < a.ticks.size(); ++i) {
    const double x = std::round(AxisPos(a, a.ticks[i], f.x, f.width)) + 0.5;
    if (grid) fig.Line(x, f.y, x, bottom, fig.S(1), kGridInk);
    fig.Line(x, bottom, x, bottom + fig.S(5), fig.S(1), kTickInk);
    fig.Text(a.labels[i], x, bottom + fig.S(8), kTickSize, HAlign::kCentre, VAlign::kTop, kTickInk);
  }
  fig.Text(label, f.x + f.width / 2.0, bottom + fig.S(8 + kTickSize + 9), kLabelSize, HAlign::kCentre,
           VAlign::kTop, kInk);
}

void DrawYAxis(Figure& fig, const Frame& f, const AxisScale& a, const std::string& label, bool grid,
               double label_x) {
  const double bottom = f.y + f.height;
  const double hair = std::max(1.0, fig.S(0.5));
  for (double t : MinorTicks(a)) {
    const double y = std::round(AxisPos(a, t, bottom, -f.height)) + 0.5;
    if (grid) fig.Line(f.x, y, f.x + f.width, y, hair, kMinorGridInk);
    fig.Line(f.x - fig.S(3), y, f.x, y, hair, kTickInk);
  }
  for (size_t i = 0; i < a.ticks.size(); ++i) {
    const double y = std::round(AxisPos(a, a.ticks[i], bottom, -f.height)) + 0.5;
    if (grid) fig.Line(f.x, y, f.x + f.width, y, fig.S(1), kGridInk);
    fig.Line(f.x - fig.S(5), y, f.x, y, fig.S(1), kTickInk);
    fig.Text(a.labels[i], f.x - fig.S(8), y, kTickSize, HAlign::kRight, VAlign::kMiddle, kTickInk);
  }
  fig.Text(label, label_x, f.y + f.height / 2.0, kLabelSize, HAlign::kCentre, VAlign::kTop, kInk, false,
           true);
}

namespace {

constexpr double kSampleWidth = 22.0;  // logical: a legend entry's symbol
constexpr double kSampleGap = 6.0;

void DrawSample(Figure& fig, const LegendEntry& e, double x, double cy, double size) {
  const double w = fig.S(kSampleWidth) * size / kLegendSize;
  cairo_t* cr = fig.cr();
  switch (e.kind) {
    case LegendEntry::kLine:
      fig.Line(x, cy, x + w, cy, fig.S(2.0), e.colour);
      cairo_arc(cr, x + w / 2, cy, fig.S(3.0), 0, 2 * kPi);
      fig.SetColour(e.colour);
      cairo_fill(cr);
      break;
    case LegendEntry::kPath:
      cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
      fig.SetColour({0, 0, 0});
      cairo_set_line_width(cr, fig.S(3.6));
      cairo_move_to(cr, x + fig.S(2), cy + fig.S(3));
      cairo_line_to(cr, x + w - fig.S(2), cy - fig.S(3));
      cairo_stroke_preserve(cr);
      fig.SetColour(e.colour);
      cairo_set_line_width(cr, fig.S(1.8));
      cairo_stroke(cr);
      cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
      break;
    case LegendEntry::kSwatch:
      fig.FillRect(x + w / 2 - fig.S(5), cy - fig.S(5), fig.S(10), fig.S(10), e.colour);
      fig.StrokeRect(x + w / 2 - fig.S(5), cy - fig.S(5), fig.S(10), fig.S(10), fig.S(1), kTickInk);
      break;
    case LegendEntry::kMarker:
      DrawMarkerShape(fig, e.marker, x + w / 2, cy, e.colour);
      break;
  }
}

}  // namespace

std::pair<double, double> LegendBoxSize(Figure& fig, const std::vector<LegendEntry>& entries) {
  if (entries.empty()) return {0.0, 0.0};
  double widest = 0.0;
  for (const auto& e : entries) widest = std::max(widest, fig.TextWidth(e.label, kLegendSize));
  const double w = fig.S(8 + kSampleWidth + kSampleGap) + widest + fig.S(10);
  const double h = fig.S(6) + entries.size() * fig.S(kLegendSize + 7) + fig.S(4);
  return {std::ceil(w), std::ceil(h)};
}

void DrawLegendBox(Figure& fig, const std::vector<LegendEntry>& entries, double x, double y) {
  if (entries.empty()) return;
  const auto [w, h] = LegendBoxSize(fig, entries);
  fig.FillRect(x, y, w, h, kBackground);
  fig.StrokeRect(x + 0.5, y + 0.5, w - 1, h - 1, std::max(1.0, fig.S(0.5)), {190, 190, 190});
  double cy = y + fig.S(6) + fig.S(kLegendSize + 7) / 2.0;
  for (const auto& e : entries) {
    DrawSample(fig, e, x + fig.S(8), cy, kLegendSize);
    fig.Text(e.label, x + fig.S(8 + kSampleWidth + kSampleGap), cy, kLegendSize, HAlign::kLeft,
             VAlign::kMiddle, kInk);
    cy += fig.S(kLegendSize + 7);
  }
}

void DrawLegendRow(Figure& fig, const std::vector<LegendEntry>& entries, double cx, double cy,
                   double max_width) {
  if (entries.empty()) return;
  auto total = [&](double size) {
    double w = 0.0;
    for (const auto& e : entries) {
      w += fig.S(kSampleWidth + kSampleGap) + fig.TextWidth(e.label, size) + fig.S(18);
    }
    return w - fig.S(18);
  };
  double size = kLegendSize;
  while (size > 7.0 && total(size) > max_width) size -= 0.5;
  double x = cx - total(size) / 2.0;
  for (const auto& e : entries) {
    DrawSample(fig, e, x, cy, kLegendSize);
    x += fig.S(kSampleWidth + kSampleGap);
    fig.Text(e.label, x, cy, size, HAlign::kLeft, VAlign::kMiddle, kInk);
    x += fig.TextWidth(e.label, size) + fig.S(18);
  }
}

}  // namespace vopt::plot::detail
