// Wire (vopt.v1 proto) <-> engine types, shared by the server and the client
// library. Unset wire fields take docs/spec.md's defaults; every error is
// INVALID_ARGUMENT naming the field and the value.
#pragma once

#include <array>
#include <string>

#include "vopt/engine/io.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"
#include "vopt/model/scene_settings.h"
#include "vopt/v1/view_optimiser.pb.h"

namespace vopt::wire {

namespace pb = ::vopt::v1;
using engine::Status;
using engine::StatusOr;

using engine::kMaxChunkBytes;
using engine::kDefaultHistorySize;

// A scene's configuration in engine terms (the model's: vopt/model/scene_settings.h).
using SceneSettings = model::SceneSettings;
using model::DefaultSceneSettings;

// field: the name of c in messages, e.g. "config". Checks what the wire
// form alone can get wrong (negative sizes, unknown enums, non-finite
// numbers, the TF); the settings' ranges are core::ValidateSceneSettings's,
// applied by the scene core at create and update. search_defaults: what
// unset fields of c.optimiser take (the engine's engine::DefaultSearch);
// auto_budget_default: what an unset c.auto_budget_ms takes (the engine's
// engine::DefaultAutoBudgetMs).
StatusOr<SceneSettings> FromProto(const pb::SceneConfig& c, const std::string& field = "config",
                                  const engine::OptimiserOptions& search_defaults = {},
                                  double auto_budget_default = engine::kDefaultAutoBudgetMs);
// Every field explicit (the resolved form).
pb::SceneConfig ToProto(const SceneSettings& s);

// The fields present in o (field presence on the wire), each range-checked;
// absent ones stay unset.
StatusOr<engine::OptimiserOverrides> FromProto(const pb::OptimiserOptions& o, const std::string& field);
// Only the overrides' set fields are set.
pb::OptimiserOptions ToProto(const engine::OptimiserOverrides& o);
// Fields present in o replace base's, one by one; absent ones keep base's.
StatusOr<engine::OptimiserOptions> MergeOptimiser(const engine::OptimiserOptions& base,
                                                  const pb::OptimiserOptions& o,
                                                  const std::string& field);
pb::OptimiserOptions ToProto(const engine::OptimiserOptions& o);  // every field set; seeds left out

inline engine::Pose FromProto(const pb::Pose& p) { return {p.theta(), p.phi()}; }
inline void ToProto(engine::Pose p, pb::Pose* out) {
  out->set_theta(p.theta);
  out->set_phi(p.phi);
}
// INVALID_ARGUMENT when theta or phi is not finite.
Status CheckPose(const pb::Pose& p, const std::string& field);

// Camera terms (docs/spec.md §2, world coordinates).
void ToProto(const std::array<double, 3>& v, pb::Vec3* out);
inline std::array<double, 3> FromProto(const pb::Vec3& v) { return {v.x(), v.y(), v.z()}; }
void ToProto(const engine::CameraTerms& t, pb::CameraTerms* out);
engine::CameraTerms FromProto(const pb::CameraTerms& t);
// INVALID_ARGUMENT naming field.x, .y or .z when a component is not finite.
Status CheckFinite(const pb::Vec3& v, const std::string& field);

// ViewMetrics.camera is written when v.camera is set, and read back when present.
void ToProto(const engine::ViewResult& v, pb::ViewMetrics* out);
engine::ViewResult FromProto(const pb::ViewMetrics& m);

StatusOr<engine::DataType> FromProto(pb::DataType t, const std::string& field);
pb::DataType ToProto(engine::DataType t);

// A steering answer's move (SteeringMove), with the cameras of its path.
void ToProto(const model::SteeringMove& m, const std::vector<engine::CameraTerms>& path_cameras, pb::SteeringMove* out);
model::SteeringMove FromProto(const pb::SteeringMove& m, std::vector<engine::CameraTerms>* path_cameras = nullptr);

// A timestep's geometry: INVALID_ARGUMENT naming header.sx, .sy or .sz
// when a spacing is not finite or is negative (0 means the default, 1), and
// header.origin.x, .y or .z when the origin is not finite. The server checks
// every header with it, the client library every push before it sends.
Status CheckGeometry(const pb::TimestepHeader& h);

// [A-Za-z0-9._-]{1,128}
Status CheckSceneName(const std::string& name, const std::string& field);

}  // namespace vopt::wire
