#include "gpu_cases.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "bent_tube.h"
#include "study_util.h"
#include "test_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

namespace vopt::study {
namespace {

TransferFunction Build(const engine::TransferFunctionSpec& spec, const std::string& what) {
  return Take(engine::BuildTransferFunction(spec), what);
}

// Node (i, j, k) of an n^3 box at (i, j, k) / (n - 1).
double Node(int i, int n) { return n > 1 ? double(i) / (n - 1) : 0.0; }

// Adds h * exp(-|p - c|^2 / (2 r^2)) over the box: separable, one table per axis.
void AddBlob(Volume* v, double cx, double cy, double cz, double r, double h) {
  const int n = v->nx;
  std::vector<double> gx(n), gy(n), gz(n);
  for (int i = 0; i < n; ++i) {
    const double x = Node(i, n);
    gx[i] = std::exp(-(x - cx) * (x - cx) / (2 * r * r));
    gy[i] = std::exp(-(x - cy) * (x - cy) / (2 * r * r));
    gz[i] = std::exp(-(x - cz) * (x - cz) / (2 * r * r));
  }
  size_t id = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j) {
      const double yz = h * gy[j] * gz[k];
      for (int i = 0; i < n; ++i) v->data[id++] += static_cast<float>(yz * gx[i]);
    }
}

Volume Empty(int n) {
  Volume v;
  v.nx = v.ny = v.nz = n;
  v.data.assign(v.voxel_count(), 0.0f);
  return v;
}

void AddRandomBlobs(Volume* v, std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> c(0.2, 0.8), r(0.04, 0.14), h(0.3, 1.0);
  for (int b = 0; b < count; ++b) {
    const double x = c(rng), y = c(rng), z = c(rng), rr = r(rng), hh = h(rng);
    AddBlob(v, x, y, z, rr, hh);
  }
}

}  // namespace

int CaseSet::case_count() const {
  int n = 0;
  for (const auto& g : groups) n += static_cast<int>(g.sizes.size());
  return n;
}

Volume ResampleNodeAligned(const Volume& in, int n) {
  Volume v = in;
  v.sx = v.sy = v.sz = 1.0f;
  // One axis at a time: dims d (x fastest), axis a resized to n.
  for (int a = 0; a < 3; ++a) {
    const int d[3] = {v.nx, v.ny, v.nz};
    const int m = d[a];
    int e[3] = {d[0], d[1], d[2]};
    e[a] = n;
    std::vector<int> i0(n);
    std::vector<float> w(n);
    for (int t = 0; t < n; ++t) {
      const double x = n > 1 ? double(t) * (m - 1) / (n - 1) : 0.0;
      i0[t] = std::max(0, std::min(static_cast<int>(std::floor(x)), m - 2));
      w[t] = static_cast<float>(x - i0[t]);
    }
    const size_t stride = a == 0 ? 1 : a == 1 ? static_cast<size_t>(d[0]) : static_cast<size_t>(d[0]) * d[1];
    std::vector<float> out(static_cast<size_t>(e[0]) * e[1] * e[2]);
    for (int k = 0; k < e[2]; ++k)
      for (int j = 0; j < e[1]; ++j)
        for (int i = 0; i < e[0]; ++i) {
          const int c[3] = {i, j, k};
          const int t = c[a];
          int src[3] = {i, j, k};
          src[a] = m > 1 ? i0[t] : 0;
          const size_t s0 = src[0] + static_cast<size_t>(d[0]) * (src[1] + static_cast<size_t>(d[1]) * src[2]);
          const float lo = v.data[s0], hi = m > 1 ? v.data[s0 + stride] : lo;
          out[i + static_cast<size_t>(e[0]) * (j + static_cast<size_t>(e[1]) * k)] = lo * (1 - w[t]) + hi * w[t];
        }
    v.data = std::move(out);
    v.nx = e[0];
    v.ny = e[1];
    v.nz = e[2];
  }
  return v;
}

Volume RandomBlobs(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Volume v = Empty(n);
  AddRandomBlobs(&v, rng, 6 + static_cast<int>(rng() % 5));
  return v;
}

Volume RandomShells(int n, uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x5be11ULL);
  Volume v = Empty(n);
  AddRandomBlobs(&v, rng, 4 + static_cast<int>(rng() % 3));
  // Thin spherical shells h * exp(-(d - R)^2 / (2 w^2)), w at least ~1 voxel.
  std::uniform_real_distribution<double> c(0.3, 0.7), rad(0.15, 0.3), h(0.5, 1.0);
  const int shells = 2 + static_cast<int>(rng() % 2);
  const double w = std::max(0.006, 1.0 / std::max(1, n - 1));
  for (int s = 0; s < shells; ++s) {
    const double cx = c(rng), cy = c(rng), cz = c(rng), R = rad(rng), hh = h(rng);
    size_t id = 0;
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i, ++id) {
          const double dx = Node(i, n) - cx, dy = Node(j, n) - cy, dz = Node(k, n) - cz;
          const double e = std::sqrt(dx * dx + dy * dy + dz * dz) - R;
          if (std::abs(e) < 5 * w) v.data[id] += static_cast<float>(hh * std::exp(-e * e / (2 * w * w)));
        }
  }
  std::uniform_real_distribution<float> noise(-0.08f, 0.08f);
  for (float& x : v.data) x += noise(rng);
  return v;
}

Volume BentTubeFrame(int n, int steps) {
  examples::Simulation sim(n);
  for (int s = 0; s < steps; ++s) sim.Step(0.12);
  Volume v;
  v.nx = sim.nx();
  v.ny = sim.ny();
  v.nz = sim.nz();
  v.data = sim.Field();
  return v;
}

TransferFunction ParaviewRamp() {
  // ParaView's default: "Cool to Warm" colours, opacity a linear ramp 0 -> 1.
  engine::TransferFunctionSpec s;
  s.points = {{0.0, {0.231, 0.299, 0.754, 0.0}}, {0.5, {0.865, 0.865, 0.865, 0.5}}, {1.0, {0.706, 0.016, 0.150, 1.0}}};
  return Build(s, "paraview ramp");
}

TransferFunction NarrowPeak() {
  // Opaque only within +-0.06 of the middle value (an isosurface-like shell),
  // its colour changing across the peak.
  engine::TransferFunctionSpec s;
  s.points = {{0.0, {0, 0, 0, 0}},           {0.44, {0.2, 0.4, 1.0, 0.0}}, {0.5, {1.0, 0.85, 0.2, 0.9}},
              {0.56, {1.0, 0.2, 0.1, 0.0}},  {1.0, {0, 0, 0, 0}}};
  return Build(s, "narrow peak");
}

CaseSet Issue12Cases(bool quick) {
  CaseSet set;
  const int up = quick ? 32 : 256;
  const std::string tag = " up" + std::to_string(up), side = " " + std::to_string(up) + "^3";
  for (const char* f : {"ironprot", "neghip", "hydrogen"}) {
    const std::string file = std::string(f) + ".nrrd";
    set.volumes.push_back({f + tag, [file, up] {
                             return ResampleNodeAligned(Take(engine::ReadVolume(testing::DataPath(file)), file), up);
                           }});
  }
  set.volumes.push_back({"ironprot native", [] { return Take(engine::ReadVolume(testing::DataPath("ironprot.nrrd")), "ironprot"); }});
  // The example simulation's scene settings (bent_tube_sim.cc).
  auto tube = [](ViewConfig* c) {
    c->camera.distance = 2.8;
    c->metric.nan_policy = NanPolicy::kEmpty;
    c->metric.fixed_range = true;
    c->metric.range_lo = 0.0;
    c->metric.range_hi = 1.0;
    c->metric.value_bins = 128;
  };
  const int tube_n = quick ? 32 : 56;  // the example's grid: 56 x 39 x 47
  for (int steps : quick ? std::vector<int>{80} : std::vector<int>{80, 200, 360}) {
    set.volumes.push_back({"bent tube step " + std::to_string(steps), [tube_n, steps] { return BentTubeFrame(tube_n, steps); },
                           NanPolicy::kEmpty, tube});
  }
  for (uint64_t seed : quick ? std::vector<uint64_t>{1} : std::vector<uint64_t>{1, 2}) {
    set.volumes.push_back({"blobs seed " + std::to_string(seed) + side, [up, seed] { return RandomBlobs(up, seed); }});
  }
  for (uint64_t seed : quick ? std::vector<uint64_t>{1} : std::vector<uint64_t>{1, 2}) {
    set.volumes.push_back({"shells seed " + std::to_string(seed) + side, [up, seed] { return RandomShells(up, seed); }});
  }
  const auto rainbow = Take(engine::ReadTransferFunction(testing::DataPath("tf_rainbow.json")), "tf_rainbow.json");
  set.tfs = {{"tf_rainbow", Build(rainbow, "tf_rainbow")}, {"paraview ramp", ParaviewRamp()}, {"narrow peak", NarrowPeak()}};
  const std::vector<int> sizes = quick ? std::vector<int>{32, 48} : std::vector<int>{256, 512};
  for (int v = 0; v < static_cast<int>(set.volumes.size()); ++v)
    for (int t = 0; t < static_cast<int>(set.tfs.size()); ++t) set.groups.push_back({v, t, sizes});
  return set;
}

void SelectCases(CaseSet* set, const std::string& volumes, const std::string& sizes, int shard, int shards) {
  auto listed = [](const std::string& list, auto match) {
    std::stringstream names(list);
    for (std::string n; std::getline(names, n, ',');) {
      if (match(n)) return true;
    }
    return list.empty();
  };
  std::vector<CaseGroup> kept;
  for (CaseGroup g : set->groups) {
    const std::string& name = set->volumes[g.volume].name;
    if (!listed(volumes, [&](const std::string& n) { return name.find(n) != std::string::npos; })) continue;
    std::erase_if(g.sizes, [&](int s) { return !listed(sizes, [&](const std::string& n) { return std::stoi(n) == s; }); });
    if (!g.sizes.empty()) kept.push_back(g);
  }
  set->groups.clear();
  for (size_t g = 0; g < kept.size(); ++g) {
    if (static_cast<int>(g % shards) == shard - 1) set->groups.push_back(kept[g]);
  }
}

bool ParseShard(const std::string& text, int* shard, int* shards) {
  const auto slash = text.find('/');
  if (slash == std::string::npos) return false;
  try {
    *shard = std::stoi(text.substr(0, slash));
    *shards = std::stoi(text.substr(slash + 1));
  } catch (...) {
    return false;
  }
  return *shards >= 1 && *shard >= 1 && *shard <= *shards;
}

void SettingErrorRef::See(double mi) {
  best = std::max(best, mi);
  max = std::max(max, mi);
  min = std::min(min, mi);
}

double SettingErrorRef::Error(double mi) const {
  const double range = max - min;
  return range > 0 ? (best - mi) / range : (best > mi ? INFINITY : 0.0);
}

}  // namespace vopt::study
