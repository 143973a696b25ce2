// Stability benchmark: how much of the best view is the sampling grid's
// rather than the data's, for each combination of MetricOptions::binning
// (nearest, linear) and MetricOptions::sample_offset (centre, r2)
// (docs/spec.md §3, §4) at each image size, on the shared volumes, synthetic
// fields and rotated copies (tests/bench/stability_volumes.h). Per row:
//  - axis spike: at each of the six axis views, MI minus the mean of 8
//    views on a 1 deg ring around it, as a fraction of the range (max - min)
//    of the row's views (a G(36,18) map, the axis and ring views, the
//    search's and the moves below; max and mean over the six axes);
//  - roughness: at the best view of the engine's default search (as the
//    server runs it: DefaultSearch, ForImage), the mean |MI change| and the
//    largest drop under 0.1 and 0.5 deg moves in 8 directions, as fractions
//    of the same range;
//  - rotation (rotated copies only): the original's best view turned by
//    40 deg about +y (theta + 40 deg) against the rotated volume's best view:
//    their great-circle angle, the difference of the two best MIs, and the
//    rotated volume's loss at the predicted pose (best MI minus MI there),
//    fractions of the rotated volume's range.
// A markdown table on stdout (one row per volume x combo x size, printed as
// it is measured), the summary per combo x size, and optionally a CSV.
//
//   stability_bench [--engine cpu|cuda] [--sizes 64,128,256,512]
//                   [--volumes twoblob,shells,...] [--csv FILE] [--quick]
//                   [--map 36x18]
// --quick: sizes 64,128, volumes twoblob,twoblob_rot40,tilted and a G(18,9)
// map (about 75 s on 2 CPU cores; options after it override it). --volumes picks by name (a rotated
// copy's original is searched too, for its reference pose, when not listed).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "stability.h"
#include "stability_volumes.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/view_sets.h"

using namespace vopt;
using namespace vopt::engine;
using bench::kDeg;

namespace {

constexpr double kRotationDeg = 40.0;
const double kJitterDeg[] = {0.1, 0.5};

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "stability_bench: %s\n", what.c_str());
  std::exit(1);
}
template <class T>
T Take(StatusOr<T> r, const std::string& what) {
  if (!r.ok()) Die(what + ": " + r.status().ToString());
  return std::move(r).value();
}

struct VolumeCase {
  std::string name;
  bool aligned;           // its structure lies along the grid's axes/planes
  std::string rotated_of;  // for a rotated copy: the original's name
  std::function<Volume()> make;
};

Volume Shared(const std::string& file) { return Take(ReadVolume(testing::DataPath(file)), file); }

std::vector<VolumeCase> AllVolumes() {
  // A rotated copy follows its original (whose best pose it needs).
  return {
      {"ironprot", true, "", [] { return Shared("ironprot.nrrd"); }},
      {"neghip", true, "", [] { return Shared("neghip.nrrd"); }},
      {"hydrogen", true, "", [] { return Shared("hydrogen.nrrd"); }},
      {"hydrogen_rot40", false, "hydrogen", [] { return bench::RotateAboutY(Shared("hydrogen.nrrd"), kRotationDeg); }},
      {"twoblob", true, "", [] { return bench::RigidTwoBlobs(64); }},
      {"twoblob_rot40", false, "twoblob", [] { return bench::RotateAboutY(bench::RigidTwoBlobs(64), kRotationDeg); }},
      {"twoblob_offc", true, "", [] { return bench::RigidTwoBlobsOffCentre(64); }},
      {"twoblob_bg", true, "", [] { return bench::TwoBlobsBackground(64); }},
      {"torus", true, "", [] { return bench::Torus(64); }},
      {"shells", false, "", [] { return bench::Shells(64); }},
      {"tilted", false, "", [] { return bench::Tilted(64); }},
  };
}

struct Combo {
  Binning binning;
  SampleOffset offset;
};
const Combo kCombos[] = {{Binning::kNearest, SampleOffset::kCentre},
                         {Binning::kNearest, SampleOffset::kR2},
                         {Binning::kLinear, SampleOffset::kCentre},
                         {Binning::kLinear, SampleOffset::kR2}};

struct Options {
  EngineKind engine = EngineKind::kCpu;
  std::vector<int> sizes = {64, 128, 256, 512};
  std::vector<std::string> volumes;  // empty: all
  std::string csv;
  int map_theta = 36, map_phi = 18;
};

struct Row {
  std::string volume;
  bool aligned = false, rotated = false;
  Combo combo{};
  int size = 0;
  double range = 0, map_range = 0, spike_max = 0, spike_mean = 0;  // map_range: map + axis probe only
  int spike_axis = 0;              // index into bench::AxisViews() of the max
  bench::Roughness rough[2];       // at kJitterDeg
  Pose best;
  double best_mi = 0;
  int evaluations = 0;
  double rot_err_deg = NAN, rot_dmi = NAN, rot_pred_loss = NAN;
  double seconds = 0;
};

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');)
    if (!x.empty()) out.push_back(x);
  return out;
}

[[noreturn]] void Usage(const std::string& why) {
  std::fprintf(stderr,
               "stability_bench: %s\nusage: stability_bench [--engine cpu|cuda] [--sizes 64,128,256,512] "
               "[--volumes a,b] [--csv FILE] [--quick] [--map 36x18]\n",
               why.c_str());
  std::exit(2);
}

Options ParseArgs(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) Usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--quick") {
      o.sizes = {64, 128};
      o.volumes = {"twoblob", "twoblob_rot40", "tilted"};
      o.map_theta = 18;
      o.map_phi = 9;
    } else if (a == "--engine") {
      o.engine = Take(ParseEngineKind(value()), "--engine");
    } else if (a == "--sizes") {
      o.sizes.clear();
      for (const auto& s : Split(value())) {
        const int n = std::atoi(s.c_str());
        if (n < 1 || n > 16384) Usage("--sizes: '" + s + "' is not an image size");
        o.sizes.push_back(n);
      }
    } else if (a == "--volumes") {
      o.volumes = Split(value());
    } else if (a == "--csv") {
      o.csv = value();
    } else if (a == "--map") {
      const std::string m = value();
      if (std::sscanf(m.c_str(), "%dx%d", &o.map_theta, &o.map_phi) != 2 || o.map_theta < 2 || o.map_phi < 2)
        Usage("--map: '" + m + "' is not NxM");
    } else {
      Usage("unknown argument " + a);
    }
  }
  const auto all = AllVolumes();
  for (const auto& v : o.volumes) {
    bool known = false;
    for (const auto& c : all) known = known || c.name == v;
    if (!known) Usage("--volumes: unknown volume '" + v + "'");
  }
  return o;
}

ViewConfig ConfigFor(const Combo& combo, int size) {
  ViewConfig c;
  c.camera.width = c.camera.height = size;
  c.tf = Take(BuildTransferFunction(DefaultTransferFunctionSpec()), "default TF");
  c.metric.binning = combo.binning;
  c.metric.sample_offset = combo.offset;
  return c;
}

std::vector<double> Mi(Engine& e, const ResidentVolume& v, const ViewConfig& c, std::span<const Pose> poses) {
  const auto rs = Take(e.EvaluateViews(v, c, poses), "evaluate");
  std::vector<double> out;
  for (const auto& r : rs) out.push_back(r.mi.mi_bits);
  return out;
}

// The engine's default search as the server runs it (ForImage: a scan of at
// least the query's size runs at the query's).
BestViewResult Search(Engine& e, const ResidentVolume& v, const ViewConfig& c) {
  const OptimiserOptions o = ForImage(DefaultSearch(e.kind()), c.camera.width, c.camera.height);
  const ViewConfig scan_c = ScanConfig(c, o);
  BatchEvaluator eval = [&](std::span<const Pose> ps) { return e.EvaluateViews(v, c, ps); };
  BatchEvaluator scan = [&](std::span<const Pose> ps) { return e.EvaluateViews(v, scan_c, ps); };
  return Take(FindBestView(eval, o, scan), "best view");
}

// The spikes of the axis probe (after the map in `mi`) as fractions of
// r.range: their max (and which axis) and mean.
void SetSpikes(std::span<const double> probe_mi, Row* r) {
  const auto spikes = bench::Spikes(probe_mi, r->range);
  for (size_t a = 0; a < spikes.size(); ++a) {
    if (spikes[a] > spikes[r->spike_axis]) r->spike_axis = static_cast<int>(a);
    r->spike_mean += spikes[a] / spikes.size();
  }
  r->spike_max = spikes[r->spike_axis];
}

// One row: the map and axis probe in one batch, the search, then the
// jitter probe (and the predicted pose of a rotated copy) in one batch. The
// range is max - min over the map, the axis probe, the search's views at
// the query's size and the jitter probe: the search finds narrow peaks
// (ridges, spikes) the map steps over, and a fraction of a range that
// missed them could exceed 1.
Row Measure(Engine& e, const ResidentVolume& v, const VolumeCase& vc, const Combo& combo, int size,
            const Options& o, const Pose* original_best, double original_best_mi) {
  const auto t0 = std::chrono::steady_clock::now();
  const ViewConfig c = ConfigFor(combo, size);
  Row r;
  r.volume = vc.name;
  r.aligned = vc.aligned;
  r.rotated = original_best != nullptr;
  r.combo = combo;
  r.size = size;
  std::vector<Pose> views = GridViews(o.map_theta, o.map_phi);
  const size_t map_n = views.size();
  const auto probe = bench::AxisProbe();
  views.insert(views.end(), probe.begin(), probe.end());
  std::vector<double> mi = Mi(e, v, c, views);
  r.map_range = bench::RangeOf(mi);

  const BestViewResult best = Search(e, v, c);
  r.best = best.pose;
  r.best_mi = best.best.mi.mi_bits;
  r.evaluations = best.evaluations;
  std::vector<Pose> around = bench::JitterProbe(best.pose, kJitterDeg);
  Pose predicted{};
  if (original_best != nullptr) {
    predicted = CanonicalPose({original_best->theta + kRotationDeg * kDeg, original_best->phi});
    around.push_back(predicted);
  }
  const std::vector<double> moved = Mi(e, v, c, around);
  std::vector<double> all = mi;
  all.insert(all.end(), moved.begin(), moved.end());
  for (size_t i = 0; i < best.views.size(); ++i)
    if (best.start_of_view[i] != -2) all.push_back(best.views[i].mi.mi_bits);
  r.range = bench::RangeOf(all);
  SetSpikes(std::span<const double>(mi).subspan(map_n), &r);
  const auto rough = bench::RoughnessAt(r.best_mi, std::span(moved).first(2 * bench::kRingViews), r.range);
  r.rough[0] = rough[0];
  r.rough[1] = rough[1];
  if (original_best != nullptr) {
    r.rot_err_deg = GreatCircleAngle(predicted, best.pose) / kDeg;
    r.rot_dmi = (r.best_mi - original_best_mi) / r.range;
    r.rot_pred_loss = (r.best_mi - moved.back()) / r.range;
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

std::string Pct(double f, int decimals = 2) {
  if (std::isnan(f)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f%%", decimals, 100 * f);
  return b;
}

const char* kTableHeader =
    "| volume | aligned | binning | offset | image | estimator | range (map) bits | spike max (axis) | spike max bits | spike mean | "
    "rough 0.1° | drop 0.1° | rough 0.5° | drop 0.5° | best θ°, φ° | best MI | evals | rot err ° | rot ΔMI | "
    "rot pred loss | s |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
const char* kAxisNames[] = {"+z", "+x", "-z", "-x", "+y", "-y"};

std::string EstimatorOf(const Combo& combo) {
  MetricOptions m;
  m.binning = combo.binning;
  return ToString(EffectiveEstimator(m));
}

void PrintRow(const Row& r) {
  char rot[32] = "–";
  if (!std::isnan(r.rot_err_deg)) std::snprintf(rot, sizeof rot, "%.1f", r.rot_err_deg);
  std::printf("| %s | %s | %s | %s | %d² | %s | %.3f (%.3f) | %s (%s) | %.4f | %s | %s | %s | %s | %s | %.1f, %.1f | %.4f | %d | %s | %s | %s | %.1f |\n",
              r.volume.c_str(), r.aligned ? "yes" : "no", ToString(r.combo.binning), ToString(r.combo.offset), r.size,
              EstimatorOf(r.combo).c_str(), r.range, r.map_range, Pct(r.spike_max).c_str(), kAxisNames[r.spike_axis],
              r.spike_max * r.range, Pct(r.spike_mean).c_str(), Pct(r.rough[0].mean_abs).c_str(), Pct(r.rough[0].max_drop).c_str(),
              Pct(r.rough[1].mean_abs).c_str(), Pct(r.rough[1].max_drop).c_str(), r.best.theta / kDeg,
              r.best.phi / kDeg, r.best_mi, r.evaluations, rot, Pct(r.rot_dmi).c_str(), Pct(r.rot_pred_loss).c_str(),
              r.seconds);
  std::fflush(stdout);
}

void WriteCsv(const std::string& path, const std::vector<Row>& rows, const std::string& engine) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) Die("cannot write " + path);
  std::fprintf(f,
               "engine,volume,aligned,rotated,binning,offset,image,estimator,range_bits,map_range_bits,spike_max,spike_axis,"
               "spike_mean,rough01_mean,rough01_drop,rough05_mean,rough05_drop,best_theta_deg,best_phi_deg,best_mi,"
               "evaluations,rot_err_deg,rot_dmi,rot_pred_loss,seconds\n");
  for (const Row& r : rows) {
    std::fprintf(f, "\"%s\",%s,%d,%d,%s,%s,%d,%s,%.6g,%.6g,%.6g,%s,%.6g,%.6g,%.6g,%.6g,%.6g,%.4f,%.4f,%.6g,%d,%.4g,%.6g,%.6g,%.2f\n",
                 engine.c_str(), r.volume.c_str(), r.aligned, r.rotated, ToString(r.combo.binning),
                 ToString(r.combo.offset), r.size, EstimatorOf(r.combo).c_str(), r.range, r.map_range, r.spike_max,
                 kAxisNames[r.spike_axis], r.spike_mean, r.rough[0].mean_abs, r.rough[0].max_drop, r.rough[1].mean_abs,
                 r.rough[1].max_drop, r.best.theta / kDeg, r.best.phi / kDeg, r.best_mi, r.evaluations, r.rot_err_deg,
                 r.rot_dmi, r.rot_pred_loss, r.seconds);
  }
  std::fclose(f);
}

// Per combo x size: the largest and mean axis spike over the fields not
// aligned with the grid (and the largest over all), the mean roughness over
// every volume, and the largest rotation error and |ΔMI|.
void PrintSummary(const std::vector<Row>& rows, const std::vector<int>& sizes) {
  std::printf("\n## Summary per combo × size\n\n"
              "| binning | offset | image | max spike (not aligned) | mean spike (not aligned) | max spike (all) | "
              "mean rough 0.1° | mean rough 0.5° | max rot err ° | max rot |ΔMI| | max rot pred loss | s |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int size : sizes) {
    for (const Combo& combo : kCombos) {
      double max_na = NAN, sum_na = 0, max_all = NAN, r01 = 0, r05 = 0, rot = NAN, dmi = NAN, loss = NAN, s = 0;
      int n = 0, n_na = 0;
      auto upd = [](double& m, double x) { m = std::isnan(m) ? x : std::max(m, x); };
      for (const Row& r : rows) {
        if (r.size != size || r.combo.binning != combo.binning || r.combo.offset != combo.offset) continue;
        ++n;
        upd(max_all, r.spike_max);
        if (!r.aligned) {
          ++n_na;
          upd(max_na, r.spike_max);
          sum_na += r.spike_mean;
        }
        r01 += r.rough[0].mean_abs;
        r05 += r.rough[1].mean_abs;
        s += r.seconds;
        if (r.rotated) {
          upd(rot, r.rot_err_deg);
          upd(dmi, std::abs(r.rot_dmi));
          upd(loss, r.rot_pred_loss);
        }
      }
      if (n == 0) continue;
      char err[32] = "–";
      if (!std::isnan(rot)) std::snprintf(err, sizeof err, "%.1f", rot);
      std::printf("| %s | %s | %d² | %s | %s | %s | %s | %s | %s | %s | %s | %.0f |\n", ToString(combo.binning),
                  ToString(combo.offset), size, Pct(max_na).c_str(), Pct(n_na ? sum_na / n_na : NAN).c_str(),
                  Pct(max_all).c_str(), Pct(r01 / n, 3).c_str(), Pct(r05 / n, 3).c_str(), err, Pct(dmi).c_str(),
                  Pct(loss).c_str(), s);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = ParseArgs(argc, argv);
  std::string note;
  auto engine = Take(CreateEngine(o.engine, {}, &note), std::string("engine ") + ToString(o.engine));
  std::printf("# Stability benchmark\n\nengine: %s%s%s\nmap: G(%d,%d) + 6 axes x (1 + 8 ring views at 1°); "
              "search: DefaultSearch(%s) via ForImage; rotation %.0f° about +y\n\n",
              engine->description().c_str(), note.empty() ? "" : "; ", note.c_str(), o.map_theta, o.map_phi,
              ToString(engine->kind()), kRotationDeg);
  std::printf("%s", kTableHeader);
  const auto t0 = std::chrono::steady_clock::now();
  const auto all = AllVolumes();
  auto wanted = [&](const std::string& name) {
    return o.volumes.empty() || std::find(o.volumes.begin(), o.volumes.end(), name) != o.volumes.end();
  };
  // The best view of each original per combo x size, for its rotated copy.
  std::map<std::tuple<std::string, int, int>, std::pair<Pose, double>> best_of;
  std::vector<Row> rows;
  for (const VolumeCase& vc : all) {
    bool needed = wanted(vc.name);
    for (const VolumeCase& other : all) needed = needed || (other.rotated_of == vc.name && wanted(other.name));
    if (!needed) continue;
    const auto resident = Take(engine->Upload(vc.make(), NanPolicy::kReject), "upload " + vc.name);
    for (int size : o.sizes) {
      for (int ci = 0; ci < 4; ++ci) {
        const Combo& combo = kCombos[ci];
        if (!wanted(vc.name)) {  // only the reference pose for a rotated copy
          const BestViewResult b = Search(*engine, *resident, ConfigFor(combo, size));
          best_of[{vc.name, size, ci}] = {b.pose, b.best.mi.mi_bits};
          continue;
        }
        const auto ref = best_of.find({vc.rotated_of, size, ci});
        const bool rotated = !vc.rotated_of.empty() && ref != best_of.end();
        Row r = Measure(*engine, *resident, vc, combo, size, o, rotated ? &ref->second.first : nullptr,
                        rotated ? ref->second.second : 0.0);
        best_of[{vc.name, size, ci}] = {r.best, r.best_mi};
        PrintRow(r);
        rows.push_back(r);
      }
    }
  }
  PrintSummary(rows, o.sizes);
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\ntotal: %.1f s, %zu rows\n", total, rows.size());
  if (!o.csv.empty()) WriteCsv(o.csv, rows, engine->description());
  return 0;
}
