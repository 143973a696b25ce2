#include "vopt/wire/convert.h"

#include <cmath>
#include <cstdlib>
#include <optional>

#include <google/protobuf/descriptor.h>

#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/optimiser_table.h"
#include "vopt/model/steering_table.h"

namespace vopt::wire {

using engine::InvalidArgument;

namespace {

Status Finite(double v, const std::string& field) {
  if (!std::isfinite(v)) return InvalidArgument(field + " " + engine::NumberText(v) + " invalid: must be finite");
  return Status::Ok();
}

Status NonNegative(double v, const std::string& field) {
  VOPT_RETURN_IF_ERROR(Finite(v, field));
  if (v < 0) return InvalidArgument(field + " " + engine::NumberText(v) + " invalid: must be >= 0 (0: default)");
  return Status::Ok();
}

// The names of a wire enum's values, "A, B or C".
std::string EnumChoices(const google::protobuf::EnumDescriptor* d) {
  std::string out;
  for (int i = 0; i < d->value_count(); ++i) {
    out += (i == 0 ? "" : i + 1 == d->value_count() ? " or " : ", ") + d->value(i)->name();
  }
  return out;
}

// INVALID_ARGUMENT naming the field and the enum's values when v is none of them.
Status KnownEnum(const google::protobuf::EnumDescriptor* d, int v, const std::string& field) {
  if (d->FindValueByNumber(v) == nullptr) {
    return InvalidArgument(field + " " + std::to_string(v) + " invalid: unknown enum value (expected " +
                           EnumChoices(d) + ")");
  }
  return Status::Ok();
}
template <class E>
Status KnownEnum(int v, const std::string& field) {
  return KnownEnum(google::protobuf::GetEnumDescriptor<E>(), v, field);
}

}  // namespace

Status CheckPose(const pb::Pose& p, const std::string& field) {
  VOPT_RETURN_IF_ERROR(Finite(p.theta(), field + ".theta"));
  return Finite(p.phi(), field + ".phi");
}

// Options by reflection, one field per table row (engine::OptimiserOptionTable(),
// model::SteeringOptionTable()): the wire field of the row's name, a
// wrapper (Int32Value, DoubleValue, BoolValue: unset when absent), a plain
// scalar (always set), or the Objective enum (unset when UNSPECIFIED;
// OBJECTIVE_<CHOICE> otherwise).
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

const FieldDescriptor* WireField(const google::protobuf::Descriptor* d, const char* name) {
  const FieldDescriptor* f = d->FindFieldByName(name);
  if (f == nullptr) std::abort();  // tests/option_table_test.cc, option_wire_test.cc: every row has its field
  return f;
}

std::optional<double> Scalar(const Message& m, const FieldDescriptor* f) {
  const auto* refl = m.GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
      return refl->GetInt32(m, f);
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return refl->GetDouble(m, f);
    case FieldDescriptor::CPPTYPE_BOOL:
      return refl->GetBool(m, f) ? 1.0 : 0.0;
    default:
      std::abort();  // tests/option_table_test.cc: no other type
  }
}

void SetScalar(Message* m, const FieldDescriptor* f, double v) {
  const auto* refl = m->GetReflection();
  if (f->cpp_type() == FieldDescriptor::CPPTYPE_INT32) refl->SetInt32(m, f, static_cast<int>(v));
  if (f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) refl->SetDouble(m, f, v);
  if (f->cpp_type() == FieldDescriptor::CPPTYPE_BOOL) refl->SetBool(m, f, v != 0.0);
}

std::optional<double> WireValue(const Message& o, const FieldDescriptor* f) {
  const auto* refl = o.GetReflection();
  if (f->type() == FieldDescriptor::TYPE_ENUM) {
    const int v = refl->GetEnumValue(o, f);
    if (v == 0) return std::nullopt;
    return v - 1;  // OBJECTIVE_MAXIMIZE = 1: the row's choice 0
  }
  if (f->message_type() == nullptr) return Scalar(o, f);
  if (!refl->HasField(o, f)) return std::nullopt;
  const Message& m = refl->GetMessage(o, f);
  return Scalar(m, m.GetDescriptor()->FindFieldByName("value"));
}

void SetWireValue(Message* o, const FieldDescriptor* f, double v) {
  const auto* refl = o->GetReflection();
  if (f->type() == FieldDescriptor::TYPE_ENUM) {
    refl->SetEnumValue(o, f, static_cast<int>(v) + 1);
    return;
  }
  if (f->message_type() == nullptr) {
    SetScalar(o, f, v);
    return;
  }
  Message* m = refl->MutableMessage(o, f);
  SetScalar(m, m->GetDescriptor()->FindFieldByName("value"), v);
}

const FieldDescriptor* WireField(const engine::OptimiserOptionRow& row) {
  return WireField(pb::OptimiserOptions::descriptor(), row.spec.name);
}

}  // namespace

StatusOr<engine::OptimiserOverrides> FromProto(const pb::OptimiserOptions& o, const std::string& field) {
  engine::OptimiserOverrides r;
  for (const auto& row : engine::OptimiserOptionTable()) {
    const FieldDescriptor* f = WireField(row);
    if (f->type() == FieldDescriptor::TYPE_ENUM) {  // a choice row: its wire number first, as sent
      VOPT_RETURN_IF_ERROR(
          KnownEnum(f->enum_type(), o.GetReflection()->GetEnumValue(o, f), field + "." + row.spec.name));
    }
    const std::optional<double> v = WireValue(o, f);
    if (!v) continue;
    VOPT_RETURN_IF_ERROR(engine::CheckValue(row.spec, *v, field + "." + row.spec.name));
    row.set_override(r, *v);
  }
  return r;
}

pb::OptimiserOptions ToProto(const engine::OptimiserOverrides& o) {
  pb::OptimiserOptions r;
  for (const auto& row : engine::OptimiserOptionTable()) {
    if (const auto v = row.get_override(o)) SetWireValue(&r, WireField(row), *v);
  }
  return r;
}

StatusOr<engine::OptimiserOptions> MergeOptimiser(const engine::OptimiserOptions& base,
                                                  const pb::OptimiserOptions& o,
                                                  const std::string& field) {
  VOPT_ASSIGN_OR_RETURN(engine::OptimiserOverrides v, FromProto(o, field));
  return engine::ApplyOverrides(base, v);
}

pb::OptimiserOptions ToProto(const engine::OptimiserOptions& o) { return ToProto(engine::OverridesOf(o)); }

StatusOr<SceneSettings> FromProto(const pb::SceneConfig& c, const std::string& field,
                                  const engine::OptimiserOptions& search_defaults, double auto_budget_default) {
  SceneSettings s;
  // Transfer function.
  const auto& tf = c.tf();
  const std::string tff = field + ".tf";
  if (tf.points_size() > 0) {
    s.tf_spec.points.clear();
    for (int i = 0; i < tf.points_size(); ++i) {
      const auto& p = tf.points(i);
      const std::string pf = tff + ".points[" + std::to_string(i) + "]";
      if (p.rgba_size() != 4) {
        return InvalidArgument(pf + ".rgba has " + std::to_string(p.rgba_size()) +
                               " components: expected 4");
      }
      engine::TfControlPoint cp;
      cp.x = p.x();
      for (int k = 0; k < 4; ++k) cp.rgba[k] = p.rgba(k);
      s.tf_spec.points.push_back(cp);
    }
  }
  if (tf.table_size() < 0) {
    return InvalidArgument(tff + ".table_size " + std::to_string(tf.table_size()) +
                           " invalid: must be >= 2 (0: default 256)");
  }
  if (tf.table_size() > 0) s.tf_spec.table_size = tf.table_size();
  VOPT_RETURN_IF_ERROR(NonNegative(tf.density(), tff + ".density"));
  if (tf.density() > 0) s.tf_spec.density = tf.density();
  auto built = engine::BuildTransferFunction(s.tf_spec);
  if (!built.ok()) return built.status().WithContext(tff);
  s.view.tf = std::move(built).value();

  // Camera.
  const auto& cam = c.camera();
  const std::string cf = field + ".camera";
  VOPT_RETURN_IF_ERROR(NonNegative(cam.distance(), cf + ".distance"));
  VOPT_RETURN_IF_ERROR(NonNegative(cam.fov_y_deg(), cf + ".fov_y_deg"));
  if (cam.width() < 0 || cam.width() > engine::kMaxImageSide) {
    return InvalidArgument(cf + ".width " + std::to_string(cam.width()) +
                           " invalid: must be in [1, " + std::to_string(engine::kMaxImageSide) + "] (0: default 256)");
  }
  if (cam.height() < 0 || cam.height() > engine::kMaxImageSide) {
    return InvalidArgument(cf + ".height " + std::to_string(cam.height()) +
                           " invalid: must be in [1, " + std::to_string(engine::kMaxImageSide) + "] (0: default 256)");
  }
  if (cam.distance() > 0) s.view.camera.distance = cam.distance();
  if (cam.fov_y_deg() > 0) s.view.camera.fov_y_deg = cam.fov_y_deg();
  if (cam.width() > 0) s.view.camera.width = cam.width();
  if (cam.height() > 0) s.view.camera.height = cam.height();

  // Metric.
  const auto& m = c.metric();
  const std::string mf = field + ".metric";
  engine::MetricOptions& e = s.view.metric;
  if (m.value_bins() < 0) {
    return InvalidArgument(mf + ".value_bins " + std::to_string(m.value_bins()) + " invalid: must be >= 1");
  }
  if (m.colour_levels() < 0) {
    return InvalidArgument(mf + ".colour_levels " + std::to_string(m.colour_levels()) +
                           " invalid: must be >= 1");
  }
  if (m.value_bins() > 0) e.value_bins = m.value_bins();
  if (m.colour_levels() > 0) e.colour_levels = m.colour_levels();
  VOPT_RETURN_IF_ERROR(NonNegative(m.step_factor(), mf + ".step_factor"));
  if (m.step_factor() > 0) e.step_factor = m.step_factor();
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::CountMode>(m.count(), mf + ".count"));
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::ColourMode>(m.colour(), mf + ".colour"));
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::Estimator>(m.estimator(), mf + ".estimator"));
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::NanPolicy>(m.nan_policy(), mf + ".nan_policy"));
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::Sampling>(m.sampling(), mf + ".sampling"));
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::Binning>(m.binning(), mf + ".binning"));
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::SampleOffset>(m.sample_offset(), mf + ".sample_offset"));
  if (m.count() == pb::COUNT_MODE_ALL) e.count = engine::CountMode::kAll;
  if (m.colour() == pb::COLOUR_MODE_SAMPLE) e.colour = engine::ColourMode::kSample;
  if (m.estimator() == pb::ESTIMATOR_MILLER_MADOW) e.estimator = engine::Estimator::kMillerMadow;
  if (m.estimator() == pb::ESTIMATOR_PLUGIN) e.estimator = engine::Estimator::kPlugin;
  if (m.nan_policy() == pb::NAN_POLICY_EMPTY) e.nan_policy = engine::NanPolicy::kEmpty;
  if (m.sampling() == pb::SAMPLING_FAST) e.sampling = engine::Sampling::kFast;
  // UNSPECIFIED keeps the engine's default (docs/spec.md §3-4).
  if (m.binning() == pb::BINNING_NEAREST) e.binning = engine::Binning::kNearest;
  if (m.binning() == pb::BINNING_LINEAR) e.binning = engine::Binning::kLinear;
  if (m.sample_offset() == pb::SAMPLE_OFFSET_CENTRE) e.sample_offset = engine::SampleOffset::kCentre;
  if (m.sample_offset() == pb::SAMPLE_OFFSET_R2) e.sample_offset = engine::SampleOffset::kR2;
  VOPT_RETURN_IF_ERROR(Finite(m.ert(), mf + ".ert"));
  e.ert = m.ert();
  if (m.has_fixed_range()) {
    VOPT_RETURN_IF_ERROR(Finite(m.fixed_range().lo(), mf + ".fixed_range.lo"));
    VOPT_RETURN_IF_ERROR(Finite(m.fixed_range().hi(), mf + ".fixed_range.hi"));
    e.fixed_range = true;
    e.range_lo = m.fixed_range().lo();
    e.range_hi = m.fixed_range().hi();
  }
  e.empty_space_skipping = !m.disable_empty_space_skipping();

  // Optimiser and the rest.
  VOPT_ASSIGN_OR_RETURN(s.optimiser,
                        MergeOptimiser(search_defaults, c.optimiser(), field + ".optimiser"));
  if (c.history_size() != 0) s.history_size = c.history_size();  // 0: the default
  VOPT_RETURN_IF_ERROR(KnownEnum<pb::AutoSearch>(c.auto_search(), field + ".auto_search"));
  s.auto_search = c.auto_search() == pb::AUTO_SEARCH_ALWAYS  ? model::AutoSearch::kAlways
                  : c.auto_search() == pb::AUTO_SEARCH_NEVER ? model::AutoSearch::kNever
                                                             : model::AutoSearch::kWhenWatched;
  if (c.disable_auto_best_view()) s.auto_search = model::AutoSearch::kNever;
  for (const auto& row : model::SteeringOptionTable()) {
    const auto v = WireValue(c.steering(), WireField(pb::SteeringOptions::descriptor(), row.spec.name));
    if (v) row.set(s.steering, *v);
  }
  s.auto_budget_ms = c.has_auto_budget_ms() ? c.auto_budget_ms().value() : auto_budget_default;
  // The ranges of the settings (view, optimiser, history, steering) are the
  // scene core's to check (core::ValidateSceneSettings, at create and update).
  return s;
}

pb::SceneConfig ToProto(const SceneSettings& s) {
  pb::SceneConfig c;
  auto* tf = c.mutable_tf();
  for (const auto& p : s.tf_spec.points) {
    auto* q = tf->add_points();
    q->set_x(p.x);
    for (double v : p.rgba) q->add_rgba(v);
  }
  tf->set_table_size(s.tf_spec.table_size);
  tf->set_density(s.tf_spec.density);
  auto* cam = c.mutable_camera();
  cam->set_distance(s.view.camera.distance);
  cam->set_fov_y_deg(s.view.camera.fov_y_deg);
  cam->set_width(s.view.camera.width);
  cam->set_height(s.view.camera.height);
  const auto& e = s.view.metric;
  auto* m = c.mutable_metric();
  m->set_value_bins(e.value_bins);
  m->set_colour_levels(e.colour_levels);
  m->set_step_factor(e.step_factor);
  m->set_count(e.count == engine::CountMode::kAll ? pb::COUNT_MODE_ALL : pb::COUNT_MODE_VISIBLE);
  m->set_colour(e.colour == engine::ColourMode::kSample ? pb::COLOUR_MODE_SAMPLE
                                                        : pb::COLOUR_MODE_COMPOSITE);
  // The estimator in effect, never AUTO (docs/spec.md §5).
  m->set_estimator(engine::EffectiveEstimator(e) == engine::Estimator::kPlugin ? pb::ESTIMATOR_PLUGIN
                                                                               : pb::ESTIMATOR_MILLER_MADOW);
  m->set_ert(e.ert);
  if (e.fixed_range) {
    m->mutable_fixed_range()->set_lo(e.range_lo);
    m->mutable_fixed_range()->set_hi(e.range_hi);
  }
  m->set_nan_policy(e.nan_policy == engine::NanPolicy::kEmpty ? pb::NAN_POLICY_EMPTY
                                                              : pb::NAN_POLICY_REJECT);
  m->set_sampling(e.sampling == engine::Sampling::kFast ? pb::SAMPLING_FAST : pb::SAMPLING_EXACT);
  m->set_binning(e.binning == engine::Binning::kLinear ? pb::BINNING_LINEAR : pb::BINNING_NEAREST);
  m->set_sample_offset(e.sample_offset == engine::SampleOffset::kR2 ? pb::SAMPLE_OFFSET_R2
                                                                     : pb::SAMPLE_OFFSET_CENTRE);
  m->set_disable_empty_space_skipping(!e.empty_space_skipping);
  *c.mutable_optimiser() = ToProto(s.optimiser);
  c.set_history_size(s.history_size);
  c.set_auto_search(s.auto_search == model::AutoSearch::kAlways  ? pb::AUTO_SEARCH_ALWAYS
                    : s.auto_search == model::AutoSearch::kNever ? pb::AUTO_SEARCH_NEVER
                                                                : pb::AUTO_SEARCH_WHEN_WATCHED);
  c.set_disable_auto_best_view(s.auto_search == model::AutoSearch::kNever);
  for (const auto& row : model::SteeringOptionTable()) {
    SetWireValue(c.mutable_steering(), WireField(pb::SteeringOptions::descriptor(), row.spec.name),
                 row.get(s.steering));
  }
  c.mutable_auto_budget_ms()->set_value(s.auto_budget_ms);
  return c;
}

void ToProto(const std::array<double, 3>& v, pb::Vec3* out) {
  out->set_x(v[0]);
  out->set_y(v[1]);
  out->set_z(v[2]);
}

void ToProto(const engine::CameraTerms& t, pb::CameraTerms* out) {
  ToProto(t.eye, out->mutable_eye());
  ToProto(t.focal_point, out->mutable_focal_point());
  ToProto(t.view_up, out->mutable_view_up());
  out->set_view_angle_deg(t.view_angle_deg);
}

engine::CameraTerms FromProto(const pb::CameraTerms& t) {
  engine::CameraTerms r;
  r.eye = FromProto(t.eye());
  r.focal_point = FromProto(t.focal_point());
  r.view_up = FromProto(t.view_up());
  r.view_angle_deg = t.view_angle_deg();
  return r;
}

Status CheckFinite(const pb::Vec3& v, const std::string& field) {
  VOPT_RETURN_IF_ERROR(Finite(v.x(), field + ".x"));
  VOPT_RETURN_IF_ERROR(Finite(v.y(), field + ".y"));
  return Finite(v.z(), field + ".z");
}

Status CheckGeometry(const pb::TimestepHeader& h) {
  const double sp[3] = {h.sx(), h.sy(), h.sz()};
  const char* names[3] = {"header.sx", "header.sy", "header.sz"};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(sp[i]) || sp[i] < 0) {
      return InvalidArgument(std::string(names[i]) + " " + engine::NumberText(sp[i]) +
                             " invalid: spacing must be > 0 (0: default 1)");
    }
  }
  return CheckFinite(h.origin(), "header.origin");
}

void ToProto(const engine::ViewResult& v, pb::ViewMetrics* out) {
  ToProto(v.pose, out->mutable_pose());
  out->set_mi_bits(v.mi.mi_bits);
  out->set_mi_plugin_bits(v.mi.mi_plugin_bits);
  out->set_h_x_bits(v.mi.h_x_bits);
  out->set_h_y_bits(v.mi.h_y_bits);
  out->set_h_xy_bits(v.mi.h_xy_bits);
  out->set_samples(v.mi.samples);
  out->set_occupied_cells(v.mi.occupied_cells);
  out->set_samples_marched(v.samples_marched);
  out->set_samples_skipped(v.samples_skipped);
  out->set_empty(v.mi.empty);
  out->set_elapsed_ms(v.elapsed_ms);
  if (v.camera) ToProto(*v.camera, out->mutable_camera());
  out->set_viewpoint_entropy_bits(v.mi.viewpoint_entropy_bits);
  out->set_lightness_entropy_bits(v.mi.lightness_entropy_bits);
  out->set_depth_entropy_bits(v.mi.depth_entropy_bits);
  out->set_vmi_bits(v.mi.vmi_bits);
  out->set_dds(v.mi.dds);
}

engine::ViewResult FromProto(const pb::ViewMetrics& m) {
  engine::ViewResult v;
  v.pose = FromProto(m.pose());
  v.mi.mi_bits = m.mi_bits();
  v.mi.mi_plugin_bits = m.mi_plugin_bits();
  v.mi.h_x_bits = m.h_x_bits();
  v.mi.h_y_bits = m.h_y_bits();
  v.mi.h_xy_bits = m.h_xy_bits();
  v.mi.samples = m.samples();
  v.mi.occupied_cells = m.occupied_cells();
  v.mi.empty = m.empty();
  v.samples_marched = m.samples_marched();
  v.samples_skipped = m.samples_skipped();
  v.elapsed_ms = m.elapsed_ms();
  if (m.has_camera()) v.camera = FromProto(m.camera());
  v.mi.viewpoint_entropy_bits = m.viewpoint_entropy_bits();
  v.mi.lightness_entropy_bits = m.lightness_entropy_bits();
  v.mi.depth_entropy_bits = m.depth_entropy_bits();
  v.mi.vmi_bits = m.vmi_bits();
  v.mi.dds = m.dds();
  return v;
}

StatusOr<engine::DataType> FromProto(pb::DataType t, const std::string& field) {
  switch (t) {
    case pb::DATA_TYPE_U8: return engine::DataType::kU8;
    case pb::DATA_TYPE_U16: return engine::DataType::kU16;
    case pb::DATA_TYPE_I16: return engine::DataType::kI16;
    case pb::DATA_TYPE_I32: return engine::DataType::kI32;
    case pb::DATA_TYPE_F32: return engine::DataType::kF32;
    case pb::DATA_TYPE_F64: return engine::DataType::kF64;
    default:
      return InvalidArgument(field + " " + std::to_string(static_cast<int>(t)) +
                             " invalid: expected one of DATA_TYPE_U8, U16, I16, I32, F32, F64");
  }
}

pb::DataType ToProto(engine::DataType t) {
  switch (t) {
    case engine::DataType::kU8: return pb::DATA_TYPE_U8;
    case engine::DataType::kU16: return pb::DATA_TYPE_U16;
    case engine::DataType::kI16: return pb::DATA_TYPE_I16;
    case engine::DataType::kI32: return pb::DATA_TYPE_I32;
    case engine::DataType::kF32: return pb::DATA_TYPE_F32;
    case engine::DataType::kF64: return pb::DATA_TYPE_F64;
  }
  return pb::DATA_TYPE_UNSPECIFIED;
}

Status CheckSceneName(const std::string& name, const std::string& field) {
  if (name.empty()) return InvalidArgument(field + " is empty: a scene name is required");
  if (name.size() > 128) {
    return InvalidArgument(field + " '" + engine::Printable(name, 32) + "' invalid: longer than 128 characters");
  }
  for (char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                    ch == '.' || ch == '_' || ch == '-';
    if (!ok) {
      return InvalidArgument(field + " '" + engine::Printable(name) + "' invalid: use letters, digits, '.', '_' and '-'");
    }
  }
  return Status::Ok();
}

void ToProto(const model::SteeringMove& m, const std::vector<engine::CameraTerms>& path_cameras, pb::SteeringMove* out) {
  out->set_warm(m.warm);
  if (m.warm) ToProto(m.previous, out->mutable_previous());
  out->set_moved_deg(m.moved_deg);
  out->set_switched_basin(m.switched_basin);
  out->set_turn_limited(m.turn_limited);
  out->set_searched(m.searched);
  out->set_reason(m.reason);
  out->set_local_mi_bits(m.local_bits);
  out->set_global_mi_bits(m.global_bits);
  out->set_range_bits(m.range_bits);
  for (const auto& p : m.path) ToProto(p, out->add_path());
  for (const auto& c : path_cameras) ToProto(c, out->add_path_cameras());
}

model::SteeringMove FromProto(const pb::SteeringMove& m, std::vector<engine::CameraTerms>* path_cameras) {
  model::SteeringMove r;
  r.warm = m.warm();
  r.previous = FromProto(m.previous());
  r.moved_deg = m.moved_deg();
  r.switched_basin = m.switched_basin();
  r.turn_limited = m.turn_limited();
  r.searched = m.searched();
  r.reason = m.reason();
  r.local_bits = m.local_mi_bits();
  r.global_bits = m.global_mi_bits();
  r.range_bits = m.range_bits();
  for (const auto& p : m.path()) r.path.push_back(FromProto(p));
  if (path_cameras) {
    for (const auto& c : m.path_cameras()) path_cameras->push_back(FromProto(c));
  }
  return r;
}

}  // namespace vopt::wire
