#include "vopt/model/scene_settings.h"

#include "vopt/engine/metric.h"
#include "vopt/engine/number_text.h"

namespace vopt::model {

const char* ToString(AutoSearch a) {
  switch (a) {
    case AutoSearch::kWhenWatched: return "watched";
    case AutoSearch::kAlways: return "always";
    case AutoSearch::kNever: return "never";
  }
  return "?";
}

engine::StatusOr<AutoSearch> ParseAutoSearch(const std::string& s, const std::string& field) {
  if (s == "watched") return AutoSearch::kWhenWatched;
  if (s == "always") return AutoSearch::kAlways;
  if (s == "never") return AutoSearch::kNever;
  return engine::InvalidArgument(field + " '" + engine::Printable(s) + "' invalid: expected watched, always or never");
}

SceneSettings DefaultSceneSettings() {
  SceneSettings s;
  auto tf = engine::BuildTransferFunction(s.tf_spec);
  if (tf.ok()) s.view.tf = std::move(tf).value();
  return s;
}

}  // namespace vopt::model
