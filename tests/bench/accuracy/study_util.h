// The accuracy study's shared pieces: error exits and the memoised
// evaluator (key = metric configuration without the estimator, and pose).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "vopt/engine/engine.h"
#include "vopt/engine/optimiser.h"

namespace vopt::study {

using namespace engine;

inline void Check(const Status& s, const std::string& what) {
  if (!s.ok()) {
    std::cerr << "accuracy_study: " << what << ": " << s.message() << "\n";
    std::exit(1);
  }
}
template <class T>
inline T Take(StatusOr<T> r, const std::string& what) {
  Check(r.status(), what);
  return std::move(r).value();
}

// The card (cudaGetDeviceProperties' name, which the CUDA engine's
// description carries after "cuda:N ") or the CPU's model.
inline std::string Card(const Engine& engine) {
  const std::string d = engine.description();
  if (engine.kind() == EngineKind::kCuda) {
    const auto space = d.find(' ');
    return space == std::string::npos ? d : d.substr(space + 1);
  }
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);) {
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      return line.substr(line.find(':') + 2) + ", " + d;
    }
  }
  return d;
}

inline std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return b;
}

// The commit the binary was built from: the COMMIT file next to it where
// there is one (tests/bench/carry_gpu.sh writes it when it packs a build for
// a device machine, whose copy of the tree need not be that commit), else
// git in the source tree (marked when the engine's or the study's sources
// differ from it), else "unknown".
inline std::string GitCommit(const std::string& binary_dir = "") {
  std::string out;
  if (!binary_dir.empty()) {
    if (FILE* f = std::fopen((binary_dir + "/COMMIT").c_str(), "r")) {
      char b[128];
      while (std::fgets(b, sizeof b, f)) out += (out.empty() ? "" : " ") + std::string(b, std::strcspn(b, "\n"));
      std::fclose(f);
      return out.empty() ? "unknown" : out + " (COMMIT file)";
    }
  }
  if (FILE* f = popen("git -C " VOPT_SOURCE_DIR " rev-parse --short HEAD 2>/dev/null", "r")) {
    char b[64];
    if (std::fgets(b, sizeof b, f)) out = b;
    pclose(f);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  if (out.empty()) return "unknown";
  if (FILE* f = popen("git -C " VOPT_SOURCE_DIR " status --porcelain --untracked-files=no -- engine tests/bench/accuracy 2>/dev/null", "r")) {
    char b[8];
    if (std::fgets(b, sizeof b, f)) out += " (engine or study sources modified)";
    pclose(f);
  }
  return out;
}

// Memoised evaluations: key = the configuration without the estimator (both
// estimates come from the same counts) and the TF (one per evaluator).
class Evaluator {
 public:
  Evaluator(Engine* e, const ResidentVolume* v) : engine_(e), volume_(v) {}

  // Results in order; *ms += the measured time of every view (cached or not).
  std::vector<ViewResult> Eval(const ViewConfig& c, std::span<const Pose> poses, double* ms) {
    auto& cache = cache_[Key(c)];
    std::vector<Pose> missing;
    for (const Pose& p : poses) {
      if (!cache.count(PoseKey(p))) missing.push_back(p);
    }
    if (!missing.empty()) {
      ViewConfig both = c;  // either estimator: both values come from the same counts
      both.metric.estimator = c.metric.binning == Binning::kLinear ? Estimator::kPlugin : Estimator::kMillerMadow;
      auto rs = Take(engine_->EvaluateViews(*volume_, both, missing), "evaluate");
      for (size_t i = 0; i < missing.size(); ++i) cache[PoseKey(missing[i])] = rs[i];
      evaluated_ += missing.size();
    }
    std::vector<ViewResult> out;
    for (const Pose& p : poses) {
      ViewResult r = cache.at(PoseKey(p));
      r.mi.mi_bits = EffectiveEstimator(c.metric) == Estimator::kPlugin ? r.mi.mi_plugin_bits : r.mi.mi_mm_bits;
      if (ms) *ms += r.elapsed_ms;
      out.push_back(r);
    }
    return out;
  }
  BatchEvaluator Batch(const ViewConfig& c, double* ms) {
    return [this, c, ms](std::span<const Pose> p) -> StatusOr<std::vector<ViewResult>> { return Eval(c, p, ms); };
  }
  double Mi(const ViewConfig& c, Pose p) { return Eval(c, std::span(&p, 1), nullptr)[0].mi.mi_bits; }
  size_t evaluated() const { return evaluated_; }

 private:
  static std::string Key(const ViewConfig& c) {
    char b[320];
    std::snprintf(b, sizeof b, "%dx%d b%d l%d s%.17g e%.17g c%d k%d d%.17g f%.17g n%d o%d x%d r%d:%.17g:%.17g",
                  c.camera.width, c.camera.height, c.metric.value_bins, c.metric.colour_levels, c.metric.step_factor,
                  c.metric.ert, static_cast<int>(c.metric.count), static_cast<int>(c.metric.colour), c.camera.distance,
                  c.camera.fov_y_deg, static_cast<int>(c.metric.binning), static_cast<int>(c.metric.sample_offset),
                  static_cast<int>(c.metric.sampling), c.metric.fixed_range, c.metric.range_lo, c.metric.range_hi);
    return b;
  }
  static std::pair<uint64_t, uint64_t> PoseKey(Pose p) {
    uint64_t a, b;
    std::memcpy(&a, &p.theta, 8);
    std::memcpy(&b, &p.phi, 8);
    return {a, b};
  }
  Engine* engine_;
  const ResidentVolume* volume_;
  std::map<std::string, std::map<std::pair<uint64_t, uint64_t>, ViewResult>> cache_;
  size_t evaluated_ = 0;
};


}  // namespace vopt::study
