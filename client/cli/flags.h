// The CLI's option groups (docs/interface.md "vopt"): each group registers
// its flags on a CLI11 subcommand, with the defaults the engine defines (so
// `--help` shows them), and turns what was given into engine types. A flag's
// presence is tracked, so a preset or a scene's defaults are overridden only
// by the flags the user actually gave.
#pragma once

#include <CLI/CLI.hpp>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/optimiser_table.h"
#include "vopt/engine/reference.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::cli {

using engine::Status;
using engine::StatusOr;

// --json --quiet --verbose: every command.
struct OutputFlags {
  bool json = false;
  bool quiet = false;
  bool verbose = false;
  void Add(CLI::App* app);
};

// A volume file and how to read it: FILE (one; several for report),
// --dims --dtype --spacing for raw files, --array NAME.
struct VolumeFlags {
  std::vector<std::string> files;
  std::string dims, dtype, spacing, array;
  void Add(CLI::App* app);
  // Reads files[i] (raw when --dims was given).
  StatusOr<engine::Volume> Read(size_t i) const;
  bool given() const { return !files.empty(); }
  // The flags of this group given ("--dims", ...).
  std::vector<std::string> Given() const;

 private:
  CLI::Option *array_ = nullptr;
  CLI::Option *dims_ = nullptr, *dtype_ = nullptr, *spacing_ = nullptr;
};

// A scene's configuration as local mode builds it (and push, to create a
// scene): --preset, the transfer function, the camera, the metric, the engine.
struct SceneArgs {
  engine::ViewConfig config;
  engine::TransferFunctionSpec tf_spec;
  std::string tf_source = "built-in";
  engine::EngineKind engine_kind = engine::EngineKind::kAuto;
  // A warning about the transfer function (fully transparent or opaque).
  std::string tf_warning;
};

struct SceneFlags {
  std::string preset, tf, tf_name, estimator, count, colour, nan, sampling, binning, sample_offset, engine, range;
  int width, height, bins, levels;
  double fov, distance, step, ert;
  bool no_skip = false;
  SceneFlags();
  void Add(CLI::App* app);
  // Defaults, then the preset, then every flag given. Validated.
  StatusOr<SceneArgs> Resolve() const;
  // The flags of this group that were given ("--tf", ...), for remote
  // commands that cannot take them.
  std::vector<std::string> Given() const;
  bool SizeGiven() const;  // --width or --height

 private:
  // --estimator --binning --sample-offset, where given, into m.
  Status ResolveBinning(engine::MetricOptions& m) const;
  bool GivenFlag(const char* name) const;

  std::vector<CLI::Option*> options_;
  CLI::Option *width_ = nullptr, *height_ = nullptr;
};

// --preset's optimiser part, one flag per row of engine::OptimiserOptionTable()
// that has one (--coarse, --starts, ...), the composite flags of the rows
// that have none (CompositeSearchFlags: --scan-res, --minimize) and
// [--from THETA,PHI]. Not movable once Add has bound its flags.
struct CompositeSearchFlag {
  const char* flag;  // "--scan-res WxH"
  std::vector<const char*> rows;
  const char* default_text;
  const char* doc;
};
const std::vector<CompositeSearchFlag>& CompositeSearchFlags();

struct OptimiserFlags {
  bool minimize = false;
  std::string from, scan_res;
  OptimiserFlags() = default;
  OptimiserFlags(const OptimiserFlags&) = delete;
  OptimiserFlags& operator=(const OptimiserFlags&) = delete;
  void Add(CLI::App* app, bool with_from);
  // The fields given, as overrides of a base (the preset's fields first when
  // `preset` names one).
  // `kind`: the engine whose preset search fields apply (a preset's search
  // differs per engine: engine::Presets).
  StatusOr<engine::OptimiserOverrides> Overrides(const std::string& preset,
                                                 engine::EngineKind kind = engine::EngineKind::kCpu) const;
  // Seeds from --from.
  StatusOr<std::vector<engine::Pose>> Seeds() const;

 private:
  struct RowFlag {
    const engine::OptimiserOptionRow* row = nullptr;
    std::string text;
    bool on = false;  // a boolean row's flag
    CLI::Option* option = nullptr;
  };
  std::deque<RowFlag> rows_;  // stable addresses: CLI11 writes into them
  CLI::Option *minimize_ = nullptr, *scan_res_ = nullptr;
};

// --reference [--reference-views N --reference-starts K].
struct ReferenceFlags {
  bool on = false;
  int views, starts;
  bool setting = false;  // --setting-error
  std::string setting_res;
  double setting_step;
  ReferenceFlags();
  void Add(CLI::App* app);
  StatusOr<std::optional<engine::ReferenceOptions>> Options() const;
};

// --grid NTxNP | --fibonacci N (default --grid 36x36).
struct ViewSetFlags {
  std::string grid = "36x36";
  int fibonacci = 0;
  void Add(CLI::App* app);
  struct Set {
    std::string name, label;  // "grid" "36x36" | "fibonacci" "2000"
    int n_theta = 0, n_phi = 0, n = 0;
    std::vector<engine::Pose> poses;
  };
  StatusOr<Set> Resolve() const;

 private:
  CLI::Option *grid_ = nullptr, *fibonacci_ = nullptr;
};

// --theta RAD --phi RAD (degrees with --deg).
struct PoseFlags {
  double theta = 0, phi = 0;
  void Add(CLI::App* app, bool required);
  bool given() const;

 private:
  CLI::Option *theta_ = nullptr, *phi_ = nullptr;
};

// --deg: the angles a command takes (--theta/--phi, --from THETA,PHI) are
// degrees. Registered on eval, render and best.
CLI::Option* AddDegreesFlag(CLI::App* app, bool* deg);

// The pose an angle pair gives, in radians: converted from degrees when
// `deg`. Without --deg a pair with |theta| > 2*pi or |phi| > pi/2 reads like
// degrees given by mistake (--theta 90 --phi 30): *warning (else empty)
// says so, names `flags` ("--theta 90 --phi 30", "--from 90,30"), the view
// it wraps to and --deg. Non-finite angles: INVALID_ARGUMENT naming `flags`.
StatusOr<engine::Pose> PoseFromAngles(double theta, double phi, bool deg, const std::string& flags,
                                      std::string* warning);

// --server ADDR (default $VOPT_SERVER) --scene NAME --token-file FILE
// --tls-ca FILE --tls-cert FILE --tls-key FILE --timeout S.
struct RemoteFlags {
  std::string server, scene, token_file, tls_ca, tls_cert, tls_key;
  double timeout = 600;
  void Add(CLI::App* app, bool with_scene);
  bool given() const { return !server.empty() || !scene.empty(); }
  // The address to use: --server, else $VOPT_SERVER.
  StatusOr<std::string> Address() const;
};

// Whether a CLI11 option was given on the command line.
bool Given(const CLI::Option* o);

// --png-size WxH: a picture's size, each side in [1, engine::kMaxImageSide];
// otherwise INVALID_ARGUMENT naming the option and the value.
StatusOr<std::pair<int, int>> ParsePngSize(const std::string& text);

// Two numbers "A,B" (or "A:B") for the option named `option`.
StatusOr<std::pair<double, double>> ParsePair(const std::string& text, const std::string& option);

}  // namespace vopt::cli
