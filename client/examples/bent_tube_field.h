// The bent-tube field of the example simulation (bent_tube_sim.cc): a
// Fisher-KPP reaction-diffusion front (u_t = D lap u + k u (1 - u))
// travelling along a bent tube, NaN outside it. Header-only so the accuracy
// study (tests/bench/accuracy) renders the same frames.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

namespace vopt::examples {

// The tube: a straight inlet leg along +x, a quarter-torus bend, and an
// outlet leg along -z, all inside the box (margin: the tube radius + 2).
class Tube {
 public:
  Tube(int nx, int ny, int nz) : yc_(0.5 * (ny - 1)) {
    radius_ = 0.22 * ny;
    const double margin = radius_ + 2;
    bend_ = 0.42 * std::min(nx, nz);
    xb_ = nx - 1 - margin - bend_;  // where the bend starts
    zt_ = nz - 1 - margin;          // the inlet leg's z
    zc_ = zt_ - bend_;              // the bend's centre is (xb_, zc_)
  }
  // Distance from the centreline and the arc length along it (0 at the
  // inlet), in voxels.
  void Locate(double x, double y, double z, double* dist, double* s) const {
    const double dx = x - xb_, dz = z - zc_;
    if (dx <= 0 && dz >= 0) {  // inlet leg
      *dist = std::hypot(z - zt_, y - yc_);
      *s = x;
    } else if (dz >= 0) {  // the bend
      *dist = std::hypot(std::hypot(dx, dz) - bend_, y - yc_);
      *s = xb_ + bend_ * std::atan2(dx, dz);
    } else {  // outlet leg
      *dist = std::hypot(x - (xb_ + bend_), y - yc_);
      *s = xb_ + bend_ * std::numbers::pi / 2 + (zc_ - z);
    }
  }
  double radius() const { return radius_; }

 private:
  double yc_, radius_, bend_, xb_, zt_, zc_;
};

// Fisher-KPP on the voxels inside the tube (zero-flux walls).
class Simulation {
 public:
  explicit Simulation(int n) : nx_(n), ny_(std::max(12, static_cast<int>(0.7 * n))), nz_(std::max(12, static_cast<int>(0.85 * n))) {
    const size_t count = static_cast<size_t>(nx_) * ny_ * nz_;
    inside_.assign(count, 0);
    along_.assign(count, 0.0f);
    u_.assign(count, 0.0f);
    v_.assign(count, 0.0f);
    wall_.assign(count, 0.0f);
    Tube tube(nx_, ny_, nz_);
    for (int k = 0; k < nz_; ++k)
      for (int j = 0; j < ny_; ++j)
        for (int i = 0; i < nx_; ++i) {
          double d, s;
          tube.Locate(i, j, k, &d, &s);
          const size_t id = Index(i, j, k);
          if (d <= tube.radius()) {
            inside_[id] = 1;
            along_[id] = static_cast<float>(s);
            wall_[id] = static_cast<float>(d / tube.radius());
            u_[id] = s < 6 ? 1.0f : 0.0f;  // the front starts at the inlet
          }
        }
  }

  void Step(double dt) {
    constexpr double kD = 1.0, kK = 0.6;
    for (int k = 0; k < nz_; ++k)
      for (int j = 0; j < ny_; ++j)
        for (int i = 0; i < nx_; ++i) {
          const size_t id = Index(i, j, k);
          if (!inside_[id]) continue;
          const float c = u_[id];
          double lap = 0;
          const int di[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
          for (const auto& d : di) {
            const int a = i + d[0], b = j + d[1], e = k + d[2];
            if (a < 0 || b < 0 || e < 0 || a >= nx_ || b >= ny_ || e >= nz_) continue;
            const size_t nb = Index(a, b, e);
            if (inside_[nb]) lap += u_[nb] - c;  // zero flux through the wall
          }
          v_[id] = static_cast<float>(c + dt * (kD * lap + kK * c * (1 - c)));
        }
    std::swap(u_, v_);
    time_ += dt;
  }

  // The field pushed: the reacted fraction u, modulated behind the front by
  // a pulse travelling down the tube (pulsatile flow: faster on the axis than
  // at the wall), NaN outside the tube.
  std::vector<float> Field() const {
    std::vector<float> f(u_.size());
    for (size_t id = 0; id < u_.size(); ++id) {
      if (!inside_[id]) {
        f[id] = std::nanf("");
        continue;
      }
      const double profile = 1.0 - 0.6 * wall_[id] * wall_[id];
      const double pulse = 0.5 + 0.5 * std::sin(0.45 * along_[id] - 1.2 * time_ * profile);
      f[id] = static_cast<float>(u_[id] * (0.45 + 0.55 * pulse));
    }
    return f;
  }

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }
  double time() const { return time_; }

 private:
  size_t Index(int i, int j, int k) const { return i + static_cast<size_t>(nx_) * (j + static_cast<size_t>(ny_) * k); }
  int nx_, ny_, nz_;
  std::vector<uint8_t> inside_;
  std::vector<float> along_, wall_;  // arc length, distance from the axis / radius
  std::vector<float> u_, v_;
  double time_ = 0;
};

}  // namespace vopt::examples
