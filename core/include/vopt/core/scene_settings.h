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
#include "vopt/model/scene_settings.h"

namespace vopt::core {

// The types are the model's (vopt/model/scene_settings.h), named here too.
using model::AutoSearch;
using model::DefaultSceneSettings;
using model::ParseAutoSearch;
using model::SceneSettings;
using model::SteeringOptions;
using model::ToString;

// INVALID_ARGUMENT naming `field`.member and the value.
engine::Status ValidateSteeringOptions(const SteeringOptions& s, const std::string& field);

// Every check a scene's settings must pass (the view configuration, the
// optimiser options, the steering options, the history size): the one place
// they are checked, by SceneCore::CreateScene and UpdateScene. OK or the
// first INVALID_ARGUMENT, naming `field`.member and the value (e.g.
// "config.optimiser: max_evals 0 invalid: ..."). Thread safety: pure.
engine::Status ValidateSceneSettings(const SceneSettings& s, const std::string& field = "config");

}  // namespace vopt::core
