// A scene's configuration in engine terms: what is rendered and measured,
// how the best view is searched, how the steering pose follows the data, and
// when the scene searches on its own. The wire form (vopt.v1.SceneConfig) and
// the CLI's flags convert to and from this; defaults are docs/spec.md's.
#pragma once

#include <string>

#include "vopt/engine/limits.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::core {

// When a scene runs its automatic best-view search after a push.
enum class AutoSearch {
  kWhenWatched,  // only while a WatchBestView stream is open on the scene (default)
  kAlways,       // after every push
  kNever,
};
const char* ToString(AutoSearch a);  // "watched" | "always" | "never"
engine::StatusOr<AutoSearch> ParseAutoSearch(const std::string& s, const std::string& field);

// How the steering pose (the automatic search, WatchBestView, and BestView
// with warm start) follows a moving field; docs/design.md "Steering".
struct SteeringOptions {
  // Move to another basin only when its MI beats the refined current one by
  // this fraction of the MI range the search saw (0: always take the
  // better one). Chosen from the steering benchmark (docs/benchmarks.md).
  double switch_margin = 0.01;
  // Most the pose turns in one timestep (great circle, degrees); 0: no limit.
  double max_turn_deg = 0.0;
  // Intermediate poses along the great circle from the previous pose to the
  // new one, for cameras that animate between steps (0: none; at most 64).
  int path_points = 0;
  // Keep the pose without searching when the total-variation distance of
  // the value histograms of consecutive timesteps is below this (in [0, 1];
  // 0: always search).
  double min_change = 0.0;
};

struct SceneSettings {
  engine::TransferFunctionSpec tf_spec = engine::DefaultTransferFunctionSpec();
  engine::ViewConfig view;  // view.tf built from tf_spec
  engine::OptimiserOptions optimiser;
  SteeringOptions steering;
  int history_size = engine::kDefaultHistorySize;
  AutoSearch auto_search = AutoSearch::kWhenWatched;
};

// Defaults of docs/spec.md with the TF built.
SceneSettings DefaultSceneSettings();

// INVALID_ARGUMENT naming `field`.member and the value.
engine::Status ValidateSteeringOptions(const SteeringOptions& s, const std::string& field);

// Every check a scene's settings must pass (the view configuration, the
// optimiser options, the steering options, the history size): the one place
// they are checked, by SceneCore::CreateScene and UpdateScene. OK or the
// first INVALID_ARGUMENT, naming `field`.member and the value (e.g.
// "config.optimiser: max_evals 0 invalid: ..."). Thread safety: pure.
engine::Status ValidateSceneSettings(const SceneSettings& s, const std::string& field = "config");

}  // namespace vopt::core
