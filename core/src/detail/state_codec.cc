#include "detail/state_codec.h"

#include <cstdio>
#include <cstring>
#include <string_view>
#include <type_traits>

#include "vopt/engine/crc32c.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt::core::detail {

using engine::Status;
using engine::StatusOr;

namespace {

class Writer {
 public:
  template <class T>
  void Put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void PutEnum(int v) { Put<int32_t>(v); }
  void PutString(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size()));
    out_ += s;
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(std::span<const char> in, const std::string& file) : in_(in), file_(file) {}
  template <class T>
  T Get() {
    static_assert(std::is_arithmetic_v<T>);
    T v{};
    if (in_.size() - pos_ < sizeof v) {
      short_ = true;
      return v;
    }
    std::memcpy(&v, in_.data() + pos_, sizeof v);
    pos_ += sizeof v;
    return v;
  }
  // An enum of `count` values; out of range marks the record bad.
  template <class E>
  E GetEnum(int count, const char* what) {
    const int32_t v = Get<int32_t>();
    if (v < 0 || v >= count) {
      if (bad_.empty()) bad_ = std::string(what) + " " + std::to_string(v) + " unknown";
      return E{};
    }
    return static_cast<E>(v);
  }
  std::string GetString() {
    const uint32_t n = Get<uint32_t>();
    if (in_.size() - pos_ < n) {
      short_ = true;
      return {};
    }
    std::string s(in_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  std::span<const char> Rest() const { return in_.subspan(pos_); }
  size_t pos() const { return pos_; }
  void MarkBad(std::string why) {
    if (bad_.empty()) bad_ = std::move(why);
  }
  // OK, or DATA_LOSS naming the file; with `all`, trailing bytes are damage too.
  Status Check(bool all) const {
    if (short_) return engine::DataLoss("'" + file_ + "' damaged: the record ends early");
    if (!bad_.empty()) return engine::DataLoss("'" + file_ + "' damaged: " + bad_);
    if (all && pos_ != in_.size()) {
      return engine::DataLoss("'" + file_ + "' damaged: " + std::to_string(in_.size() - pos_) + " bytes after the record");
    }
    return Status::Ok();
  }

 private:
  std::span<const char> in_;
  const std::string& file_;
  size_t pos_ = 0;
  bool short_ = false;
  std::string bad_;
};

// The optimiser's rows (engine::OptimiserOptionTable()) of versions 1 and 2
// in the record's order, each as its type's fixed width: int32 (kInt, and
// kChoice as an enum), double, uint8 (kBool). Since version 3 every other
// row follows at the end by name (NamedOptions): a row the table gains is
// written there with no new version.
constexpr const char* kOptimiserBeforeSeeds[] = {"objective",  "coarse_views", "scan_width",   "scan_height",
                                                 "plane_views", "starts",       "basin_sep_deg"};
constexpr const char* kOptimiserAfterSeeds[] = {"max_evals",    "evals_per_start", "prune_rounds",    "prune_margin",
                                                "polish_evals", "tol_deg",         "initial_step_deg", "speculate"};

const engine::OptimiserOptionRow& OptimiserRow(const char* name) { return *engine::FindOptimiserOption(name); }

bool Positional(std::string_view name) {
  for (const char* n : kOptimiserBeforeSeeds) {
    if (name == n) return true;
  }
  for (const char* n : kOptimiserAfterSeeds) {
    if (name == n) return true;
  }
  return false;
}

// Version 3: a count, then (name, value as a double) for every row not
// written by position.
void PutNamedOptions(Writer& w, const engine::OptimiserOptions& o) {
  std::vector<const engine::OptimiserOptionRow*> named;
  for (const auto& row : engine::OptimiserOptionTable()) {
    if (!Positional(row.spec.name)) named.push_back(&row);
  }
  w.Put<uint32_t>(static_cast<uint32_t>(named.size()));
  for (const auto* row : named) {
    w.PutString(row->spec.name);
    w.Put<double>(row->get(o));
  }
}

// A name the table lacks (a newer version's file) or a value outside the
// row's domain marks the record bad.
void GetNamedOptions(Reader& r, engine::OptimiserOptions& o) {
  const uint32_t n = r.Get<uint32_t>();
  for (uint32_t i = 0; i < n && r.Check(false).ok(); ++i) {
    const std::string name = r.GetString();
    const double v = r.Get<double>();
    const engine::OptimiserOptionRow* row = engine::FindOptimiserOption(name);
    if (row == nullptr || Positional(name)) {
      r.MarkBad("optimiser option '" + engine::Printable(name) + "' unknown (a newer version's file?)");
      continue;
    }
    if (!engine::CheckValue(row->spec, v, "optimiser." + name).ok()) {
      r.MarkBad("optimiser option " + name + " " + engine::NumberText(v) + " out of its domain");
      continue;
    }
    row->set(o, v);
  }
}

void PutOption(Writer& w, const engine::OptimiserOptionRow& row, const engine::OptimiserOptions& o) {
  const double v = row.get(o);
  switch (row.spec.type) {
    case engine::OptionType::kInt:
    case engine::OptionType::kChoice:
      w.Put<int32_t>(static_cast<int32_t>(v));
      break;
    case engine::OptionType::kDouble:
      w.Put<double>(v);
      break;
    case engine::OptionType::kBool:
      w.Put<uint8_t>(v != 0.0);
      break;
  }
}

void GetOption(Reader& r, const engine::OptimiserOptionRow& row, engine::OptimiserOptions& o) {
  switch (row.spec.type) {
    case engine::OptionType::kInt:
      row.set(o, r.Get<int32_t>());
      break;
    case engine::OptionType::kChoice:
      row.set(o, static_cast<double>(r.GetEnum<int>(static_cast<int>(row.spec.choices.size()), row.spec.name)));
      break;
    case engine::OptionType::kDouble:
      row.set(o, r.Get<double>());
      break;
    case engine::OptionType::kBool:
      row.set(o, r.Get<uint8_t>() != 0 ? 1.0 : 0.0);
      break;
  }
}

void PutSettings(Writer& w, const SceneSettings& s) {
  const auto& tf = s.tf_spec;
  w.Put<int32_t>(tf.table_size);
  w.Put<double>(tf.density);
  w.Put<uint32_t>(static_cast<uint32_t>(tf.points.size()));
  for (const auto& p : tf.points) {
    w.Put<double>(p.x);
    for (double c : p.rgba) w.Put<double>(c);
  }
  const auto& cam = s.view.camera;
  w.Put<double>(cam.distance);
  w.Put<double>(cam.fov_y_deg);
  w.Put<int32_t>(cam.width);
  w.Put<int32_t>(cam.height);
  const auto& m = s.view.metric;
  w.Put<int32_t>(m.value_bins);
  w.Put<int32_t>(m.colour_levels);
  w.Put<double>(m.step_factor);
  w.PutEnum(static_cast<int>(m.count));
  w.PutEnum(static_cast<int>(m.colour));
  w.PutEnum(static_cast<int>(m.estimator));
  w.Put<double>(m.ert);
  w.Put<uint8_t>(m.fixed_range);
  w.Put<double>(m.range_lo);
  w.Put<double>(m.range_hi);
  w.PutEnum(static_cast<int>(m.nan_policy));
  w.Put<uint8_t>(m.empty_space_skipping);
  w.PutEnum(static_cast<int>(m.sampling));
  const auto& o = s.optimiser;
  for (const char* name : kOptimiserBeforeSeeds) PutOption(w, OptimiserRow(name), o);
  w.Put<uint32_t>(static_cast<uint32_t>(o.seeds.size()));
  for (const auto& p : o.seeds) {
    w.Put<double>(p.theta);
    w.Put<double>(p.phi);
  }
  for (const char* name : kOptimiserAfterSeeds) PutOption(w, OptimiserRow(name), o);
  const auto& st = s.steering;
  w.Put<double>(st.switch_margin);
  w.Put<double>(st.max_turn_deg);
  w.Put<int32_t>(st.path_points);
  w.Put<double>(st.min_change);
  w.Put<int32_t>(s.history_size);
  w.PutEnum(static_cast<int>(s.auto_search));
  w.PutEnum(static_cast<int>(m.binning));  // version 2
  w.PutEnum(static_cast<int>(m.sample_offset));
  w.Put<double>(s.auto_budget_ms);  // version 3
  PutNamedOptions(w, o);
}

void GetSettings(Reader& r, SceneSettings& s, int version) {
  auto& tf = s.tf_spec;
  tf.table_size = r.Get<int32_t>();
  tf.density = r.Get<double>();
  const uint32_t points = r.Get<uint32_t>();
  tf.points.clear();
  for (uint32_t i = 0; i < points && r.Check(false).ok(); ++i) {
    engine::TfControlPoint p;
    p.x = r.Get<double>();
    for (double& c : p.rgba) c = r.Get<double>();
    tf.points.push_back(p);
  }
  auto& cam = s.view.camera;
  cam.distance = r.Get<double>();
  cam.fov_y_deg = r.Get<double>();
  cam.width = r.Get<int32_t>();
  cam.height = r.Get<int32_t>();
  auto& m = s.view.metric;
  m.value_bins = r.Get<int32_t>();
  m.colour_levels = r.Get<int32_t>();
  m.step_factor = r.Get<double>();
  m.count = r.GetEnum<engine::CountMode>(2, "count mode");
  m.colour = r.GetEnum<engine::ColourMode>(2, "colour mode");
  m.estimator = r.GetEnum<engine::Estimator>(3, "estimator");
  m.ert = r.Get<double>();
  m.fixed_range = r.Get<uint8_t>() != 0;
  m.range_lo = r.Get<double>();
  m.range_hi = r.Get<double>();
  m.nan_policy = r.GetEnum<engine::NanPolicy>(2, "nan policy");
  m.empty_space_skipping = r.Get<uint8_t>() != 0;
  m.sampling = r.GetEnum<engine::Sampling>(2, "sampling");
  auto& o = s.optimiser;
  for (const char* name : kOptimiserBeforeSeeds) GetOption(r, OptimiserRow(name), o);
  const uint32_t seeds = r.Get<uint32_t>();
  o.seeds.clear();
  for (uint32_t i = 0; i < seeds && r.Check(false).ok(); ++i) {
    engine::Pose p;
    p.theta = r.Get<double>();
    p.phi = r.Get<double>();
    o.seeds.push_back(p);
  }
  for (const char* name : kOptimiserAfterSeeds) GetOption(r, OptimiserRow(name), o);
  auto& st = s.steering;
  st.switch_margin = r.Get<double>();
  st.max_turn_deg = r.Get<double>();
  st.path_points = r.Get<int32_t>();
  st.min_change = r.Get<double>();
  s.history_size = r.Get<int32_t>();
  s.auto_search = r.GetEnum<AutoSearch>(3, "auto search");
  if (version < 2) {
    // Version 1 scenes were measured with the paper's estimator, the only
    // one then: they keep it (docs/service.md, "State directory").
    m.binning = engine::Binning::kNearest;
    m.sample_offset = engine::SampleOffset::kCentre;
    return;
  }
  m.binning = r.GetEnum<engine::Binning>(2, "binning");
  m.sample_offset = r.GetEnum<engine::SampleOffset>(2, "sample offset");
  if (version < 3) return;  // the budgets' defaults
  s.auto_budget_ms = r.Get<double>();
  GetNamedOptions(r, o);
}

}  // namespace

std::string EncodeScene(const SceneRecord& rec) {
  Writer w;
  w.PutString(rec.name);
  w.Put<int64_t>(rec.created_unix_ms);
  PutSettings(w, rec.settings);
  return w.take();
}

StatusOr<SceneRecord> DecodeScene(std::span<const char> payload, const std::string& file, int version) {
  Reader r(payload, file);
  SceneRecord rec;
  rec.name = r.GetString();
  rec.created_unix_ms = r.Get<int64_t>();
  GetSettings(r, rec.settings, version);
  VOPT_RETURN_IF_ERROR(r.Check(/*all=*/true));
  auto tf = engine::BuildTransferFunction(rec.settings.tf_spec);
  if (!tf.ok()) return engine::DataLoss("'" + file + "' damaged: transfer function: " + tf.status().message());
  rec.settings.view.tf = std::move(tf).value();
  if (Status s = ValidateSceneSettings(rec.settings); !s.ok()) {
    return engine::DataLoss("'" + file + "' damaged: " + s.message());
  }
  return rec;
}

std::string EncodeTimestepHeader(const std::string& scene, const TimestepMeta& meta, int64_t received_unix_ms,
                                 const engine::Volume& v) {
  Writer w;
  w.PutString(scene);
  w.Put<int64_t>(meta.step);
  w.PutEnum(static_cast<int>(meta.dtype));
  w.Put<uint64_t>(meta.bytes);
  w.Put<uint8_t>(meta.crc32c.has_value());
  w.Put<uint32_t>(meta.crc32c.value_or(0));
  w.Put<int64_t>(received_unix_ms);
  w.Put<int32_t>(v.nx);
  w.Put<int32_t>(v.ny);
  w.Put<int32_t>(v.nz);
  w.Put<float>(v.sx);
  w.Put<float>(v.sy);
  w.Put<float>(v.sz);
  w.Put<double>(v.ox);
  w.Put<double>(v.oy);
  w.Put<double>(v.oz);
  w.Put<uint64_t>(v.voxel_count());
  std::string head = w.take();
  const uint32_t crc = Crc32c(head.data(), head.size());
  head.append(reinterpret_cast<const char*>(&crc), sizeof crc);
  return head;
}

StatusOr<TimestepRecord> DecodeTimestep(std::span<const char> payload, const std::string& file, int version,
                                        const std::string& scene) {
  Reader r(payload, file);
  TimestepRecord t;
  if (version >= 2) t.scene = r.GetString();
  t.meta.step = r.Get<int64_t>();
  t.meta.dtype = r.GetEnum<engine::DataType>(6, "data type");
  t.meta.bytes = r.Get<uint64_t>();
  const bool has_crc = r.Get<uint8_t>() != 0;
  const uint32_t crc = r.Get<uint32_t>();
  if (has_crc) t.meta.crc32c = crc;
  t.received_unix_ms = r.Get<int64_t>();
  auto& v = t.volume;
  v.nx = r.Get<int32_t>();
  v.ny = r.Get<int32_t>();
  v.nz = r.Get<int32_t>();
  v.sx = r.Get<float>();
  v.sy = r.Get<float>();
  v.sz = r.Get<float>();
  v.ox = r.Get<double>();
  v.oy = r.Get<double>();
  v.oz = r.Get<double>();
  const uint64_t count = r.Get<uint64_t>();
  if (version >= 2) {
    const size_t head = r.pos();
    const uint32_t stored = r.Get<uint32_t>();
    VOPT_RETURN_IF_ERROR(r.Check(/*all=*/false));
    if (const uint32_t crc = Crc32c(payload.data(), head); crc != stored) {
      char b[80];
      std::snprintf(b, sizeof b, "header CRC-32C %08x, the file says %08x", crc, stored);
      return engine::DataLoss("'" + file + "' damaged: " + b);
    }
    if (t.scene != scene) {
      return engine::DataLoss("'" + file + "' holds a timestep of scene '" + engine::Printable(t.scene) +
                              "', expected scene '" + engine::Printable(scene) + "' (copied from another scene?)");
    }
  }
  VOPT_RETURN_IF_ERROR(r.Check(/*all=*/false));
  if (v.nx < 1 || v.ny < 1 || v.nz < 1 || count != v.voxel_count()) {
    return engine::DataLoss("'" + file + "' damaged: dims " + std::to_string(v.nx) + "x" + std::to_string(v.ny) + "x" +
                            std::to_string(v.nz) + " and " + std::to_string(count) + " values disagree");
  }
  const auto rest = r.Rest();
  if (rest.size() != count * sizeof(float)) {
    return engine::DataLoss("'" + file + "' damaged: " + std::to_string(rest.size()) + " value bytes for " +
                            std::to_string(count) + " values");
  }
  v.data.resize(count);
  std::memcpy(v.data.data(), rest.data(), rest.size());
  return t;
}

}  // namespace vopt::core::detail
