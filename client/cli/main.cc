// vopt: the command-line interface (docs/interface.md "vopt"). One command
// set over two backends: a volume FILE runs the engine in-process, --scene
// NAME (with --server or $VOPT_SERVER) asks a vopt-server.
#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "flags.h"
#include "local_backend.h"
#include "options_doc.h"
#include "output.h"
#include "report.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/limits.h"
#include "vopt/engine/number_text.h"
#ifdef VOPT_WITH_REMOTE
#include "remote_backend.h"
#include "remote_commands.h"
#endif

namespace vopt::cli {
namespace {

std::string Version() {
  return std::string("vopt ") + VOPT_VERSION + " (cuda engine " +
         (engine::CudaCompiledIn() ? "built in" : "not built") + ", remote mode " +
#ifdef VOPT_WITH_REMOTE
         "built in)";
#else
         "not built)";
#endif
}

// The flags one query command (eval, best, map, render) can take.
struct QueryCommand {
  CLI::App* app = nullptr;
  std::string synopsis;
  OutputFlags output;
  VolumeFlags volume;
  SceneFlags scene;
  RemoteFlags remote;
  OptimiserFlags optimiser;
  ReferenceFlags reference;
  ViewSetFlags view_set;
  PoseFlags pose;
  std::string png, out_dir;
  std::string png_size;  // --png-size WxH (render, best)
  bool plain = false;    // --plain (render, best)
  bool transparent = false;  // --transparent (render, best)
  CLI::Option* png_size_opt = nullptr;
  bool no_warm_start = false;
  bool use_best = false;
  bool deg = false;  // --deg (eval, render, best)
  CLI::Option* no_warm_start_opt = nullptr;
  CLI::Option* use_best_opt = nullptr;
};

QueryCommand* AddQuery(CLI::App& app, std::vector<std::unique_ptr<QueryCommand>>& all, const std::string& name,
                       const std::string& about, const std::string& synopsis) {
  auto c = std::make_unique<QueryCommand>();
  c->app = app.add_subcommand(name, about);
  c->synopsis = synopsis;
  c->app->footer("usage: " + synopsis);
  c->output.Add(c->app);
  c->volume.Add(c->app);
  if (name != "report") c->remote.Add(c->app, true);
  c->scene.Add(c->app);
  all.push_back(std::move(c));
  return all.back().get();
}

Status RefuseGiven(const std::vector<std::string>& given, const std::string& why) {
  if (given.empty()) return Status::Ok();
  return engine::InvalidArgument("option " + given[0] + " " + why);
}

// Local mode: the scene from the flags, the engine, the volume.
StatusOr<std::unique_ptr<LocalBackend>> OpenLocal(QueryCommand& c, const Output& out, SceneArgs* scene_out) {
  if (c.volume.files.size() != 1) {
    return engine::InvalidArgument("expected one volume FILE (local mode) or --scene NAME (remote mode); usage: " +
                                   c.synopsis);
  }
  std::vector<std::string> remote_only;
  if (c.no_warm_start_opt && c.no_warm_start_opt->count()) remote_only.push_back("--no-warm-start");
  if (c.use_best_opt && c.use_best_opt->count()) remote_only.push_back("--best");
  VOPT_RETURN_IF_ERROR(RefuseGiven(remote_only, "applies to remote mode only (--scene NAME)"));
  VOPT_ASSIGN_OR_RETURN(SceneArgs scene, c.scene.Resolve());
  if (!scene.tf_warning.empty()) out.Warn(scene.tf_warning);
  std::string note;
  // --metric: what the file's maps and evaluations measure too, not only
  // its searches (the row's value; a preset sets no metric).
  VOPT_ASSIGN_OR_RETURN(const engine::OptimiserOverrides given, c.optimiser.Overrides("", engine::EngineKind::kCpu));
  VOPT_ASSIGN_OR_RETURN(auto backend,
                        LocalBackend::Create(scene, &note, given.metric.value_or(engine::ViewMetric::kDataColourMi)));
  if (c.output.verbose && !note.empty()) std::cerr << "vopt: " << note << std::endl;
  VOPT_ASSIGN_OR_RETURN(engine::Volume volume, c.volume.Read(0));
  VOPT_RETURN_IF_ERROR(backend->Load(volume, c.volume.files[0]));
  if (scene_out) *scene_out = scene;
  return backend;
}

StatusOr<std::unique_ptr<Backend>> OpenBackend(QueryCommand& c, const Output& out) {
  if (!c.remote.given()) {
    VOPT_ASSIGN_OR_RETURN(auto local, OpenLocal(c, out, nullptr));
    return std::unique_ptr<Backend>(std::move(local));
  }
#ifdef VOPT_WITH_REMOTE
  if (c.volume.given()) {
    return engine::InvalidArgument("give a volume FILE (local mode) or --scene NAME (remote mode), not both");
  }
  if (c.remote.scene.empty()) return engine::InvalidArgument("remote mode needs --scene NAME; usage: " + c.synopsis);
  auto scene_flags = c.scene.Given();
  if (c.app->get_name() == "render") {  // --width/--height size the picture
    std::erase_if(scene_flags, [](const std::string& n) { return n == "--width" || n == "--height"; });
  }
  VOPT_RETURN_IF_ERROR(RefuseGiven(scene_flags, "does not apply to remote " + c.app->get_name() +
                                                    ": the scene's configuration is set when it is created "
                                                    "(vopt push FILE --scene NAME ...)"));
  std::vector<std::string> volume_flags;
  volume_flags = c.volume.Given();
  VOPT_RETURN_IF_ERROR(RefuseGiven(volume_flags, "applies to a volume FILE, not to a remote scene"));
  VOPT_ASSIGN_OR_RETURN(auto client, ConnectRemote(c.remote));
  return std::unique_ptr<Backend>(std::make_unique<RemoteBackend>(std::move(client), c.remote.scene, c.remote.timeout));
#else
  (void)out;
  return engine::Unimplemented("remote mode not built: this vopt was built without gRPC (VOPT_BUILD_SERVICE=OFF)");
#endif
}

// The query's search options; a preset's are those of the backend's engine.
// --from in radians (converted under --deg; warned about when it looks like degrees).
StatusOr<BestQuery> SearchQuery(QueryCommand& c, Backend& b, const Output& out) {
  BestQuery q;
  engine::EngineKind kind = engine::EngineKind::kCpu;
  if (!c.scene.preset.empty()) {
    VOPT_ASSIGN_OR_RETURN(kind, b.engine_kind());
  }
  VOPT_ASSIGN_OR_RETURN(q.overrides, c.optimiser.Overrides(c.scene.preset, kind));
  VOPT_ASSIGN_OR_RETURN(q.seeds, c.optimiser.Seeds());
  for (engine::Pose& p : q.seeds) {
    std::string warning;
    VOPT_ASSIGN_OR_RETURN(p, PoseFromAngles(p.theta, p.phi, c.deg, "--from " + c.optimiser.from, &warning));
    if (!warning.empty()) out.Warn(warning);
  }
  q.warm_start = !c.no_warm_start;
  return q;
}

StatusOr<ViewSetSpec> ViewSet(QueryCommand& c) {
  VOPT_ASSIGN_OR_RETURN(auto s, c.view_set.Resolve());
  ViewSetSpec v;
  v.name = s.name;
  v.n_theta = s.n_theta;
  v.n_phi = s.n_phi;
  v.n = s.n;
  v.poses = std::move(s.poses);
  return v;
}

// --theta/--phi in radians (converted under --deg; warned about when they look like degrees).
StatusOr<engine::Pose> PoseOf(QueryCommand& c, const Output& out) {
  std::ostringstream given;
  given << "--theta " << c.pose.theta << " --phi " << c.pose.phi;
  std::string warning;
  VOPT_ASSIGN_OR_RETURN(engine::Pose p, PoseFromAngles(c.pose.theta, c.pose.phi, c.deg, given.str(), &warning));
  if (!warning.empty()) out.Warn(warning);
  return p;
}

// --png-size and --plain (render, best): checked before the scene is opened.
StatusOr<PictureOptions> Picture(QueryCommand& c) {
  PictureOptions p;
  p.plain = c.plain;
  p.transparent = c.transparent;
  if (Given(c.png_size_opt)) {
    if (c.png.empty()) return engine::InvalidArgument("option --png-size applies with --png OUT");
    VOPT_ASSIGN_OR_RETURN(auto size, ParsePngSize(c.png_size));
    p.width = size.first;
    p.height = size.second;
  }
  return p;
}

int Run(QueryCommand& c) {
  Output out(c.output.json, c.output.quiet);
  out.set_degrees(c.deg);
  const std::string name = c.app->get_name();
  auto picture = Picture(c);
  if (!picture.ok()) return out.Fail(picture.status());
  if (name == "report") {
    SceneArgs scene;
    auto set = ViewSet(c);
    if (!set.ok()) return out.Fail(set.status());
    auto scene_args = c.scene.Resolve();
    if (!scene_args.ok()) return out.Fail(scene_args.status());
    if (!scene_args->tf_warning.empty()) out.Warn(scene_args->tf_warning);
    std::string note;
    auto backend = LocalBackend::Create(*scene_args, &note);
    if (!backend.ok()) return out.Fail(backend.status());
    if (c.output.verbose && !note.empty()) std::cerr << "vopt: " << note << std::endl;
    auto search = SearchQuery(c, **backend, out);
    if (!search.ok()) return out.Fail(search.status());
    return RunReport(**backend, out, c.volume, *scene_args, *set, *search, c.out_dir);
  }
  auto backend = OpenBackend(c, out);
  if (!backend.ok()) return out.Fail(backend.status());
  Backend& b = **backend;
  if (name == "eval") {
    auto pose = PoseOf(c, out);
    if (!pose.ok()) return out.Fail(pose.status());
    return RunEval(b, out, *pose);
  }
  if (name == "render") {
    if (!c.use_best && !c.pose.given()) {
      return out.Fail(engine::InvalidArgument("render needs --theta RAD --phi RAD (or --best for a scene's latest best pose)"));
    }
    engine::Pose pose{c.pose.theta, c.pose.phi};
    if (c.pose.given()) {
      auto p = PoseOf(c, out);
      if (!p.ok()) return out.Fail(p.status());
      pose = *p;
    }
    PictureOptions sized = *picture;
    if (picture->width > 0) {  // --png-size: the picture's size (local: not the evaluation's)
      if (b.remote() && c.scene.SizeGiven()) {
        return out.Fail(engine::InvalidArgument(
            "options --png-size and --width/--height both size remote render's picture: give one"));
      }
    } else if (b.remote() && c.scene.SizeGiven()) {
      sized.width = c.scene.width;
      sized.height = c.scene.height;
    }
    return RunRender(b, out, pose, c.use_best, c.png, sized);
  }
  auto search = SearchQuery(c, b, out);
  if (!search.ok()) return out.Fail(search.status());
  if (name == "best") {
    auto ref = c.reference.Options();
    if (!ref.ok()) return out.Fail(ref.status());
    search->reference = *ref;
    return RunBest(b, out, *search, c.png, *picture);
  }
  if (b.remote() && search->overrides.metric) {
    return out.Fail(engine::InvalidArgument(
        "option --metric does not apply to remote map: a scene's map measures the scene's metric, set when it is "
        "created (vopt push FILE --scene NAME --metric ...)"));
  }
  auto set = ViewSet(c);
  if (!set.ok()) return out.Fail(set.status());
  return RunMap(b, out, *set, *search, c.png);
}

constexpr const char* kFooter =
    "A volume FILE runs the engine in-process (local mode); --scene NAME asks the vopt-server at --server ADDR\n"
    "or $VOPT_SERVER (remote mode), whose scene options were set when the scene was created.\n"
    "Errors: one line on stderr (and under --json a {\"error\": {\"code\", \"message\"}} object on stdout), exit 1.";

// --png-size WxH and --plain: the picture of render and best --png.
void AddPictureFlags(QueryCommand* c) {
  c->png_size_opt = c->app->add_option(
      "--png-size", c->png_size,
      "the picture's size WxH, rendered at that size (default: the scene's image; local mode's --width/--height "
      "stay the evaluation's)");
  c->app->add_flag("--transparent", c->transparent,
                   "alpha from the rays' accumulated opacity (docs/spec.md §3) instead of an opaque black background");
  c->app->add_flag("--plain", c->plain,
                   "the raw render: no box outline, axes triad, colour bar or title drawn over it");
}

// The query commands (eval, best, map, render, report), each a QueryCommand.
void AddQueries(CLI::App& app, std::vector<std::unique_ptr<QueryCommand>>& queries) {
  auto* eval = AddQuery(app, queries, "eval", "the MI of one view",
                        "vopt eval FILE|--scene NAME --theta RAD --phi RAD [--deg] [options]");
  eval->pose.Add(eval->app, true);
  AddDegreesFlag(eval->app, &eval->deg);

  auto* best = AddQuery(app, queries, "best", "the best view: Nelder-Mead from the best views of a coarse scan",
                        "vopt best FILE|--scene NAME [--preset P] [--starts K] [--coarse N] [--max-evals N] "
                        "[--reference] [--png OUT [--png-size WxH] [--plain]] [options]");
  best->optimiser.Add(best->app, true);
  AddDegreesFlag(best->app, &best->deg);
  best->reference.Add(best->app);
  best->app->add_option("--png", best->png, "write the best view's image");
  AddPictureFlags(best);
  best->no_warm_start_opt = best->app->add_flag("--no-warm-start", best->no_warm_start,
                                                "remote: do not seed the search with the scene's previous best pose");

  auto* map = AddQuery(app, queries, "map", "the MI of every view of a view set (the paper's 36x36 sphere map)",
                       "vopt map FILE|--scene NAME [--grid 36x36 | --fibonacci N] [--png OUT] [options]");
  map->view_set.Add(map->app);
  map->optimiser.Add(map->app, false);
  map->app->add_option("--png", map->png, "draw the sphere map (the search runs too: its answer and path are drawn)");

  auto* render = AddQuery(app, queries, "render", "the image of one view",
                          "vopt render FILE|--scene NAME --theta RAD --phi RAD [--deg] --png OUT [--png-size WxH] [--plain] "
                          "[options]");
  render->pose.Add(render->app, false);
  AddDegreesFlag(render->app, &render->deg);
  render->app->add_option("--png", render->png, "the image file to write")->required();
  AddPictureFlags(render);
  render->use_best_opt =
      render->app->add_flag("--best", render->use_best, "remote: render the scene's latest best pose");

  auto* report = AddQuery(app, queries, "report", "a markdown page: sphere map, views, MI over time (local files)",
                          "vopt report FILE [FILE...] --out DIR [--grid 36x36 | --fibonacci N] [options]");
  report->view_set.Add(report->app);
  report->optimiser.Add(report->app, false);
  report->app->add_option("--out", report->out_dir, "the folder to write index.md and the pictures into")->required();
}

#ifdef VOPT_WITH_REMOTE
// The remote-only commands (push, scenes, follow, watch) and their flags.
struct RemoteCommands {
  CLI::App *push = nullptr, *scenes = nullptr, *follow = nullptr, *watch = nullptr;
  OutputFlags push_out, scenes_out, watch_out;
  VolumeFlags push_volume;
  SceneFlags push_scene;
  OptimiserFlags push_optimiser;
  RemoteFlags push_remote, scenes_remote, watch_remote;
  PushFlags push_flags;
  int64_t timestep = 0;
  CLI::Option* timestep_opt = nullptr;
  int watch_count = 0;
  bool watch_latest = false;
  double watch_rate = 0;

  void Add(CLI::App& app);
  void AddPush(CLI::App& app);
  // The parsed command's exit code, or nullopt when none of these was given.
  std::optional<int> Run(const char* argv0);
};

void RemoteCommands::AddPush(CLI::App& app) {
  push = app.add_subcommand("push", "push a volume FILE as a timestep of a scene (created when missing)");
  push->footer("usage: vopt push FILE --scene NAME [--server ADDR] [--timestep N] [scene options]");
  push_out.Add(push);
  push_volume.Add(push);
  push_remote.Add(push, true);
  push_scene.Add(push);
  push_optimiser.Add(push, false);
  timestep_opt = push->add_option("--timestep", timestep, "the timestep's number (default: the scene's next)");
  timestep_opt->default_str("next");
  push->add_option("--history", push_flags.history, "per-timestep results the scene keeps (when created)");
  push->add_option("--auto-search", push_flags.auto_search,
                   "when the server searches after a push: watched (while a watcher is connected), always or never "
                   "(when created)")
      ->check(CLI::IsMember({"watched", "always", "never"}))
      ->default_str("watched");
  push->add_flag("--no-auto-best", push_flags.no_auto_best, "no best-view search after a push (--auto-search never)");
  push->add_option("--auto-budget", push_flags.auto_budget_ms,
                   "the automatic search's latency budget in ms when --pose-budget is 0: the best view so far once "
                   "it is spent (0: none; when created; default: the server engine's, " +
                       engine::NumberText(engine::kDefaultAutoBudgetMs, 6) + " on the CPU, " +
                       engine::NumberText(engine::kDefaultCudaAutoBudgetMs, 6) + " on CUDA)")
      ->check(CLI::Range(0.0, engine::kMaxPoseBudgetMs));
  push->add_flag("--replace", push_flags.replace,
                 "accept a --timestep lower than the scene's latest (it replaces the scene's timestep; without it "
                 "the server refuses a step that goes backwards)");
  push->add_option("--brick", push_flags.brick,
                   "push FILE as one brick of step --timestep to the rank of vopt-server --mpi at --server: its "
                   "offset X0,Y0,Z0 in the global grid (with --global-dims; the scene must exist on rank 0); returns "
                   "once every rank's brick of the step landed");
  push->add_option("--global-dims", push_flags.global_dims, "with --brick: the global grid's NXxNYxNZ");
}

void RemoteCommands::Add(CLI::App& app) {
  AddPush(app);
  scenes = app.add_subcommand("scenes", "list a server's scenes");
  scenes_out.Add(scenes);
  scenes_remote.Add(scenes, false);

  // follow lives in the Python package (it reads HDF5 and NetCDF through
  // h5py and netCDF4): the arguments go to `python3 -m vopt.follow`.
  follow = app.add_subcommand("follow", "steer a simulation that writes a file per timestep (Python package)");
  follow->prefix_command();
  follow->set_help_flag();  // --help goes to the Python side, which lists every option
  follow->footer("usage: vopt follow DIR --pattern 'out_*.h5' [--dataset /T] --server ADDR --scene NAME "
                 "(vopt follow --help lists every option)");

  watch = app.add_subcommand("watch", "print a steering pose each time a timestep of the scene lands");
  watch_out.Add(watch);
  watch_remote.Add(watch, true);
  watch->add_option("--count", watch_count, "stop after this many poses (0: until the stream ends)");
  watch->add_flag("--latest", watch_latest, "start with the scene's latest pose");
  watch->add_option("--rate", watch_rate,
                    "a display track at HZ poses a second: between two published poses, interpolated ones along the "
                    "great circle (printed, not counted by --count; 0: only the published poses)")
      ->check(CLI::Range(0.0, engine::kMaxWatchRateHz));
}

std::optional<int> RemoteCommands::Run(const char* argv0) {
  if (push->parsed()) {
    if (timestep_opt->count()) push_flags.timestep = timestep;
    return RunPush(push_remote, Output(push_out.json, push_out.quiet), push_volume, push_scene, push_optimiser,
                   push_flags);
  }
  if (follow->parsed()) return RunFollow(argv0, follow->remaining());
  if (scenes->parsed()) return RunScenes(scenes_remote, Output(scenes_out.json, scenes_out.quiet));
  if (watch->parsed()) {
    return RunWatch(watch_remote, Output(watch_out.json, watch_out.quiet), watch_count, watch_latest, watch_rate);
  }
  return std::nullopt;
}
#endif

// A parse error as one line naming the subcommand and its usage (and under
// --json an error object).
int ParseFailure(CLI::App& app, int argc, char** argv, const CLI::ParseError& e) {
  bool json = false;
  for (int i = 1; i < argc; ++i) json = json || std::string(argv[i]) == "--json";
  std::string where;
  std::string usage = "vopt COMMAND [options]; vopt --help lists the commands";
  for (const auto* sub : app.get_subcommands()) {
    where += (where.empty() ? "" : " ") + sub->get_name();
    std::string footer = sub->get_footer();
    if (footer.rfind("usage: ", 0) == 0) footer = footer.substr(7);
    usage = (footer.empty() ? "vopt " + sub->get_name() + " [options]" : footer) + "; vopt " + sub->get_name() +
            " --help lists every option";
  }
  return Output(json, false).Fail(engine::InvalidArgument((where.empty() ? "" : where + ": ") + e.what() + " (usage: " + usage + ")"));
}

}  // namespace

int Main(int argc, char** argv) {
  CLI::App app{"vopt: the best view of a volume by mutual information (Cartwright, Chen and Hill), in-process or "
               "from a vopt-server"};
  app.name("vopt");
  app.set_version_flag("--version", Version());
  app.require_subcommand(1);
  app.option_defaults()->always_capture_default();
  app.footer(kFooter);
  std::vector<std::unique_ptr<QueryCommand>> queries;

  AddQueries(app, queries);

  auto* options = app.add_subcommand("options", "print every search (or steering) option: name, CLI flag, default, domain");
  options->footer("usage: vopt options [--steering] [--json]");
  bool options_json = false, options_steering = false;
  options->add_flag("--json", options_json,
                    "as JSON: {\"optimiser\": [{\"name\", \"type\", \"default\", ...}], \"steering\": [...]}");
  options->add_flag("--steering", options_steering, "the steering options' table (a scene's) instead of the search's");

#ifdef VOPT_WITH_REMOTE
  RemoteCommands remote;
  remote.Add(app);
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return ParseFailure(app, argc, argv, e);
  }
  for (auto& q : queries) {
    if (q->app->parsed()) return Run(*q);
  }
  if (options->parsed()) {
    if (options_json) {
      Output(true, false).Print(OptionsJson());
    } else {
      std::cout << (options_steering ? SteeringOptionsMarkdown() : OptimiserOptionsMarkdown());
    }
    return 0;
  }
#ifdef VOPT_WITH_REMOTE
  if (auto code = remote.Run(argv[0])) return *code;
#endif
  return Output(false, false).Fail(engine::InvalidArgument("no command given (vopt --help lists them)"));
}

}  // namespace vopt::cli

int main(int argc, char** argv) { return vopt::cli::Main(argc, argv); }
