// ParaView's colour-space interpolation, written from the formulas of
// vtkMath (RGB <-> HSV, RGB <-> XYZ <-> L*a*b*) and vtkColorTransferFunction
// (HSV hue wrap, Moreland's diverging Msh interpolation).
#include "io/colour_space.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>

namespace vopt::engine::colour {
namespace {

constexpr double kPi = std::numbers::pi;

// D65, 2 degree observer, as vtkMath has it.
constexpr double kRefX = 0.9505;
constexpr double kRefY = 1.000;
constexpr double kRefZ = 1.089;

std::string Lower(const std::string& s) {
  std::string out = s;
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

double SrgbToLinear(double c) {
  return c > 0.04045 ? std::pow((c + 0.055) / 1.055, 2.4) : c / 12.92;
}

double LinearToSrgb(double c) {
  return c > 0.0031308 ? 1.055 * std::pow(c, 1.0 / 2.4) - 0.055 : 12.92 * c;
}

// The L*a*b* companding function f(t) and its inverse.
double LabF(double t) { return t > 0.008856 ? std::pow(t, 1.0 / 3.0) : 7.787 * t + 16.0 / 116.0; }

double LabFInverse(double f) {
  const double cube = std::pow(f, 3);
  return cube > 0.008856 ? cube : (f - 16.0 / 116.0) / 7.787;
}

// Msh: a polar form of L*a*b* (magnitude, saturation angle, hue angle).
Rgb LabToMsh(const Rgb& lab) {
  const double m = std::sqrt(lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]);
  const double s = m > 0.001 ? std::acos(lab[0] / m) : 0.0;
  const double h = s > 0.001 ? std::atan2(lab[2], lab[1]) : 0.0;
  return {m, s, h};
}

Rgb MshToLab(const Rgb& msh) {
  return {msh[0] * std::cos(msh[1]), msh[0] * std::sin(msh[1]) * std::cos(msh[2]),
          msh[0] * std::sin(msh[1]) * std::sin(msh[2])};
}

// a1 - a2 folded into [-pi, pi].
double SignedAngleDiff(double a1, double a2) {
  double d = a1 - a2;
  if (d >= 0.0) {
    while (d >= 2.0 * kPi) d -= 2.0 * kPi;
    if (d > kPi) d = 2.0 * kPi - d;
  } else {
    while (d <= -2.0 * kPi) d += 2.0 * kPi;
    if (d < -kPi) d = d + 2.0 * kPi;
  }
  return d;
}

// A hue for an unsaturated end of magnitude unsat_m, interpolated towards
// the saturated colour msh, that keeps the perceptual change even.
double AdjustHue(const Rgb& msh, double unsat_m) {
  if (msh[0] >= unsat_m - 0.1) return msh[2];
  const double spin =
      msh[1] * std::sqrt(unsat_m * unsat_m - msh[0] * msh[0]) / (msh[0] * std::sin(msh[1]));
  return msh[2] > -0.3 * kPi ? msh[2] + spin : msh[2] - spin;
}

Rgb Lerp(double s, const Rgb& a, const Rgb& b) {
  return {(1 - s) * a[0] + s * b[0], (1 - s) * a[1] + s * b[1], (1 - s) * a[2] + s * b[2]};
}

}  // namespace

std::optional<Space> ParseSpace(const std::string& name) {
  const std::string n = Lower(name);
  if (n == "rgb") return Space::kRgb;
  if (n == "hsv") return Space::kHsv;
  if (n == "lab" || n == "cielab") return Space::kLab;
  if (n == "diverging") return Space::kDiverging;
  if (n == "step") return Space::kStep;
  return std::nullopt;
}

const char* SpaceName(Space s) {
  switch (s) {
    case Space::kRgb: return "RGB";
    case Space::kHsv: return "HSV";
    case Space::kLab: return "Lab";
    case Space::kDiverging: return "Diverging";
    case Space::kStep: return "Step";
  }
  return "RGB";
}

Rgb RgbToHsv(const Rgb& rgb) {
  const double r = rgb[0], g = rgb[1], b = rgb[2];
  // vtkMath's order of comparisons, so ties pick the same branch.
  double cmax = r, cmin = r;
  if (g > cmax) {
    cmax = g;
  } else if (g < cmin) {
    cmin = g;
  }
  if (b > cmax) {
    cmax = b;
  } else if (b < cmin) {
    cmin = b;
  }
  const double v = cmax;
  const double s = v > 0.0 ? (cmax - cmin) / cmax : 0.0;
  double h = 0.0;
  if (s > 0.0) {
    const double range = cmax - cmin;
    if (r == cmax) {
      h = (1.0 / 6.0) * (g - b) / range;
    } else if (g == cmax) {
      h = 1.0 / 3.0 + (1.0 / 6.0) * (b - r) / range;
    } else {
      h = 2.0 / 3.0 + (1.0 / 6.0) * (r - g) / range;
    }
    if (h < 0.0) h += 1.0;
  }
  return {h, s, v};
}

Rgb HsvToRgb(const Rgb& hsv) {
  const double h = hsv[0], s = hsv[1], v = hsv[2];
  constexpr double kSixth = 1.0 / 6.0, kThird = 1.0 / 3.0, kTwoThirds = 2.0 / 3.0,
                   kFiveSixths = 5.0 / 6.0;
  double r, g, b;
  if (h > kSixth && h <= kThird) {
    g = 1.0, r = (kThird - h) / kSixth, b = 0.0;
  } else if (h > kThird && h <= 0.5) {
    g = 1.0, b = (h - kThird) / kSixth, r = 0.0;
  } else if (h > 0.5 && h <= kTwoThirds) {
    b = 1.0, g = (kTwoThirds - h) / kSixth, r = 0.0;
  } else if (h > kTwoThirds && h <= kFiveSixths) {
    b = 1.0, r = (h - kTwoThirds) / kSixth, g = 0.0;
  } else if (h > kFiveSixths && h <= 1.0) {
    r = 1.0, b = (1.0 - h) / kSixth, g = 0.0;
  } else {
    r = 1.0, g = h / kSixth, b = 0.0;
  }
  return {(s * r + (1.0 - s)) * v, (s * g + (1.0 - s)) * v, (s * b + (1.0 - s)) * v};
}

Rgb RgbToLab(const Rgb& rgb) {
  const double r = SrgbToLinear(rgb[0]), g = SrgbToLinear(rgb[1]), b = SrgbToLinear(rgb[2]);
  const double x = r * 0.4124 + g * 0.3576 + b * 0.1805;
  const double y = r * 0.2126 + g * 0.7152 + b * 0.0722;
  const double z = r * 0.0193 + g * 0.1192 + b * 0.9505;
  const double fx = LabF(x / kRefX), fy = LabF(y / kRefY), fz = LabF(z / kRefZ);
  return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

Rgb LabToRgb(const Rgb& lab) {
  const double fy = (lab[0] + 16.0) / 116.0;
  const double fx = lab[1] / 500.0 + fy;
  const double fz = fy - lab[2] / 200.0;
  const double x = kRefX * LabFInverse(fx);
  const double y = kRefY * LabFInverse(fy);
  const double z = kRefZ * LabFInverse(fz);
  Rgb rgb = {LinearToSrgb(x * 3.2406 + y * -1.5372 + z * -0.4986),
             LinearToSrgb(x * -0.9689 + y * 1.8758 + z * 0.0415),
             LinearToSrgb(x * 0.0557 + y * -0.2040 + z * 1.0570)};
  // Out of gamut: scale down by the largest channel, clip negatives.
  const double top = std::max({rgb[0], rgb[1], rgb[2]});
  if (top > 1.0) {
    for (double& c : rgb) c /= top;
  }
  for (double& c : rgb) c = std::max(c, 0.0);
  return rgb;
}

Rgb InterpolateDiverging(double s, const Rgb& rgb1, const Rgb& rgb2) {
  Rgb msh1 = LabToMsh(RgbToLab(rgb1));
  Rgb msh2 = LabToMsh(RgbToLab(rgb2));
  // Two distinct saturated ends: white in between (one end becomes white
  // and s is rescaled to the half that holds it).
  if (msh1[1] > 0.05 && msh2[1] > 0.05 &&
      std::abs(SignedAngleDiff(msh1[2], msh2[2])) > 0.33 * kPi) {
    const double m_mid = std::max({msh1[0], msh2[0], 88.0});
    if (s < 0.5) {
      msh2 = {m_mid, 0.0, 0.0};
      s = 2.0 * s;
    } else {
      msh1 = {m_mid, 0.0, 0.0};
      s = 2.0 * s - 1.0;
    }
  }
  // An unsaturated end has no meaningful hue: borrow a spun one.
  if (msh1[1] < 0.05 && msh2[1] > 0.05) {
    msh1[2] = AdjustHue(msh2, msh1[0]);
  } else if (msh2[1] < 0.05 && msh1[1] > 0.05) {
    msh2[2] = AdjustHue(msh1, msh2[0]);
  }
  const Rgb msh = {(1 - s) * msh1[0] + s * msh2[0], (1 - s) * msh1[1] + s * msh2[1],
                   msh1[2] + s * SignedAngleDiff(msh2[2], msh1[2])};
  return LabToRgb(MshToLab(msh));
}

Rgb Interpolate(Space space, bool hsv_wrap, double s, const Rgb& rgb1, const Rgb& rgb2) {
  switch (space) {
    case Space::kRgb:
      return Lerp(s, rgb1, rgb2);
    case Space::kStep:
      return rgb2;
    case Space::kHsv: {
      Rgb hsv1 = RgbToHsv(rgb1);
      Rgb hsv2 = RgbToHsv(rgb2);
      if (hsv_wrap && std::abs(hsv1[0] - hsv2[0]) > 0.5) {
        (hsv1[0] > hsv2[0] ? hsv1[0] : hsv2[0]) -= 1.0;
      }
      Rgb hsv = Lerp(s, hsv1, hsv2);
      if (hsv[0] < 0.0) hsv[0] += 1.0;
      return HsvToRgb(hsv);
    }
    case Space::kLab:
      return LabToRgb(Lerp(s, RgbToLab(rgb1), RgbToLab(rgb2)));
    case Space::kDiverging:
      return InterpolateDiverging(s, rgb1, rgb2);
  }
  return Lerp(s, rgb1, rgb2);
}

Rgb ColourAt(const std::vector<Node>& nodes, Space space, bool hsv_wrap, double x) {
  if (x > nodes.back().x) return nodes.back().rgb;
  if (x <= nodes.front().x) return nodes.front().rgb;
  // The first node at or beyond x; the one before it is below x.
  const auto it = std::lower_bound(nodes.begin(), nodes.end(), x,
                                   [](const Node& n, double v) { return n.x < v; });
  const Node& b = *it;
  const Node& a = *(it - 1);
  const double s = b.x != a.x ? (x - a.x) / (b.x - a.x) : 0.0;
  Rgb rgb = Interpolate(space, hsv_wrap, s, a.rgb, b.rgb);
  for (double& c : rgb) c = std::clamp(c, 0.0, 1.0);
  return rgb;
}

}  // namespace vopt::engine::colour
