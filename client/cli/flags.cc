#include "flags.h"
#include "vopt/engine/number_text.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "vopt/engine/limits.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/transfer_function_check.h"
#include "vopt/engine/view_sets.h"

namespace vopt::cli {

using engine::InvalidArgument;

namespace {

// A finite number, or an error naming the option.
Status Finite(double v, const char* option) {
  if (!std::isfinite(v)) return InvalidArgument(std::string("option ") + option + " must be a finite number");
  return Status::Ok();
}

template <class E>
StatusOr<E> Choice(const std::string& value, const char* option,
                   const std::vector<std::pair<std::string, E>>& choices) {
  std::string names;
  for (const auto& [k, e] : choices) {
    if (value == k) return e;
    names += (names.empty() ? "" : ", ") + k;
  }
  return InvalidArgument(std::string("option ") + option + " value '" + engine::Printable(value) + "' unknown: expected " + names);
}

// "WxH" into *w and *h; the message names the option and an example.
Status ParseImageSize(const std::string& text, const char* option, const char* example, int* w, int* h) {
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", w, &x, h, &extra) != 3 || (x != 'x' && x != 'X')) {
    return engine::InvalidArgument(std::string("option ") + option + " '" + engine::Printable(text) +
                                   "' invalid: expected WxH, e.g. " + example);
  }
  return Status::Ok();
}

}  // namespace

bool Given(const CLI::Option* o) { return o != nullptr && o->count() > 0; }

StatusOr<std::pair<int, int>> ParsePngSize(const std::string& text) {
  int w = 0, h = 0;
  VOPT_RETURN_IF_ERROR(ParseImageSize(text, "--png-size", "1024x768", &w, &h));
  if (w < 1 || h < 1 || w > engine::kMaxImageSide || h > engine::kMaxImageSide) {
    return InvalidArgument("option --png-size '" + engine::Printable(text) + "' invalid: each side must be in [1, " +
                           std::to_string(engine::kMaxImageSide) + "]");
  }
  return std::make_pair(w, h);
}

StatusOr<std::pair<double, double>> ParsePair(const std::string& text, const std::string& option) {
  const auto comma = text.find_first_of(",:");
  auto bad = [&] {
    return InvalidArgument("option " + option + " value '" + engine::Printable(text) + "' invalid: expected two numbers, A,B");
  };
  if (comma == std::string::npos) return bad();
  double a = 0, b = 0;
  const std::string l = text.substr(0, comma), r = text.substr(comma + 1);
  auto [p1, e1] = std::from_chars(l.data(), l.data() + l.size(), a);
  auto [p2, e2] = std::from_chars(r.data(), r.data() + r.size(), b);
  if (e1 != std::errc() || e2 != std::errc() || p1 != l.data() + l.size() || p2 != r.data() + r.size() ||
      !std::isfinite(a) || !std::isfinite(b)) {
    return bad();
  }
  return std::make_pair(a, b);
}

void OutputFlags::Add(CLI::App* parent) {
  CLI::App* app = parent->add_option_group("Output");
  app->add_flag("--json", json, "print one JSON object on stdout (errors too: {\"error\": {code, message}})");
  app->add_flag("--quiet", quiet, "no progress bar, no warnings");
  app->add_flag("--verbose", verbose, "say which engine runs and why (e.g. the CUDA fallback)");
}

void VolumeFlags::Add(CLI::App* parent) {
  auto* f = parent->add_option("FILE", files,
                            "volume: NRRD (.nrrd/.nhdr), VTK legacy (.vtk), VTK XML image data (.vti), "
                            "MetaImage (.mha/.mhd), or raw with --dims");
  // Any count: a command that takes one refuses more with its own message,
  // and an unknown option's value is not mistaken for a second FILE.
  f->always_capture_default(false)->default_str("");
  CLI::App* app = parent->add_option_group("Volume file");
  dims_ = app->add_option("--dims", dims, "raw volume: NXxNYxNZ");
  dtype_ = app->add_option("--dtype", dtype, "raw volume: element type")
               ->check(CLI::IsMember({"u8", "u16", "i16", "i32", "f32", "f64"}));
  spacing_ = app->add_option("--spacing", spacing, "raw volume: SX,SY,SZ (default 1,1,1)");
  array_ = app->add_option("--array", array, "the point-data array to read from a file with several (VTK, .vti)");
}

std::vector<std::string> VolumeFlags::Given() const {
  std::vector<std::string> out;
  for (const auto* o : {dims_, dtype_, spacing_, array_}) {
    if (cli::Given(o)) out.push_back(o->get_name());
  }
  return out;
}

StatusOr<engine::Volume> VolumeFlags::Read(size_t i) const {
  const std::string& path = files.at(i);
  if (!cli::Given(dims_)) {
    if (cli::Given(dtype_) || cli::Given(spacing_)) return InvalidArgument("options --dtype and --spacing need --dims (raw volumes only)");
    engine::VolumeReadOptions o;
    o.array = array;
    o.refuse_ambiguous = true;  // several arrays, none active: --array names one (as vopt follow does)
    return engine::ReadVolume(path, o);
  }
  if (!array.empty()) return InvalidArgument("option --array does not apply to raw volumes (--dims)");
  engine::RawVolumeSpec spec;
  char x1 = 0, x2 = 0, extra = 0;
  if (std::sscanf(dims.c_str(), "%d%c%d%c%d%c", &spec.nx, &x1, &spec.ny, &x2, &spec.nz, &extra) != 5 || x1 != 'x' ||
      x2 != 'x') {
    return InvalidArgument("option --dims value '" + engine::Printable(dims) + "' invalid: expected NXxNYxNZ");
  }
  if (!cli::Given(dtype_)) return InvalidArgument("raw volume needs --dtype u8|u16|i16|i32|f32|f64 with --dims");
  VOPT_ASSIGN_OR_RETURN(spec.dtype, engine::ParseDataType(dtype));
  if (cli::Given(spacing_)) {
    double sx = 0, sy = 0, sz = 0;
    if (std::sscanf(spacing.c_str(), "%lf,%lf,%lf%c", &sx, &sy, &sz, &extra) != 3) {
      return InvalidArgument("option --spacing value '" + engine::Printable(spacing) + "' invalid: expected SX,SY,SZ");
    }
    spec.sx = static_cast<float>(sx);
    spec.sy = static_cast<float>(sy);
    spec.sz = static_cast<float>(sz);
  }
  return engine::ReadRawVolume(path, spec);
}

SceneFlags::SceneFlags() {
  const engine::ViewConfig d;
  width = d.camera.width;
  height = d.camera.height;
  fov = d.camera.fov_y_deg;
  distance = d.camera.distance;
  step = d.metric.step_factor;
  bins = d.metric.value_bins;
  levels = d.metric.colour_levels;
  ert = d.metric.ert;
  estimator = engine::ToString(d.metric.estimator);  // "auto"
  count = d.metric.count == engine::CountMode::kAll ? "all" : "visible";
  colour = d.metric.colour == engine::ColourMode::kSample ? "sample" : "composite";
  nan = d.metric.nan_policy == engine::NanPolicy::kEmpty ? "empty" : "reject";
  sampling = d.metric.sampling == engine::Sampling::kFast ? "fast" : "exact";
  binning = engine::ToString(d.metric.binning);
  sample_offset = engine::ToString(d.metric.sample_offset);
  engine = "auto";
}

void SceneFlags::Add(CLI::App* parent) {
  CLI::App* app = parent->add_option_group("Scene (local mode, or push creating a scene)");
  std::string presets;
  for (const auto& p : engine::Presets()) presets += (presets.empty() ? "" : "|") + p.name;
  auto add = [&](CLI::Option* o) {
    options_.push_back(o);
    return o;
  };
  add(app->add_option("--preset", preset, presets + ": image size, bins, step and search budget from the accuracy study; "
                                                    "flags given explicitly override it"));
  add(app->add_option("--tf", tf, "transfer function: the project's JSON or a ParaView preset file (default built-in)"));
  add(app->add_option("--tf-name", tf_name, "the preset to use from a ParaView file with several (exact, then case-insensitive)"));
  width_ = add(app->add_option("--width", width, "image width (pixels)"));
  height_ = add(app->add_option("--height", height, "image height (pixels)"));
  add(app->add_option("--fov", fov, "vertical field of view (degrees)"));
  add(app->add_option("--distance", distance, "camera distance in bounding radii"));
  add(app->add_option("--step", step, "ray step in units of the smallest voxel spacing"));
  add(app->add_option("--bins", bins, "value bins of the joint histogram"));
  add(app->add_option("--levels", levels, "colour levels per channel (colour bins = levels^3)"));
  add(app->add_option("--estimator", estimator, "MI estimator (auto: miller-madow, plugin under --binning linear)")
          ->check(CLI::IsMember({"auto", "miller-madow", "plugin"})));
  add(app->add_option("--binning", binning, "histogram binning: nearest (one cell) or linear (weights over 2x8 cells)")
          ->check(CLI::IsMember({"nearest", "linear"})));
  add(app->add_option("--sample-offset", sample_offset, "samples along the ray: centre (u = 0.5) or r2 (per-pixel offset)")
          ->check(CLI::IsMember({"centre", "r2"})));
  add(app->add_option("--count", count, "samples counted")->check(CLI::IsMember({"visible", "all"})));
  add(app->add_option("--colour", colour, "colour binned per sample")->check(CLI::IsMember({"composite", "sample"})));
  add(app->add_option("--ert", ert, "early ray termination opacity, in (0, 1); 0 off"));
  add(app->add_option("--range", range, "fixed value range LO:HI (default: the timestep's min and max)"));
  add(app->add_option("--nan", nan, "NaN policy")->check(CLI::IsMember({"reject", "empty"})));
  add(app->add_option("--engine", engine, "engine")->check(CLI::IsMember({"auto", "cpu", "cuda"})));
  add(app->add_option("--sampling", sampling, "exact (software trilinear) or fast (texture unit, CUDA)")
          ->check(CLI::IsMember({"exact", "fast"})));
  add(app->add_flag("--no-skip", no_skip, "turn empty-space skipping off"));
}

std::vector<std::string> SceneFlags::Given() const {
  std::vector<std::string> out;
  for (const auto* o : options_) {
    if (o->count() > 0) out.push_back(o->get_name());
  }
  return out;
}

bool SceneFlags::SizeGiven() const { return cli::Given(width_) || cli::Given(height_); }

StatusOr<SceneArgs> SceneFlags::Resolve() const {
  using namespace engine;
  SceneArgs s;
  if (!tf.empty()) {
    VOPT_ASSIGN_OR_RETURN(LoadedTransferFunction loaded, LoadTransferFunction(tf, tf_name));
    s.tf_spec = std::move(loaded.spec);
    s.tf_source = tf;
    if (!loaded.preset_name.empty()) s.tf_source += " (preset \"" + engine::Printable(loaded.preset_name) + "\")";
  } else if (!tf_name.empty()) {
    return InvalidArgument("option --tf-name needs --tf FILE (a ParaView preset file)");
  } else {
    s.tf_spec = DefaultTransferFunctionSpec();
  }
  auto built = BuildTransferFunction(s.tf_spec);
  if (!built.ok()) return built.status().WithContext(s.tf_source);
  s.config.tf = std::move(built).value();
  if (auto w = TransferFunctionWarning(s.tf_spec)) s.tf_warning = s.tf_source + ": " + *w;
  if (!preset.empty()) {
    auto p = FindPreset(preset);
    if (!p.ok()) return p.status().WithContext("option --preset");
    ApplyPreset(*p, &s.config);
  }
  // Explicit flags after the preset. A flag not given keeps the preset's (or
  // the default's) value, so only given flags are copied.
  CameraOptions& c = s.config.camera;
  MetricOptions& m = s.config.metric;
  if (GivenFlag("--width")) c.width = width;
  if (GivenFlag("--height")) c.height = height;
  if (GivenFlag("--fov")) c.fov_y_deg = fov;
  if (GivenFlag("--distance")) c.distance = distance;
  if (GivenFlag("--step")) m.step_factor = step;
  if (GivenFlag("--bins")) m.value_bins = bins;
  if (GivenFlag("--levels")) m.colour_levels = levels;
  if (GivenFlag("--ert")) m.ert = ert;
  VOPT_RETURN_IF_ERROR(Finite(fov, "--fov"));
  VOPT_RETURN_IF_ERROR(Finite(distance, "--distance"));
  VOPT_RETURN_IF_ERROR(Finite(step, "--step"));
  VOPT_RETURN_IF_ERROR(Finite(ert, "--ert"));
  VOPT_RETURN_IF_ERROR(ResolveBinning(m));
  VOPT_ASSIGN_OR_RETURN(m.count, Choice(count, "--count",
                                        std::vector<std::pair<std::string, CountMode>>{
                                            {"visible", CountMode::kVisible}, {"all", CountMode::kAll}}));
  VOPT_ASSIGN_OR_RETURN(m.colour, Choice(colour, "--colour",
                                         std::vector<std::pair<std::string, ColourMode>>{
                                             {"composite", ColourMode::kComposite}, {"sample", ColourMode::kSample}}));
  VOPT_ASSIGN_OR_RETURN(m.nan_policy, Choice(nan, "--nan",
                                             std::vector<std::pair<std::string, NanPolicy>>{
                                                 {"reject", NanPolicy::kReject}, {"empty", NanPolicy::kEmpty}}));
  VOPT_ASSIGN_OR_RETURN(m.sampling, Choice(sampling, "--sampling",
                                           std::vector<std::pair<std::string, Sampling>>{
                                               {"exact", Sampling::kExact}, {"fast", Sampling::kFast}}));
  VOPT_ASSIGN_OR_RETURN(s.engine_kind, Choice(engine, "--engine",
                                              std::vector<std::pair<std::string, EngineKind>>{
                                                  {"auto", EngineKind::kAuto},
                                                  {"cpu", EngineKind::kCpu},
                                                  {"cuda", EngineKind::kCuda}}));
  if (!range.empty()) {
    VOPT_ASSIGN_OR_RETURN(auto lohi, ParsePair(range, "--range"));
    m.fixed_range = true;
    m.range_lo = lohi.first;
    m.range_hi = lohi.second;
  }
  if (no_skip) m.empty_space_skipping = false;
  VOPT_RETURN_IF_ERROR(ValidateViewConfig(s.config));
  return s;
}

bool SceneFlags::GivenFlag(const char* name) const {
  for (const auto* o : options_) {
    if (o->get_name() == name) return o->count() > 0;
  }
  return false;
}

Status SceneFlags::ResolveBinning(engine::MetricOptions& m) const {
  using engine::Binning, engine::Estimator, engine::SampleOffset;
  if (GivenFlag("--estimator")) {
    VOPT_ASSIGN_OR_RETURN(m.estimator, Choice(estimator, "--estimator",
                                              std::vector<std::pair<std::string, Estimator>>{
                                                  {"auto", Estimator::kAuto},
                                                  {"miller-madow", Estimator::kMillerMadow},
                                                  {"plugin", Estimator::kPlugin}}));
  }
  if (GivenFlag("--binning")) {
    VOPT_ASSIGN_OR_RETURN(m.binning, Choice(binning, "--binning",
                                            std::vector<std::pair<std::string, Binning>>{
                                                {"nearest", Binning::kNearest}, {"linear", Binning::kLinear}}));
  }
  if (GivenFlag("--sample-offset")) {
    VOPT_ASSIGN_OR_RETURN(m.sample_offset, Choice(sample_offset, "--sample-offset",
                                                  std::vector<std::pair<std::string, SampleOffset>>{
                                                      {"centre", SampleOffset::kCentre}, {"r2", SampleOffset::kR2}}));
  }
  return Status::Ok();
}

const std::vector<CompositeSearchFlag>& CompositeSearchFlags() {
  static const std::vector<CompositeSearchFlag> flags = {
      {"--scan-res WxH", {"scan_width", "scan_height"}, "0x0",
       "the scan's image (0x0: the query's; another size only picks the starts)"},
      {"--minimize", {"objective"}, "maximize", "take the lowest MI as best (objective minimize)"},
  };
  return flags;
}

void OptimiserFlags::Add(CLI::App* parent, bool with_from) {
  CLI::App* app = parent->add_option_group("Search");
  const engine::OptimiserOptions d;
  for (const auto& row : engine::OptimiserOptionTable()) {
    const engine::OptionSpec& s = row.spec;
    if (s.flag == nullptr) continue;
    RowFlag& f = rows_.emplace_back();
    f.row = &row;
    if (s.type == engine::OptionType::kBool) {
      f.option = app->add_flag(s.flag, f.on, s.doc);
    } else {
      const std::string help =
          std::string(s.doc) + " (" + engine::DomainText(s) + (*s.note ? std::string("; ") + s.note : "") + ")";
      f.option = app->add_option(s.flag, f.text, help)->type_name(s.type == engine::OptionType::kInt ? "INT" : "FLOAT")->default_str(engine::ValueText(s, row.get(d)));
    }
  }
  scan_res_ = app->add_option("--scan-res", scan_res, CompositeSearchFlags()[0].doc)->default_str("0x0");
  minimize_ = app->add_flag("--minimize", minimize, CompositeSearchFlags()[1].doc);
  if (with_from) app->add_option("--from", from, "an extra start THETA,PHI (radians)");
}

StatusOr<engine::OptimiserOverrides> OptimiserFlags::Overrides(const std::string& preset,
                                                               engine::EngineKind kind) const {
  engine::OptimiserOverrides o;
  if (!preset.empty()) {
    auto p = engine::FindPreset(preset, kind);
    if (!p.ok()) return p.status().WithContext("option --preset");
    o = engine::SearchOverrides(*p);
  }
  for (const RowFlag& f : rows_) {
    if (!Given(f.option)) continue;
    if (f.row->spec.type == engine::OptionType::kBool) {
      f.row->set_override(o, f.on ? 1.0 : 0.0);
      continue;
    }
    VOPT_ASSIGN_OR_RETURN(double v, engine::ParseValue(f.row->spec, f.text, std::string("option ") + f.row->spec.flag));
    f.row->set_override(o, v);
  }
  if (Given(scan_res_)) {
    int w = 0, h = 0;
    VOPT_RETURN_IF_ERROR(ParseImageSize(scan_res, "--scan-res", "64x64 (0x0: the query's image)", &w, &h));
    for (const auto& [name, v] : {std::pair{"scan_width", w}, std::pair{"scan_height", h}}) {
      const auto* row = engine::FindOptimiserOption(name);
      VOPT_RETURN_IF_ERROR(engine::CheckValue(row->spec, v, std::string("option --scan-res ") + name));
      row->set_override(o, v);
    }
  }
  if (Given(minimize_)) o.objective = engine::Objective::kMinimize;
  return o;
}

StatusOr<std::vector<engine::Pose>> OptimiserFlags::Seeds() const {
  std::vector<engine::Pose> seeds;
  if (!from.empty()) {
    VOPT_ASSIGN_OR_RETURN(auto tp, ParsePair(from, "--from"));
    seeds.push_back({tp.first, tp.second});
  }
  return seeds;
}

ReferenceFlags::ReferenceFlags() {
  const engine::ReferenceOptions d;
  views = d.scan_views;
  starts = d.refine_starts;
  setting_res = std::to_string(engine::kSettingReferenceSide) + "x" + std::to_string(engine::kSettingReferenceSide);
  setting_step = d.setting_step_factor;
}

void ReferenceFlags::Add(CLI::App* parent) {
  CLI::App* app = parent->add_option_group("Reference scan (regret)");
  app->add_flag("--reference", on, "also run a dense reference scan and report the answer's regret");
  app->add_option("--reference-views", views, "views of the reference Fibonacci scan");
  app->add_option("--reference-starts", starts, "local searches refining the reference scan's best views");
  app->add_flag("--setting-error", setting,
                "with the reference: the same scan under a finer configuration (--setting-res, --setting-step) "
                "and the answer's regret against it");
  app->add_option("--setting-res", setting_res, "the setting error's image WxH");
  app->add_option("--setting-step", setting_step, "the setting error's ray step (units of the smallest spacing)");
}

StatusOr<std::optional<engine::ReferenceOptions>> ReferenceFlags::Options() const {
  if (setting && !on) return engine::InvalidArgument("option --setting-error needs --reference");
  if (!on) return std::optional<engine::ReferenceOptions>();
  engine::ReferenceOptions r;
  r.scan_views = views;
  r.refine_starts = starts;
  if (setting) {
    VOPT_RETURN_IF_ERROR(ParseImageSize(setting_res, "--setting-res", "1024x1024", &r.setting_width, &r.setting_height));
    VOPT_RETURN_IF_ERROR(Finite(setting_step, "--setting-step"));
    r.setting_step_factor = setting_step;
  }
  VOPT_RETURN_IF_ERROR(engine::ValidateReferenceOptions(r).WithContext("option --reference"));
  return std::optional<engine::ReferenceOptions>(r);
}

void ViewSetFlags::Add(CLI::App* parent) {
  CLI::App* app = parent->add_option_group("View set");
  grid_ = app->add_option("--grid", grid, "grid view set NTHETAxNPHI");
  fibonacci_ = app->add_option("--fibonacci", fibonacci, "Fibonacci view set of N views (instead of --grid)");
  fibonacci_->excludes(grid_);
}

StatusOr<ViewSetFlags::Set> ViewSetFlags::Resolve() const {
  Set s;
  if (Given(fibonacci_)) {
    if (fibonacci < 1 || fibonacci > engine::kMaxMapViews) {
      return InvalidArgument("option --fibonacci value " + std::to_string(fibonacci) + " invalid: must be in [1, " +
                             std::to_string(engine::kMaxMapViews) + "]");
    }
    s.name = "fibonacci";
    s.n = fibonacci;
    s.label = std::to_string(fibonacci);
    s.poses = engine::FibonacciViews(fibonacci);
    return s;
  }
  char x = 0, extra = 0;
  if (std::sscanf(grid.c_str(), "%d%c%d%c", &s.n_theta, &x, &s.n_phi, &extra) != 3 || (x != 'x' && x != 'X') ||
      s.n_theta < 1 || s.n_phi < 1 || static_cast<long long>(s.n_theta) * s.n_phi > engine::kMaxMapViews) {
    return InvalidArgument("option --grid value '" + engine::Printable(grid) +
                           "' invalid: expected NTHETAxNPHI, e.g. 36x36, at most " +
                           std::to_string(engine::kMaxMapViews) + " views");
  }
  s.name = "grid";
  s.label = std::to_string(s.n_theta) + "x" + std::to_string(s.n_phi);
  s.poses = engine::GridViews(s.n_theta, s.n_phi);
  return s;
}

void PoseFlags::Add(CLI::App* parent, bool required) {
  CLI::App* app = parent->add_option_group("Pose");
  theta_ = app->add_option("--theta", theta, "yaw about +y (radians; degrees with --deg)");
  phi_ = app->add_option("--phi", phi, "pitch from the xz-plane (radians; degrees with --deg)");
  if (required) {
    theta_->required();
    phi_->required();
  }
  theta_->needs(phi_);
  phi_->needs(theta_);
}

bool PoseFlags::given() const { return Given(theta_); }

CLI::Option* AddDegreesFlag(CLI::App* app, bool* deg) {
  return app->add_flag("--deg", *deg, "the angles given (--theta, --phi, --from) are degrees, not radians");
}

StatusOr<engine::Pose> PoseFromAngles(double theta, double phi, bool deg, const std::string& flags,
                                      std::string* warning) {
  warning->clear();
  if (!std::isfinite(theta) || !std::isfinite(phi)) {
    return InvalidArgument("option " + flags + " invalid: angles must be finite numbers");
  }
  if (deg) return engine::Pose{theta * M_PI / 180.0, phi * M_PI / 180.0};
  const bool big_theta = std::fabs(theta) > 2 * M_PI, big_phi = std::fabs(phi) > M_PI / 2;
  if (big_theta || big_phi) {
    const engine::Pose c = engine::CanonicalPose({theta, phi});
    char b[320];
    std::snprintf(b, sizeof b,
                  "option %s read as radians, but %s%s%s %s like degrees: the view is theta %.4f phi %.4f "
                  "(radians, wrapped; %.1f and %.1f degrees); add --deg if you meant degrees",
                  flags.c_str(), big_theta ? "|theta| > 2*pi" : "", big_theta && big_phi ? " and " : "",
                  big_phi ? "|phi| > pi/2" : "", big_theta && big_phi ? "look" : "looks", c.theta, c.phi,
                  c.theta * 180.0 / M_PI, c.phi * 180.0 / M_PI);
    *warning = b;
  }
  return engine::Pose{theta, phi};
}

void RemoteFlags::Add(CLI::App* parent, bool with_scene) {
  CLI::App* app = parent->add_option_group("Remote (a scene on a vopt-server)");
  app->add_option("--server", server, "vopt-server address HOST:PORT or unix:PATH (default $VOPT_SERVER)");
  if (with_scene) app->add_option("--scene", scene, "the scene on the server (remote mode)");
  app->add_option("--token-file", token_file, "bearer token file (default $VOPT_TOKEN)");
  app->add_option("--tls-ca", tls_ca, "the server's root certificate (PEM) for TLS");
  app->add_option("--tls-cert", tls_cert, "this client's certificate (PEM), with --tls-key, for a server that asks one (--tls-client-ca)");
  app->add_option("--tls-key", tls_key, "this client's private key (PEM), with --tls-cert");
  app->add_option("--timeout", timeout, "deadline of each call (seconds)");
}

StatusOr<std::string> RemoteFlags::Address() const {
  if (!server.empty()) return server;
  const char* env = std::getenv("VOPT_SERVER");
  if (env == nullptr || *env == '\0') return InvalidArgument("no server: give --server ADDR or set VOPT_SERVER");
  return std::string(env);
}

}  // namespace vopt::cli
