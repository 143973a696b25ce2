#include "options.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/view_sets.h"

namespace vopt::cli {

using engine::InvalidArgument;

bool IsBooleanOption(const std::string& name) {
  static const std::set<std::string> kBooleans = {
      "json",    "quiet", "minimize", "reference", "no-skip", "help", "progress",
      // remote mode only
      "best", "latest", "no-warm-start", "no-auto-best"};
  return kBooleans.count(name) > 0;
}

StatusOr<Args> Args::Parse(const std::vector<std::string>& argv) {
  Args a;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& s = argv[i];
    if (s.size() < 3 || s.rfind("--", 0) != 0) {
      a.positional_.push_back(s);
      continue;
    }
    std::string name = s.substr(2), value;
    const auto eq = name.find('=');
    const bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (IsBooleanOption(name)) {
      if (inline_value) return InvalidArgument("option --" + name + " takes no value");
      a.flags_.insert(name);
      continue;
    }
    if (!inline_value) {
      if (i + 1 >= argv.size()) return InvalidArgument("option --" + name + " needs a value");
      value = argv[++i];
    }
    if (a.values_.count(name)) return InvalidArgument("option --" + name + " given twice");
    a.values_[name] = value;
  }
  return a;
}

bool Args::Flag(const std::string& name) {
  used_.insert(name);
  return flags_.count(name) > 0;
}

std::optional<std::string> Args::Value(const std::string& name) {
  used_.insert(name);
  auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

StatusOr<double> Args::Double(const std::string& name, double fallback) {
  auto v = Value(name);
  if (!v) return fallback;
  double d = 0;
  const char* b = v->data();
  const char* e = b + v->size();
  auto [p, ec] = std::from_chars(b, e, d);
  if (ec != std::errc() || p != e || !std::isfinite(d)) {
    return InvalidArgument("option --" + name + " value '" + *v + "' is not a finite number");
  }
  return d;
}

StatusOr<int> Args::Int(const std::string& name, int fallback) {
  auto v = Value(name);
  if (!v) return fallback;
  int d = 0;
  const char* b = v->data();
  const char* e = b + v->size();
  auto [p, ec] = std::from_chars(b, e, d);
  if (ec != std::errc() || p != e) {
    return InvalidArgument("option --" + name + " value '" + *v + "' is not an integer");
  }
  return d;
}

Status Args::CheckAllUsed() const {
  for (const auto& [k, v] : values_) {
    if (!used_.count(k)) return InvalidArgument("unknown option --" + k);
  }
  for (const auto& k : flags_) {
    if (!used_.count(k)) return InvalidArgument("option --" + k + " does not apply to this command");
  }
  return Status::Ok();
}

StatusOr<std::optional<engine::RawVolumeSpec>> ParseRawVolumeArgs(Args& args) {
  using engine::RawVolumeSpec;
  auto dims = args.Value("dims");
  if (!dims) {
    if (args.Value("dtype") || args.Value("spacing")) {
      return InvalidArgument("options --dtype and --spacing need --dims (raw volumes only)");
    }
    return std::optional<RawVolumeSpec>();
  }
  RawVolumeSpec spec;
  char x1 = 0, x2 = 0, extra = 0;
  if (std::sscanf(dims->c_str(), "%d%c%d%c%d%c", &spec.nx, &x1, &spec.ny, &x2, &spec.nz, &extra) != 5 ||
      x1 != 'x' || x2 != 'x') {
    return InvalidArgument("option --dims value '" + *dims + "' invalid: expected NXxNYxNZ");
  }
  auto dtype = args.Value("dtype");
  if (!dtype) return InvalidArgument("raw volume needs --dtype u8|u16|i16|i32|f32|f64 with --dims");
  VOPT_ASSIGN_OR_RETURN(spec.dtype, engine::ParseDataType(*dtype));
  if (auto s = args.Value("spacing")) {
    double sx = 0, sy = 0, sz = 0;
    if (std::sscanf(s->c_str(), "%lf,%lf,%lf%c", &sx, &sy, &sz, &extra) != 3) {
      return InvalidArgument("option --spacing value '" + *s + "' invalid: expected SX,SY,SZ");
    }
    spec.sx = static_cast<float>(sx);
    spec.sy = static_cast<float>(sy);
    spec.sz = static_cast<float>(sz);
  }
  return std::optional<RawVolumeSpec>(spec);
}

StatusOr<engine::Volume> ReadVolumeArgs(Args& args, const std::string& path) {
  VOPT_ASSIGN_OR_RETURN(auto raw, ParseRawVolumeArgs(args));
  return raw ? engine::ReadRawVolume(path, *raw) : engine::ReadVolume(path);
}

StatusOr<std::pair<double, double>> ParsePair(const std::string& text, const std::string& option) {
  const auto comma = text.find_first_of(",:");
  auto bad = [&] {
    return InvalidArgument("option --" + option + " value '" + text +
                           "' invalid: expected two numbers, A,B");
  };
  if (comma == std::string::npos) return bad();
  double a = 0, b = 0;
  const std::string l = text.substr(0, comma), r = text.substr(comma + 1);
  auto [p1, e1] = std::from_chars(l.data(), l.data() + l.size(), a);
  auto [p2, e2] = std::from_chars(r.data(), r.data() + r.size(), b);
  if (e1 != std::errc() || e2 != std::errc() || p1 != l.data() + l.size() ||
      p2 != r.data() + r.size() || !std::isfinite(a) || !std::isfinite(b)) {
    return bad();
  }
  return std::make_pair(a, b);
}

namespace {

template <class E>
StatusOr<E> Choice(Args& args, const std::string& name, E fallback,
                   const std::vector<std::pair<std::string, E>>& choices) {
  auto v = args.Value(name);
  if (!v) return fallback;
  std::string names;
  for (const auto& [k, e] : choices) {
    if (*v == k) return e;
    names += (names.empty() ? "" : ", ") + k;
  }
  return InvalidArgument("option --" + name + " value '" + *v + "' unknown: expected " + names);
}

}  // namespace

StatusOr<std::optional<engine::Preset>> ParsePreset(Args& args) {
  auto name = args.Value("preset");
  if (!name) return std::optional<engine::Preset>();
  auto p = engine::FindPreset(*name);
  if (!p.ok()) return p.status().WithContext("option --preset");
  return std::optional<engine::Preset>(std::move(p).value());
}

StatusOr<SceneArgs> ParseSceneArgs(Args& args) {
  using namespace engine;
  SceneArgs s;
  if (auto tf = args.Value("tf")) {
    VOPT_ASSIGN_OR_RETURN(s.tf_spec, ReadTransferFunction(*tf));
    s.tf_source = *tf;
  } else {
    s.tf_spec = DefaultTransferFunctionSpec();
  }
  auto built = BuildTransferFunction(s.tf_spec);
  if (!built.ok()) return built.status().WithContext(s.tf_source);
  s.config.tf = std::move(built).value();
  // A preset first, so that explicit options below override it.
  VOPT_ASSIGN_OR_RETURN(auto preset, ParsePreset(args));
  if (preset) ApplyPreset(*preset, &s.config);
  CameraOptions& c = s.config.camera;
  MetricOptions& m = s.config.metric;
  VOPT_ASSIGN_OR_RETURN(c.width, args.Int("width", c.width));
  VOPT_ASSIGN_OR_RETURN(c.height, args.Int("height", c.height));
  VOPT_ASSIGN_OR_RETURN(c.fov_y_deg, args.Double("fov", c.fov_y_deg));
  VOPT_ASSIGN_OR_RETURN(c.distance, args.Double("distance", c.distance));
  VOPT_ASSIGN_OR_RETURN(m.step_factor, args.Double("step", m.step_factor));
  VOPT_ASSIGN_OR_RETURN(m.value_bins, args.Int("bins", m.value_bins));
  VOPT_ASSIGN_OR_RETURN(m.colour_levels, args.Int("levels", m.colour_levels));
  VOPT_ASSIGN_OR_RETURN(m.ert, args.Double("ert", m.ert));
  VOPT_ASSIGN_OR_RETURN(m.estimator, Choice(args, "estimator", m.estimator,
                                            {{"miller-madow", Estimator::kMillerMadow},
                                             {"plugin", Estimator::kPlugin}}));
  VOPT_ASSIGN_OR_RETURN(m.count, Choice(args, "count", m.count,
                                        {{"visible", CountMode::kVisible}, {"all", CountMode::kAll}}));
  VOPT_ASSIGN_OR_RETURN(m.colour, Choice(args, "colour", m.colour,
                                         {{"composite", ColourMode::kComposite},
                                          {"sample", ColourMode::kSample}}));
  VOPT_ASSIGN_OR_RETURN(m.nan_policy, Choice(args, "nan", m.nan_policy,
                                             {{"reject", NanPolicy::kReject}, {"empty", NanPolicy::kEmpty}}));
  VOPT_ASSIGN_OR_RETURN(m.sampling, Choice(args, "sampling", m.sampling,
                                           {{"exact", Sampling::kExact}, {"fast", Sampling::kFast}}));
  VOPT_ASSIGN_OR_RETURN(s.engine_kind, Choice(args, "engine", s.engine_kind,
                                              {{"auto", EngineKind::kAuto}, {"cpu", EngineKind::kCpu},
                                               {"cuda", EngineKind::kCuda}}));
  if (auto r = args.Value("range")) {
    VOPT_ASSIGN_OR_RETURN(auto lohi, ParsePair(*r, "range"));
    m.fixed_range = true;
    m.range_lo = lohi.first;
    m.range_hi = lohi.second;
  }
  if (args.Flag("no-skip")) m.empty_space_skipping = false;
  VOPT_RETURN_IF_ERROR(ValidateViewConfig(s.config));
  return s;
}

StatusOr<engine::OptimiserOptions> ParseOptimiserArgs(Args& args) {
  engine::OptimiserOptions o;
  VOPT_ASSIGN_OR_RETURN(auto preset, ParsePreset(args));
  if (preset) engine::ApplyPreset(*preset, &o);
  VOPT_ASSIGN_OR_RETURN(o.starts, args.Int("starts", o.starts));
  VOPT_ASSIGN_OR_RETURN(o.coarse_views, args.Int("coarse", o.coarse_views));
  VOPT_ASSIGN_OR_RETURN(o.max_evals, args.Int("max-evals", o.max_evals));
  VOPT_ASSIGN_OR_RETURN(o.tol_deg, args.Double("tol", o.tol_deg));
  if (args.Flag("minimize")) o.objective = engine::Objective::kMinimize;
  if (auto f = args.Value("from")) {
    VOPT_ASSIGN_OR_RETURN(auto tp, ParsePair(*f, "from"));
    o.seeds.push_back({tp.first, tp.second});
  }
  VOPT_RETURN_IF_ERROR(engine::ValidateOptimiserOptions(o));
  return o;
}

StatusOr<std::vector<engine::Pose>> ParseViewSet(Args& args, std::string* name, std::string* label) {
  auto grid = args.Value("grid");
  auto fib = args.Value("fibonacci");
  if (grid && fib) return InvalidArgument("options --grid and --fibonacci exclude each other");
  if (fib) {
    VOPT_ASSIGN_OR_RETURN(int n, args.Int("fibonacci", 0));
    if (n < 1 || n > 1000000) {
      return InvalidArgument("option --fibonacci value " + std::to_string(n) + " invalid: must be in [1, 1000000]");
    }
    *name = "fibonacci";
    *label = std::to_string(n);
    return engine::FibonacciViews(n);
  }
  const std::string g = grid.value_or("36x36");
  int nt = 0, np = 0;
  char x = 0, extra = 0;
  if (std::sscanf(g.c_str(), "%d%c%d%c", &nt, &x, &np, &extra) != 3 || (x != 'x' && x != 'X') ||
      nt < 1 || np < 1 || static_cast<long long>(nt) * np > 1000000) {
    return InvalidArgument("option --grid value '" + g + "' invalid: expected NTHETAxNPHI, e.g. 36x36, at most 1000000 views");
  }
  *name = "grid";
  *label = std::to_string(nt) + "x" + std::to_string(np);
  return engine::GridViews(nt, np);
}

nlohmann::json ViewJson(const engine::ViewResult& v) {
  return {{"theta", v.pose.theta},
          {"phi", v.pose.phi},
          {"mi_bits", v.mi.mi_bits},
          {"mi_plugin_bits", v.mi.mi_plugin_bits},
          {"h_x_bits", v.mi.h_x_bits},
          {"h_y_bits", v.mi.h_y_bits},
          {"h_xy_bits", v.mi.h_xy_bits},
          {"samples", v.mi.samples},
          {"occupied_cells", v.mi.occupied_cells},
          {"samples_marched", v.samples_marched},
          {"samples_skipped", v.samples_skipped},
          {"empty", v.mi.empty}};
}

nlohmann::json PoseMiJson(const engine::ViewResult& v) {
  return {{"theta", v.pose.theta}, {"phi", v.pose.phi}, {"mi_bits", v.mi.mi_bits}};
}

}  // namespace vopt::cli
