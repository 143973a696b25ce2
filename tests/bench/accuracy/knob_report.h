// The accuracy study's knob sweep (accuracy_study.cc): its scale, points
// and rows, and the report it writes from them (knob_report.cc):
// results.csv, the time-against-error plots and README.md.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "strategy_study.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/reference.h"

namespace vopt::study {

struct Scale {
  bool quick = false;
  int ref_size = 384;
  double ref_step = 0.25;
  int base_size = 256;  // the defaults' image
  int map_nt = 10, map_np = 5;
  int error_poses = 4;
  int ref_scan_views = 400;
  int ref_scan_size = 128;
  int ref_refine_starts = 3;
  int ref_refine_evals = 25;
};

// One point of the sweep: a configuration and optimiser options.
struct Point {
  std::string knob, value;
  ViewConfig config;
  OptimiserOptions optimiser;
  bool metric = true;  // false: only the optimiser differs from the defaults
};

struct Row {
  std::string volume, knob, value;
  double view_ms = NAN, best_ms = NAN;
  int evaluations = 0;
  double mi_err_bits = NAN, mi_err_frac = NAN, rho = NAN;
  double regret_bits = NAN, regret_frac = NAN, angle_deg = NAN;
};

// The reference configuration R's figures on one volume.
struct RefInfo {
  std::string volume;
  double best, min, max;
  Pose pose;
  double seconds;
};

// What one run of the sweep measured (and the strategies run after it).
struct KnobResults {
  Scale scale;
  std::string args;    // the command line, as the README quotes it
  std::string engine;  // Engine::description()
  std::string out_dir;
  double total_s = 0;
  bool cuda = false;  // the fast-sampling knob was measured
  bool with_strategies = true;
  std::vector<std::string> volumes;
  std::vector<Point> points;  // the defaults first
  std::vector<Row> rows;
  std::vector<RefInfo> refs;
  std::vector<Strategy> strategies;
  std::vector<StrategyRow> strategy_rows;
  std::vector<DenseInfo> dense_infos;
  ReferenceOptions dense;
};

// Writes results.csv, the three plots and README.md into k.out_dir.
void WriteKnobReport(const KnobResults& k);

}  // namespace vopt::study
