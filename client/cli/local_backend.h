// Local mode's backend: a volume file as the one scene of an in-process
// scene core (vopt/core/scene_core.h), so local and remote answers are the
// same code.
#pragma once

#include <memory>
#include <string>

#include "backend.h"
#include "flags.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/engine.h"

namespace vopt::cli {

class LocalBackend : public Backend {
 public:
  // Creates the engine scene.engine_kind names. *engine_note says why
  // `auto` fell back to the CPU engine, if it did.
  // metric: the scene's (docs/spec.md §5 "Other metrics"), which its maps
  // and evaluations measure; a search may ask another.
  static StatusOr<std::unique_ptr<LocalBackend>> Create(const SceneArgs& scene, std::string* engine_note,
                                                        engine::ViewMetric metric = engine::ViewMetric::kDataColourMi);

  // Makes `volume` the scene's timestep (uploads it); `name` is for titles
  // and error messages.
  Status Load(const engine::Volume& volume, const std::string& name);

  bool remote() const override { return false; }
  StatusOr<engine::EngineKind> engine_kind() override { return core_->engine_kind(); }
  std::string scene() const override { return ""; }
  StatusOr<SceneFacts> Facts() override;
  StatusOr<std::vector<engine::ViewResult>> Evaluate(std::span<const engine::Pose> poses, CallMeta* meta) override;
  StatusOr<BestReply> BestView(const BestQuery& query) override;
  StatusOr<MapReply> Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) override;
  StatusOr<std::vector<uint8_t>> RenderPng(engine::Pose* pose, int width, int height, bool use_best, bool transparent,
                                           CallMeta* meta) override;

 private:
  LocalBackend() = default;

  std::unique_ptr<core::SceneCore> core_;
  SceneArgs scene_;
  engine::ViewMetric metric_ = engine::ViewMetric::kDataColourMi;
  std::string name_;
  std::optional<std::pair<double, double>> data_range_;  // the loaded timestep's finite min, max
  std::optional<std::array<int, 3>> dims_;                // the loaded timestep's
  std::array<double, 3> spacing_{1, 1, 1};
};

}  // namespace vopt::cli
