// Command-line parsing shared by the CLI's local and remote modes: the
// options of INTERFACE.md mapped onto engine types with SPEC.md's defaults,
// and the JSON shapes of eval / best / map.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::cli {

using engine::Status;
using engine::StatusOr;

// --name value, --name=value, boolean --flag, and positional arguments.
class Args {
 public:
  static StatusOr<Args> Parse(const std::vector<std::string>& argv);

  const std::vector<std::string>& positional() const { return positional_; }
  bool Flag(const std::string& name);
  std::optional<std::string> Value(const std::string& name);
  StatusOr<double> Double(const std::string& name, double fallback);
  StatusOr<int> Int(const std::string& name, int fallback);
  // Every option given must have been read by the subcommand.
  Status CheckAllUsed() const;

 private:
  std::vector<std::string> positional_;
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::set<std::string> used_;
};

// The boolean options; every other option takes a value.
bool IsBooleanOption(const std::string& name);

struct SceneArgs {
  engine::ViewConfig config;
  engine::TransferFunctionSpec tf_spec;
  std::string tf_source = "built-in";
  engine::EngineKind engine_kind = engine::EngineKind::kAuto;
};

// --preset fast|balanced|accurate (none: SPEC.md's defaults). ParseSceneArgs
// and ParseOptimiserArgs apply it before their own options, so an explicit
// option overrides the preset's value.
StatusOr<std::optional<engine::Preset>> ParsePreset(Args& args);

// --preset (first), then --tf --width --height --fov --distance --step --bins --levels --estimator
// --count --colour --ert --range --nan --engine --sampling --no-skip
StatusOr<SceneArgs> ParseSceneArgs(Args& args);

// --preset (first), then --starts --coarse --max-evals --tol --minimize --from THETA,PHI
StatusOr<engine::OptimiserOptions> ParseOptimiserArgs(Args& args);

// --grid NTxNP | --fibonacci N (default --grid 36x36); *name is "grid" or
// "fibonacci", *label "36x36" or "2000".
StatusOr<std::vector<engine::Pose>> ParseViewSet(Args& args, std::string* name, std::string* label);

// A raw volume's header from --dims NXxNYxNZ --dtype T [--spacing SX,SY,SZ];
// none without --dims (then --dtype and --spacing are refused).
StatusOr<std::optional<engine::RawVolumeSpec>> ParseRawVolumeArgs(Args& args);
// The volume FILE names: raw with the header above, else NRRD or VTK.
StatusOr<engine::Volume> ReadVolumeArgs(Args& args, const std::string& path);

// Two comma-separated numbers: "0.5,-0.2".
StatusOr<std::pair<double, double>> ParsePair(const std::string& text, const std::string& option);

// INTERFACE.md's JSON fields.
nlohmann::json ViewJson(const engine::ViewResult& v);
nlohmann::json PoseMiJson(const engine::ViewResult& v);  // theta, phi, mi_bits

}  // namespace vopt::cli
