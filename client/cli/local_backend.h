// Local mode's backend: a volume file, the engine in-process, and the same
// answers the server gives (vopt/engine/queries.h).
#pragma once

#include <array>
#include <memory>
#include <string>

#include "backend.h"
#include "flags.h"
#include "vopt/engine/engine.h"

namespace vopt::cli {

class LocalBackend : public Backend {
 public:
  // Creates the engine scene.engine_kind names. *engine_note says why
  // `auto` fell back to the CPU engine, if it did.
  static StatusOr<std::unique_ptr<LocalBackend>> Create(const SceneArgs& scene, std::string* engine_note);

  // Makes `volume` the scene's timestep (uploads it); `name` is for titles
  // and error messages.
  Status Load(const engine::Volume& volume, const std::string& name);

  bool remote() const override { return false; }
  std::string scene() const override { return ""; }
  StatusOr<SceneFacts> Facts() override;
  StatusOr<std::vector<engine::ViewResult>> Evaluate(std::span<const engine::Pose> poses, CallMeta* meta) override;
  StatusOr<BestReply> BestView(const BestQuery& query) override;
  StatusOr<MapReply> Map(const ViewSetSpec& set, const std::function<void(size_t, size_t)>& progress) override;
  StatusOr<std::vector<uint8_t>> RenderPng(engine::Pose* pose, int width, int height, bool use_best,
                                           CallMeta* meta) override;

 private:
  LocalBackend() = default;
  // width x height > 0: at that image size instead of the scene's (a
  // lower-resolution scan).
  engine::BatchEvaluator Evaluator(const std::function<void(size_t)>& on_batch, int width = 0, int height = 0);
  // Evaluates poses and sets every view's camera terms.
  StatusOr<std::vector<engine::ViewResult>> EvaluateWithCameras(std::span<const engine::Pose> poses,
                                                                int width = 0, int height = 0);

  std::unique_ptr<engine::Engine> engine_;
  std::shared_ptr<const engine::ResidentVolume> volume_;
  SceneArgs scene_;
  std::string name_;
  std::array<double, 3> origin_{};  // the file's origin, for the camera terms
};

}  // namespace vopt::cli
