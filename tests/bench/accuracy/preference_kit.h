// The preference kit (issue 37 item 5, docs/preference.md): for each volume
// a few views (each metric's best and two random ones) rendered plain under
// anonymous letters in a shuffled order, every view scored under every
// metric, so that a person's ranking of the pictures can be set against
// each metric's (preference/agreement.py) and the metrics against each
// other (MeanKendall).
#pragma once

#include <string>
#include <vector>

#include "vopt/engine/engine.h"

namespace vopt::study {

struct KitView {
  std::string source;  // the metric whose best view it is, or "random1", "random2"
  engine::Pose pose;
  std::string letter;  // its picture: view_<letter>.png, after the shuffle
};

struct KitMetric {
  engine::ViewMetric metric;
  bool minimise = false;  // lower is better (vmi)
};

struct KitVolume {
  std::string name, folder;
  std::vector<KitView> views;
  std::vector<std::vector<double>> scores;  // [view][metric]
};

// Adds two random views (seeded by `seed`), shuffles, renders each at the
// default image into dir/folder/view_<letter>.png and scores each under
// every metric of `metrics`.
engine::StatusOr<KitVolume> MakeKitVolume(engine::Engine& engine, const engine::ResidentVolume& volume,
                                          const std::string& name, std::vector<KitView> views,
                                          const std::vector<KitMetric>& metrics, const std::string& dir,
                                          unsigned seed);

// dir/key.csv: volume, folder, letter, source, theta, phi, then one score
// column per metric (named by it).
engine::Status WriteKitKey(const std::string& dir, const std::vector<KitVolume>& volumes,
                           const std::vector<KitMetric>& metrics);

// Kendall's tau-a between metric a's and metric b's preference orders of
// each volume's views (lower first where a metric is minimised), the mean
// over volumes.
double MeanKendall(const std::vector<KitVolume>& volumes, const std::vector<KitMetric>& metrics, int a, int b);

}  // namespace vopt::study
