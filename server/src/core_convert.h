// The scene core's types in their vopt.v1 form (server side only).
#pragma once

#include "vopt/core/scene_core.h"
#include "vopt/v1/view_optimiser.pb.h"

namespace vopt::server {

namespace pb = ::vopt::v1;

void ToProto(const core::TimestepInfo& info, pb::TimestepInfo* out);
void ToProto(const core::StepResult& r, pb::StepResult* out);
void ToProto(const std::string& scene, const core::StepResult& r, pb::SteeringPose* out);
void ToProto(const core::SceneView& v, const std::string& engine, pb::Scene* out);
void ToProto(const core::BestViewReply& r, bool omit_views, pb::BestViewResponse* out);

}  // namespace vopt::server
