#include "preference_kit.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"

namespace vopt::study {
namespace {

using namespace engine;

std::string Folder(const std::string& name) {
  std::string f;
  for (char c : name) f += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return f;
}

ViewConfig KitConfig() {
  ViewConfig c;
  c.tf = BuildTransferFunction(DefaultTransferFunctionSpec()).value();
  return c;
}

}  // namespace

StatusOr<KitVolume> MakeKitVolume(Engine& engine, const ResidentVolume& volume, const std::string& name,
                                  std::vector<KitView> views, const std::vector<KitMetric>& metrics,
                                  const std::string& dir, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const char* r : {"random1", "random2"}) {
    views.push_back({r, CanonicalPose({std::numbers::pi * u(rng), std::asin(u(rng))}), ""});
  }
  std::shuffle(views.begin(), views.end(), rng);
  KitVolume k{name, Folder(name), std::move(views), {}};
  std::filesystem::create_directories(dir + "/" + k.folder);
  const ViewConfig config = KitConfig();
  std::vector<Pose> poses;
  for (size_t i = 0; i < k.views.size(); ++i) {
    k.views[i].letter = std::string(1, static_cast<char>('A' + i));
    poses.push_back(k.views[i].pose);
    VOPT_ASSIGN_OR_RETURN(Image img, engine.Render(volume, config, k.views[i].pose));
    VOPT_RETURN_IF_ERROR(WritePng(dir + "/" + k.folder + "/view_" + k.views[i].letter + ".png", img));
  }
  k.scores.assign(k.views.size(), std::vector<double>(metrics.size(), 0.0));
  for (size_t m = 0; m < metrics.size(); ++m) {
    ViewConfig c = config;
    c.metric.view_metric = metrics[m].metric;
    VOPT_ASSIGN_OR_RETURN(auto r, engine.EvaluateViews(volume, c, poses));
    for (size_t i = 0; i < r.size(); ++i) k.scores[i][m] = r[i].mi.mi_bits;
  }
  return k;
}

Status WriteKitKey(const std::string& dir, const std::vector<KitVolume>& volumes, const std::vector<KitMetric>& metrics) {
  std::ofstream csv(dir + "/key.csv");
  csv << "volume,folder,view,source,theta,phi";
  for (const auto& m : metrics) csv << "," << ToString(m.metric) << (m.minimise ? ":min" : ":max");
  csv << "\n";
  csv.precision(9);
  for (const KitVolume& k : volumes) {
    for (size_t i = 0; i < k.views.size(); ++i) {
      const KitView& v = k.views[i];
      csv << "\"" << k.name << "\"," << k.folder << "," << v.letter << "," << v.source << "," << v.pose.theta << ","
          << v.pose.phi;
      for (double s : k.scores[i]) csv << "," << s;
      csv << "\n";
    }
  }
  if (!csv) return Internal("could not write " + dir + "/key.csv");
  return Status::Ok();
}

double MeanKendall(const std::vector<KitVolume>& volumes, const std::vector<KitMetric>& metrics, int a, int b) {
  double sum = 0.0;
  for (const KitVolume& k : volumes) {
    const double sa = metrics[a].minimise ? -1.0 : 1.0, sb = metrics[b].minimise ? -1.0 : 1.0;
    int concordant = 0, pairs = 0;
    for (size_t i = 0; i < k.views.size(); ++i) {
      for (size_t j = i + 1; j < k.views.size(); ++j) {
        const double da = sa * (k.scores[i][a] - k.scores[j][a]), db = sb * (k.scores[i][b] - k.scores[j][b]);
        concordant += (da * db > 0) - (da * db < 0);
        ++pairs;
      }
    }
    sum += pairs > 0 ? static_cast<double>(concordant) / pairs : 0.0;
  }
  return volumes.empty() ? 0.0 : sum / static_cast<double>(volumes.size());
}

}  // namespace vopt::study
