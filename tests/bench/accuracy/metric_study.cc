#include "metric_study.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "preference_kit.h"
#include "study_util.h"
#include "synthetic.h"
#include "test_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/queries.h"
#include "vopt/engine/reference.h"

namespace vopt::study {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDeg = 180.0 / 3.14159265358979323846;

struct MetricCase {
  ViewMetric metric;
  Objective objective;  // the literature's: vmi minimised, the others maximised
};
const MetricCase kMetrics[] = {{ViewMetric::kDataColourMi, Objective::kMaximize},
                               {ViewMetric::kViewpointEntropy, Objective::kMaximize},
                               {ViewMetric::kDepthEntropy, Objective::kMaximize},
                               {ViewMetric::kDataEntropy, Objective::kMaximize},
                               {ViewMetric::kDds, Objective::kMaximize},
                               {ViewMetric::kVmi, Objective::kMinimize}};
constexpr int kMetricCount = static_cast<int>(std::size(kMetrics));

struct NamedVolume {
  std::string name;
  Volume volume;
};

// The volume with its axes turned x -> y -> z -> x: the same data seen from
// another frame (a field the defaults were not chosen on).
Volume Turned(const Volume& v) {
  Volume t;
  t.nx = v.nz;
  t.ny = v.nx;
  t.nz = v.ny;
  t.sx = v.sz;
  t.sy = v.sx;
  t.sz = v.sy;
  t.data.resize(v.voxel_count());
  for (int k = 0; k < v.nz; ++k) {
    for (int j = 0; j < v.ny; ++j) {
      for (int i = 0; i < v.nx; ++i) t.data[k + t.nx * (i + t.ny * j)] = v.data[i + v.nx * (j + v.ny * k)];
    }
  }
  return t;
}

std::vector<NamedVolume> StudyVolumes(const MetricStudyOptions& o) {
  std::vector<NamedVolume> all;
  if (o.quick) {
    all.push_back({"blobs 24^3", testing::MakeBlobs(24)});
    all.push_back({"orbiting blobs 24^3", testing::MakeOrbitingBlobs(24, 1)});
  } else {
    for (const char* f : {"ironprot.nrrd", "neghip.nrrd", "hydrogen.nrrd"}) {
      all.push_back({f, Take(ReadVolume(testing::DataPath(f)), f)});
    }
    all.push_back({"neghip turned (y,z,x)", Turned(all[1].volume)});
    all.push_back({"orbiting blobs 64^3", testing::MakeOrbitingBlobs(64, 1)});
    all.push_back({"blobs 64^3", testing::MakeBlobs(64)});
  }
  std::vector<NamedVolume> out;
  for (auto& v : all) {
    if (o.volumes.empty()) {
      out.push_back(std::move(v));
      continue;
    }
    std::stringstream names(o.volumes);
    for (std::string n; std::getline(names, n, ',');) {
      if (!n.empty() && v.name.find(n) != std::string::npos) {
        out.push_back(std::move(v));
        break;
      }
    }
  }
  return out;
}

struct Outcome {
  std::string volume;
  MetricCase metric;
  Pose returned, reference;
  double score = 0, reference_score = 0, range = 0, regret_fraction = 0, angle_deg = 0;
  double search_s = 0, reference_s = 0;
  int evaluations = 0;
};

Outcome RunCase(Engine* engine, const ResidentVolume& volume, const std::string& name, const MetricCase& m,
                bool quick, bool reference) {
  ViewConfig config;
  config.tf = Take(BuildTransferFunction(DefaultTransferFunctionSpec()), "default tf");
  if (quick) config.camera.width = config.camera.height = 64;
  OptimiserOptions opt = ForImage(DefaultSearch(engine->kind()), config.camera.width, config.camera.height);
  opt.metric = m.metric;
  opt.objective = m.objective;
  config = WithMetric(config, opt);
  const ViewConfig scan = ScanConfig(config, opt);
  BatchEvaluator evaluate = [&](std::span<const Pose> p) { return engine->EvaluateViews(volume, config, p); };
  BatchEvaluator scan_evaluate;
  if (opt.scan_width > 0) scan_evaluate = [&](std::span<const Pose> p) { return engine->EvaluateViews(volume, scan, p); };
  ReferenceOptions ro;
  ro.objective = m.objective;
  if (quick) {
    ro.scan_views = 200;
    ro.plane_views = 40;
    ro.refine_max_evals = 15;
  }
  Outcome out{name, m};
  const auto t0 = Clock::now();
  const BestViewResult search = Take(FindBestView(evaluate, opt, scan_evaluate), name + " search");
  out.search_s = std::chrono::duration<double>(Clock::now() - t0).count();
  out.returned = search.pose;
  out.score = search.best.mi.mi_bits;
  out.evaluations = search.evaluations;
  if (!reference) {
    out.reference = search.pose;
    out.regret_fraction = out.angle_deg = std::nan("");
    return out;
  }
  const auto t1 = Clock::now();
  const ReferenceResult ref = Take(ReferenceScan(evaluate, ro), name + " reference");
  out.reference_s = std::chrono::duration<double>(Clock::now() - t1).count();
  const Regret r = ComputeRegret(ref, search.pose, search.best.mi.mi_bits, m.objective);
  out.reference = ref.best_pose;
  out.reference_score = ref.best_bits;
  out.range = ref.range_bits();
  out.regret_fraction = r.fraction;
  out.angle_deg = r.angle_deg;
  return out;
}

std::vector<KitMetric> KitMetrics() {
  std::vector<KitMetric> k;
  for (const auto& m : kMetrics) k.push_back({m.metric, m.objective == Objective::kMinimize});
  return k;
}

// The metrics' agreement on the preference kit: Kendall's tau between their
// orders of each volume's kit views, the mean over volumes.
void WriteKitAgreement(std::ofstream& md, const std::vector<KitVolume>& kit) {
  if (kit.empty()) return;
  const auto metrics = KitMetrics();
  md << "\n## Agreement on the preference kit: Kendall's tau between the metrics' orders of its views\n\n"
     << "Each volume's " << kit[0].views.size() << " views (each metric's returned view and two random ones; "
     << "docs/preference.md), ranked by each metric (vmi lowest first), tau-a averaged over " << kit.size()
     << " volumes.\n\n| |";
  for (const auto& m : metrics) md << " " << ToString(m.metric) << " |";
  md << "\n|---|";
  for (size_t i = 0; i < metrics.size(); ++i) md << "---|";
  md << "\n";
  char b[32];
  for (int a = 0; a < static_cast<int>(metrics.size()); ++a) {
    md << "| " << ToString(metrics[a].metric) << " |";
    for (int c = 0; c < static_cast<int>(metrics.size()); ++c) {
      std::snprintf(b, sizeof b, " %.2f |", MeanKendall(kit, metrics, a, c));
      md << b;
    }
    md << "\n";
  }
}

void WriteReport(const Engine& engine, const MetricStudyOptions& o, const std::vector<Outcome>& rows,
                 const std::vector<std::string>& volumes, const std::vector<KitVolume>& kit, double minutes) {
  const std::string tag = engine.kind() == EngineKind::kCuda ? "cuda" : "cpu";
  std::filesystem::create_directories(o.out_dir);
  std::ofstream md(o.out_dir + "/metrics-" + tag + ".md");
  md << "# View metrics: search regret and agreement\n\n"
     << "- Card: **" << Card(engine) << "** · commit `" << GitCommit(o.binary_dir) << "` · " << UtcNow()
     << " · `accuracy_study" << o.args << "` · " << minutes << " minutes. Do not edit by hand: rerun it.\n"
     << "- Per metric (docs/spec.md §5 \"Other metrics\") and volume: the engine's default search (its "
        "DefaultSearch) with that metric"
     << (o.no_reference ? " (--no-reference: no reference scan, so no regret). "
                        : ", against the dense reference under the same metric (F(2000) plus 360 views per "
                          "coordinate circle, its best 3 refined). Regret as a fraction of the reference's range; "
                          "the angle from the returned pose to the reference best. ")
     << "vmi is minimised, the others maximised.\n\n"
     << "| volume | metric | score | reference best | range | regret | angle (deg) | search (s) | evals |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  char b[512];
  for (const Outcome& r : rows) {
    if (std::isnan(r.regret_fraction)) {  // --no-reference
      std::snprintf(b, sizeof b, "| %s | %s | %.5f | - | - | - | - | %.2f | %d |\n", r.volume.c_str(),
                    ToString(r.metric.metric), r.score, r.search_s, r.evaluations);
    } else {
      std::snprintf(b, sizeof b, "| %s | %s | %.5f | %.5f | %.5f | %.2f%% | %.1f | %.2f | %d |\n", r.volume.c_str(),
                    ToString(r.metric.metric), r.score, r.reference_score, r.range, 100.0 * r.regret_fraction,
                    r.angle_deg, r.search_s, r.evaluations);
    }
    md << b;
  }
  md << "\n## Agreement: degrees between the metrics' " << (o.no_reference ? "returned" : "reference best")
     << " views (mean over volumes)\n\n| |";
  for (const auto& m : kMetrics) md << " " << ToString(m.metric) << " |";
  md << "\n|---|";
  for (int i = 0; i < kMetricCount; ++i) md << "---|";
  md << "\n";
  for (int a = 0; a < kMetricCount; ++a) {
    md << "| " << ToString(kMetrics[a].metric) << " |";
    for (int c = 0; c < kMetricCount; ++c) {
      double sum = 0;
      for (size_t v = 0; v < volumes.size(); ++v) {
        sum += GreatCircleAngle(rows[v * kMetricCount + a].reference, rows[v * kMetricCount + c].reference) * kDeg;
      }
      std::snprintf(b, sizeof b, " %.0f |", sum / static_cast<double>(volumes.size()));
      md << b;
    }
    md << "\n";
  }
  WriteKitAgreement(md, kit);
  std::ofstream csv(o.out_dir + "/metrics-" + tag + ".csv");
  csv << "volume,metric,objective,score,reference_best,range,regret_fraction,angle_deg,search_s,reference_s,"
         "evaluations,theta,phi,ref_theta,ref_phi\n";
  for (const Outcome& r : rows) {
    std::snprintf(b, sizeof b, "\"%s\",%s,%s,%.9g,%.9g,%.9g,%.9g,%.4f,%.4f,%.4f,%d,%.9g,%.9g,%.9g,%.9g\n",
                  r.volume.c_str(), ToString(r.metric.metric),
                  r.metric.objective == Objective::kMinimize ? "minimize" : "maximize", r.score, r.reference_score,
                  r.range, r.regret_fraction, r.angle_deg, r.search_s, r.reference_s, r.evaluations, r.returned.theta,
                  r.returned.phi, r.reference.theta, r.reference.phi);
    csv << b;
  }
}

}  // namespace

int RunMetricStudy(Engine* engine, const MetricStudyOptions& o) {
  const auto t0 = Clock::now();
  std::vector<Outcome> rows;
  std::vector<std::string> names;
  std::vector<KitVolume> kit;
  for (const NamedVolume& nv : StudyVolumes(o)) {
    auto resident = Take(engine->Upload(nv.volume, NanPolicy::kReject), nv.name);
    names.push_back(nv.name);
    std::vector<KitView> views;
    for (const MetricCase& m : kMetrics) {
      rows.push_back(RunCase(engine, *resident, nv.name, m, o.quick, !o.no_reference));
      views.push_back({ToString(m.metric), rows.back().returned, ""});
      const Outcome& r = rows.back();
      std::printf("%-24s %-18s score %.5f regret %.2f%% angle %.1f deg, search %.2f s, reference %.1f s\n",
                  nv.name.c_str(), ToString(m.metric), r.score, 100.0 * r.regret_fraction, r.angle_deg, r.search_s,
                  r.reference_s);
      std::fflush(stdout);
    }
    if (!o.kit_dir.empty()) {
      kit.push_back(Take(MakeKitVolume(*engine, *resident, nv.name, views, KitMetrics(), o.kit_dir,
                                       1000u + static_cast<unsigned>(names.size())),
                         nv.name + " kit"));
    }
  }
  if (!o.kit_dir.empty()) Check(WriteKitKey(o.kit_dir, kit, KitMetrics()), "the kit's key");
  if (names.empty()) {
    std::fprintf(stderr, "accuracy_study: no volume matches --volumes %s\n", o.volumes.c_str());
    return 1;
  }
  WriteReport(*engine, o, rows, names, kit, std::chrono::duration<double>(Clock::now() - t0).count() / 60.0);
  return 0;
}

}  // namespace vopt::study
