// The bent-tube simulation of bent_tube_sim and bent_tube_sim_mpi: a
// reaction-diffusion front (Fisher-KPP, u_t = D lap u + k u (1 - u))
// travelling along a bent tube, NaN outside the tube. A Simulation covers
// either the whole grid or one box of it (an MPI rank's) with a one-node
// halo that the caller refreshes before each step.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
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
      *s = xb_ + bend_ * M_PI / 2 + (zc_ - z);
    }
  }
  double radius() const { return radius_; }

 private:
  double yc_, radius_, bend_, xb_, zt_, zc_;
};

// Nodes [x0, x0 + nx) x [y0, y0 + ny) x [z0, z0 + nz) of the grid.
struct NodeBox {
  int x0 = 0, y0 = 0, z0 = 0, nx = 0, ny = 0, nz = 0;
  size_t count() const { return static_cast<size_t>(nx) * ny * nz; }
  bool Contains(int i, int j, int k) const {
    return i >= x0 && i < x0 + nx && j >= y0 && j < y0 + ny && k >= z0 && k < z0 + nz;
  }
};

// Fisher-KPP on the voxels inside the tube (zero-flux walls), over the
// owned box; the stored box adds the one-node halo the stencil reads.
class Simulation {
 public:
  // The grid of a size-n run: n x 0.7n x 0.85n (at least 12 a side).
  static NodeBox Grid(int n) {
    return {0, 0, 0, n, std::max(12, static_cast<int>(0.7 * n)), std::max(12, static_cast<int>(0.85 * n))};
  }

  explicit Simulation(int n) : Simulation(n, Grid(n)) {}
  Simulation(int n, const NodeBox& owned) : grid_(Grid(n)), owned_(owned) {
    const int lo[3] = {std::max(0, owned.x0 - 1), std::max(0, owned.y0 - 1), std::max(0, owned.z0 - 1)};
    const int hi[3] = {std::min(grid_.nx, owned.x0 + owned.nx + 1), std::min(grid_.ny, owned.y0 + owned.ny + 1),
                       std::min(grid_.nz, owned.z0 + owned.nz + 1)};
    stored_ = {lo[0], lo[1], lo[2], hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    const size_t count = stored_.count();
    inside_.assign(count, 0);
    along_.assign(count, 0.0f);
    u_.assign(count, 0.0f);
    v_.assign(count, 0.0f);
    wall_.assign(count, 0.0f);
    Tube tube(grid_.nx, grid_.ny, grid_.nz);
    for (int k = stored_.z0; k < stored_.z0 + stored_.nz; ++k)
      for (int j = stored_.y0; j < stored_.y0 + stored_.ny; ++j)
        for (int i = stored_.x0; i < stored_.x0 + stored_.nx; ++i) {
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
    for (int k = owned_.z0; k < owned_.z0 + owned_.nz; ++k)
      for (int j = owned_.y0; j < owned_.y0 + owned_.ny; ++j)
        for (int i = owned_.x0; i < owned_.x0 + owned_.nx; ++i) {
          const size_t id = Index(i, j, k);
          if (!inside_[id]) continue;
          const float c = u_[id];
          double lap = 0;
          const int di[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
          for (const auto& d : di) {
            const int a = i + d[0], b = j + d[1], e = k + d[2];
            if (a < 0 || b < 0 || e < 0 || a >= grid_.nx || b >= grid_.ny || e >= grid_.nz) continue;
            const size_t nb = Index(a, b, e);
            if (inside_[nb]) lap += u_[nb] - c;  // zero flux through the wall
          }
          v_[id] = static_cast<float>(c + dt * (kD * lap + kK * c * (1 - c)));
        }
    std::swap(u_, v_);
    time_ += dt;
  }

  // The field pushed, over the owned box (x fastest): the reacted fraction
  // u, modulated behind the front by a pulse travelling down the tube
  // (pulsatile flow: faster on the axis than at the wall), NaN outside the
  // tube.
  std::vector<float> Field() const {
    std::vector<float> f;
    f.reserve(owned_.count());
    for (int k = owned_.z0; k < owned_.z0 + owned_.nz; ++k)
      for (int j = owned_.y0; j < owned_.y0 + owned_.ny; ++j)
        for (int i = owned_.x0; i < owned_.x0 + owned_.nx; ++i) {
          const size_t id = Index(i, j, k);
          if (!inside_[id]) {
            f.push_back(std::nanf(""));
            continue;
          }
          const double profile = 1.0 - 0.6 * wall_[id] * wall_[id];
          const double pulse = 0.5 + 0.5 * std::sin(0.45 * along_[id] - 1.2 * time_ * profile);
          f.push_back(static_cast<float>(u_[id] * (0.45 + 0.55 * pulse)));
        }
    return f;
  }

  // The halo: u at the stored nodes outside the owned box. Halo(box) reads
  // u over a box of owned nodes; SetHalo writes a box of halo nodes.
  std::vector<float> Values(const NodeBox& b) const {
    std::vector<float> out;
    out.reserve(b.count());
    for (int k = b.z0; k < b.z0 + b.nz; ++k)
      for (int j = b.y0; j < b.y0 + b.ny; ++j)
        for (int i = b.x0; i < b.x0 + b.nx; ++i) out.push_back(u_[Index(i, j, k)]);
    return out;
  }
  void SetValues(const NodeBox& b, const std::vector<float>& values) {
    size_t at = 0;
    for (int k = b.z0; k < b.z0 + b.nz; ++k)
      for (int j = b.y0; j < b.y0 + b.ny; ++j)
        for (int i = b.x0; i < b.x0 + b.nx; ++i) u_[Index(i, j, k)] = values[at++];
  }

  int nx() const { return grid_.nx; }
  int ny() const { return grid_.ny; }
  int nz() const { return grid_.nz; }
  const NodeBox& owned() const { return owned_; }
  const NodeBox& stored() const { return stored_; }
  double time() const { return time_; }

 private:
  size_t Index(int i, int j, int k) const {
    return (i - stored_.x0) + static_cast<size_t>(stored_.nx) * ((j - stored_.y0) + static_cast<size_t>(stored_.ny) * (k - stored_.z0));
  }
  NodeBox grid_, owned_, stored_;
  std::vector<uint8_t> inside_;
  std::vector<float> along_, wall_;  // arc length, distance from the axis / radius
  std::vector<float> u_, v_;
  double time_ = 0;
};

}  // namespace vopt::examples
