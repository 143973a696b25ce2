#include "core_convert.h"

#include "vopt/wire/convert.h"

namespace vopt::server {

void ToProto(const core::TimestepInfo& info, pb::TimestepInfo* out) {
  out->set_step(info.meta.step);
  out->set_nx(info.nx);
  out->set_ny(info.ny);
  out->set_nz(info.nz);
  out->set_sx(info.sx);
  out->set_sy(info.sy);
  out->set_sz(info.sz);
  out->set_dtype(wire::ToProto(info.meta.dtype));
  out->set_bytes(info.meta.bytes);
  out->set_value_min(info.value_min);
  out->set_value_max(info.value_max);
  out->set_nan_nodes(info.nan_nodes);
  out->set_device_bytes(info.device_bytes);
  out->set_received_unix_ms(info.received_unix_ms);
  wire::ToProto(info.origin, out->mutable_origin());
}

namespace {
// pb::StepResult and pb::SteeringPose carry the same step fields.
template <class Proto>
void StepFields(const core::StepResult& r, Proto* out) {
  out->set_step(r.step);
  wire::ToProto(r.pose, out->mutable_pose());
  out->set_mi_bits(r.mi_bits);
  out->set_evaluations(r.evaluations);
  out->set_converged(r.converged);
  out->set_elapsed_ms(r.elapsed_ms);
  out->set_unix_ms(r.unix_ms);
  wire::ToProto(r.camera, out->mutable_camera());
  wire::ToProto(r.move, r.path_cameras, out->mutable_move());
  out->set_noise_bits(r.noise_bits);
  if (r.margin_bits) out->mutable_margin_bits()->set_value(*r.margin_bits);
  out->set_budget_limited(r.budget_limited);
}
}  // namespace

void ToProto(const core::StepResult& r, pb::StepResult* out) { StepFields(r, out); }

void ToProto(const std::string& scene, const core::StepResult& r, pb::SteeringPose* out) {
  out->set_scene(scene);
  StepFields(r, out);
  out->set_interpolated(r.interpolated);
  if (r.interpolated) out->clear_move();
}

void ToProto(const core::SceneView& v, const std::string& engine, pb::Scene* out) {
  out->set_name(v.name);
  *out->mutable_config() = wire::ToProto(v.settings);
  out->set_has_timestep(v.has_timestep);
  if (v.has_timestep) ToProto(v.current, out->mutable_current());
  for (const auto& h : v.history) ToProto(h, out->add_history());
  out->set_engine(engine);
  out->set_created_unix_ms(v.created_unix_ms);
}

namespace {

void ToProto(const engine::ReferenceResult& ref, const engine::Regret& regret, double returned_bits, pb::Regret* g) {
  g->set_regret_bits(regret.bits);
  g->set_regret_fraction(regret.fraction);
  g->set_angle_deg(regret.angle_deg);
  wire::ToProto(ref.best_pose, g->mutable_reference_pose());
  g->set_reference_mi_bits(ref.best_bits);
  g->set_min_bits(ref.min_bits);
  g->set_max_bits(ref.max_bits);
  g->set_reference_evaluations(ref.evaluations);
  g->set_returned_mi_bits(returned_bits);
}

}  // namespace

void ToProto(const core::BestViewReply& r, bool omit_views, pb::BestViewResponse* out) {
  const engine::BestViewResult& s = r.answer.search;
  wire::ToProto(r.pose, out->mutable_pose());
  wire::ToProto(r.best, out->mutable_best());
  out->set_evaluations(s.evaluations);
  out->set_total_evaluations(r.evaluations);
  out->set_scan_evaluations(s.scan_evaluations);
  out->set_launches(s.batches);
  *out->mutable_effective_options() = wire::ToProto(r.effective);
  out->set_starts(s.starts);
  out->set_converged(s.converged);
  out->set_noise_bits(s.noise_bits);
  if (s.margin_bits) out->mutable_margin_bits()->set_value(*s.margin_bits);
  out->set_budget_limited(r.budget_limited);
  if (!omit_views) {
    for (const auto& v : s.views) wire::ToProto(v, out->add_views());
  }
  for (const auto& v : s.top_views) wire::ToProto(v, out->add_top_views());
  out->set_engine_ms(r.engine_ms);
  out->set_warm_started(r.warm_started);
  out->set_step(r.step);
  wire::ToProto(r.move, r.path_cameras, out->mutable_move());
  if (r.answer.reference) ToProto(*r.answer.reference, r.answer.regret, r.best.mi.mi_bits, out->mutable_regret());
  if (r.answer.setting) {
    const engine::SettingError& e = *r.answer.setting;
    ToProto(e.reference, e.regret, e.returned_bits, out->mutable_setting_error());
  }
}

}  // namespace vopt::server
