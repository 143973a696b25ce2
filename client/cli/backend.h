// What the CLI's eval / best / map / render / report ask of "a scene",
// whether the scene is a volume file with the engine in-process (local
// mode) or a scene on a vopt-server (remote mode). The commands are written
// once over this interface (commands.cc); the two backends only run them.
//
// Thread safety: a backend is used from one thread.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vopt/core/steering.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/queries.h"
#include "vopt/engine/reference.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::cli {

using engine::Status;
using engine::StatusOr;

// Where and how an answer was computed.
struct CallMeta {
  std::string engine;
  double elapsed_ms = 0;             // the whole call, as the CLI saw it
  std::optional<double> engine_ms;   // engine time, where the backend knows it
  std::optional<int64_t> step;       // the timestep it ran on (remote)
  // A render's camera terms (docs/spec.md §2): local mode computes them from
  // the file's volume, remote mode has the server's.
  std::optional<engine::CameraTerms> camera;
};

// For titles and reports: what the scene is and how it is measured.
struct SceneFacts {
  std::string name;  // the file name, or "scene NAME"
  std::optional<int64_t> step;
  int width = 0, height = 0;
  engine::Estimator estimator = engine::Estimator::kMillerMadow;  // the one in effect, never kAuto
  engine::Binning binning = engine::MetricOptions{}.binning;
  engine::SampleOffset sample_offset = engine::MetricOptions{}.sample_offset;
  // For the warnings about what the answer sees (a constant field, hidden data).
  engine::CountMode count = engine::MetricOptions{}.count;
  double ert = 0;
  std::string tf_source;  // local: "built-in" or the --tf file; remote: empty (the scene's)
  bool fixed_range = false;
  // The value range the transfer function spans: the fixed range, else the
  // timestep's finite min and max (unset when unknown).
  std::optional<std::pair<double, double>> value_range;
  // The timestep's finite min and max (unset when unknown).
  std::optional<std::pair<double, double>> data_range;
  // For the pictures' annotations: the timestep's dims and spacing (the
  // volume box, docs/spec.md §1; unset when unknown), the transfer
  // function (local: the flags'; remote: the scene's) and what an
  // evaluation scores (the scene's metric).
  std::optional<std::array<int, 3>> dims;
  std::array<double, 3> spacing{1, 1, 1};
  std::optional<engine::TransferFunctionSpec> tf;
  engine::ViewMetric metric = engine::ViewMetric::kDataColourMi;
};

struct BestQuery {
  engine::OptimiserOverrides overrides;  // over the scene's (local: the defaults)
  std::vector<engine::Pose> seeds;
  bool warm_start = true;                // remote: seed with the scene's previous best
  std::optional<engine::ReferenceOptions> reference;
  // (evaluations so far, expected total); may be called from the call's thread only.
  std::function<void(size_t, size_t)> progress;
};

struct RegretReport {
  engine::Regret regret;
  engine::Pose reference_pose;
  double reference_bits = 0, min_bits = 0, max_bits = 0;
  int evaluations = 0;
  int scan_views = 0;
  double returned_bits = 0;  // the returned pose under the reference's configuration
};

struct BestReply {
  engine::BestViewResult search;
  bool warm_started = false;
  std::optional<core::SteeringMove> move;  // remote, with warm start: how the steering pose moved
  std::optional<RegretReport> regret;
  std::optional<RegretReport> setting;  // the setting error (--setting-error)
  // The search options that ran (the budget "not converged" refers to).
  std::optional<engine::OptimiserOptions> effective;
  CallMeta meta;
};

struct MapReply {
  std::string set_name, label;
  engine::MapAnswer map;
  CallMeta meta;
};

struct ViewSetSpec {
  std::string name;  // "grid" | "fibonacci"
  int n_theta = 36, n_phi = 36, n = 0;
  std::vector<engine::Pose> poses;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual bool remote() const = 0;
  // The scene's name on the server (remote); empty in local mode.
  virtual std::string scene() const = 0;
  virtual StatusOr<SceneFacts> Facts() = 0;
  // The kind of the engine that answers (remote: the server's, asked with
  // GetStats): a preset's search fields are that engine's.
  virtual StatusOr<engine::EngineKind> engine_kind() = 0;
  // Views come back with their camera terms (ViewResult::camera) set.
  virtual StatusOr<std::vector<engine::ViewResult>> Evaluate(std::span<const engine::Pose> poses, CallMeta* meta) = 0;
  virtual StatusOr<BestReply> BestView(const BestQuery& query) = 0;
  virtual StatusOr<MapReply> Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) = 0;
  // PNG bytes of the view at pose; width/height 0: the scene's. With
  // use_best the scene's latest best pose (remote only) and *pose gets it;
  // transparent: alpha from the opacity (docs/spec.md §3).
  virtual StatusOr<std::vector<uint8_t>> RenderPng(engine::Pose* pose, int width, int height, bool use_best,
                                                   bool transparent, CallMeta* meta) = 0;
};

}  // namespace vopt::cli
