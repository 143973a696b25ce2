// A scene's configuration as every layer sees it (the scene core, the wire,
// the client library, the CLI, the C API): what is rendered and measured,
// how the best view is searched, how the steering pose follows the data, and
// when the scene searches on its own; and how a steering answer moved. Plain
// types over the engine's (vopt_model links no core, no gRPC): the client
// library and the wire use these without the scene core. Defaults are
// docs/spec.md's; the checks are the core's (core::ValidateSceneSettings).
#pragma once

#include <string>
#include <vector>

#include "vopt/engine/limits.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::model {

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
  // Most the pose turns in one timestep (great circle, degrees); 0: no limit
  // (a scene's default is kDefaultMaxTurnDeg, below).
  double max_turn_deg = 0.0;
  // Intermediate poses along the great circle from the previous pose to the
  // new one, for cameras that animate between steps (0: none; at most 64).
  int path_points = 0;
  // Keep the pose without searching when the total-variation distance of
  // the value histograms of consecutive timesteps is below this (in [0, 1];
  // 0: always search).
  double min_change = 0.0;
};

// A scene's turn limit unless its creator sets one: a camera can follow the
// pose (the steering benchmark, docs/benchmarks.md "The turn limit's
// default": at the query image of 512^2 the unlimited default's poses
// turned at most 66 deg a step, and at 64^2 they flip by up to 134 deg).
inline constexpr double kDefaultMaxTurnDeg = 60.0;

struct SceneSettings {
  engine::TransferFunctionSpec tf_spec = engine::DefaultTransferFunctionSpec();
  engine::ViewConfig view;  // view.tf built from tf_spec
  engine::OptimiserOptions optimiser;
  SteeringOptions steering{.max_turn_deg = kDefaultMaxTurnDeg};
  int history_size = engine::kDefaultHistorySize;
  AutoSearch auto_search = AutoSearch::kWhenWatched;
  // The automatic search's latency budget when optimiser.pose_budget_ms is 0
  // (0: none): docs/design.md "Scheduling".
  double auto_budget_ms = engine::kDefaultAutoBudgetMs;
};

// Defaults of docs/spec.md with the TF built.
SceneSettings DefaultSceneSettings();

// How a steering answer moved from the previous pose.
struct SteeringMove {
  bool warm = false;             // there was a previous pose (else the global best)
  engine::Pose previous;         // when warm
  double moved_deg = 0.0;        // great circle, previous pose to the answer
  bool switched_basin = false;   // the answer left the previous pose's basin
  bool turn_limited = false;     // max_turn_deg held the answer back
  bool searched = true;          // false: kept without a search (identical or unchanged data)
  std::string reason;            // one line: why it moved (or not)
  double local_bits = 0.0;       // the refined previous basin's best MI
  double global_bits = 0.0;      // the global search's best MI
  double range_bits = 0.0;       // max - min MI over the views the search saw
  std::vector<engine::Pose> path;  // path_points poses strictly between previous and the answer
};

}  // namespace vopt::model
