// Issue 12's case set for the study on the GPU (`accuracy_study --cases
// issue12`): the three shared volumes of data/ upsampled to 256^3
// (trilinear, node-aligned, as tests/bench/make_up256.py), ironprot at its
// native size, frames of the example simulation's bent tube, and two
// families of random fields from a seed (smooth blobs; blobs with noise and
// thin shells), each with three transfer functions (tf_rainbow, a
// ParaView-style ramp, a narrow peak) and two image sizes. Also the setting
// reference: the high-resolution configuration the setting error is
// measured under.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vopt/engine/reference.h"
#include "vopt/engine/types.h"

namespace vopt::study {

using engine::NanPolicy;
using engine::TransferFunction;
using engine::ViewConfig;
using engine::Volume;

// The setting error's reference configuration: the case's settings with a
// side x side image and this step factor, its best view found by
// engine::ReferenceScan with scan_views Fibonacci views (refined as usual).
struct SettingReference {
  int side;
  double step_factor;
  int scan_views;
};
inline constexpr SettingReference kSettingReference{1024, 0.25, 2000};
// --quick: the same shape at a size the CPU smoke test affords.
inline constexpr SettingReference kQuickSettingReference{64, 0.25, 200};

// A volume of the set, made on demand (a shard makes only its own).
struct CaseVolume {
  std::string name;
  std::function<Volume()> make;
  NanPolicy nan_policy = NanPolicy::kReject;
  // Applied to every case of the volume (the bent tube's scene settings).
  std::function<void(ViewConfig*)> adjust;
};

struct CaseTf {
  std::string name;
  TransferFunction tf;
};

// One (volume, TF) pair: its cases differ only in the image size and share
// the setting reference (which does not depend on the image size).
struct CaseGroup {
  int volume = 0, tf = 0;  // indices into CaseSet
  std::vector<int> sizes;
};

struct CaseSet {
  std::vector<CaseVolume> volumes;
  std::vector<CaseTf> tfs;
  std::vector<CaseGroup> groups;  // volume-major
  int case_count() const;
};

// quick: volumes at 32^3 (ironprot's native one kept), images 32^2 and 48^2,
// one bent-tube frame and one seed per family.
CaseSet Issue12Cases(bool quick);

// Keeps the groups whose volume name contains one of the comma-separated
// names (empty: all) and the sizes listed (empty: all), then shard I of N:
// group g stays when g % N == I - 1, so the shards split the set evenly.
void SelectCases(CaseSet* set, const std::string& volumes, const std::string& sizes, int shard, int shards);

// "I/N" with 1 <= I <= N; false when malformed.
bool ParseShard(const std::string& text, int* shard, int* shards);

// Trilinear resampling to n^3, node-aligned (the corners map to the corners),
// spacing 1: make_up256.py's upsample().
Volume ResampleNodeAligned(const Volume& v, int n);

// Random fields from a seed, nodes at (i, j, k) / (n - 1).
Volume RandomBlobs(int n, uint64_t seed);
Volume RandomShells(int n, uint64_t seed);

// The bent tube's field after `steps` simulation steps (dt 0.12) on the
// example's grid n x 0.7n x 0.85n, NaN outside the tube.
Volume BentTubeFrame(int n, int steps);

// The transfer functions built in code.
TransferFunction ParaviewRamp();
TransferFunction NarrowPeak();

// The setting error of returned poses against a reference that improves with
// them (a returned pose may beat the reference scan's best).
struct SettingErrorRef {
  double best = 0, min = 0, max = 0;
  explicit SettingErrorRef(const engine::ReferenceResult& r)
      : best(r.best_bits), min(r.min_bits), max(r.max_bits) {}
  void See(double mi_bits);
  // (best - mi) / (max - min), after every returned pose was seen.
  double Error(double mi_bits) const;
};

}  // namespace vopt::study
