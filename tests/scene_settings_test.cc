// The scene core checks a scene's settings itself, once, at creation and at
// update (core::ValidateSceneSettings): a bad setting is INVALID_ARGUMENT
// naming the field and the value, and leaves the scene (or its absence) as
// it was, whoever the caller (the gRPC frontend, the CLI's local mode, a
// program linking the core).
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "status_matchers.h"
#include "scene_fixtures.h"
#include "synthetic.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/engine.h"

namespace vopt::core {
namespace {

using engine::StatusCode;

SceneSettings Small() { return testing::SmallSettings(); }

std::unique_ptr<SceneCore> MakeCore() {
  return std::make_unique<SceneCore>(std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value(),
                                     CoreOptions{});
}

struct BadSetting {
  const char* what;                       // the test case
  std::function<void(SceneSettings&)> spoil;
  const char* named;                      // what the message must contain
};

const BadSetting kBad[] = {
    {"bins", [](SceneSettings& s) { s.view.metric.value_bins = 1; }, "config: bins 1 invalid"},
    {"width", [](SceneSettings& s) { s.view.camera.width = 0; }, "config: width 0 invalid"},
    {"max_evals", [](SceneSettings& s) { s.optimiser.max_evals = 0; }, "config.optimiser: max_evals 0 invalid"},
    {"history", [](SceneSettings& s) { s.history_size = 0; }, "config.history_size 0 invalid"},
    {"history_max", [](SceneSettings& s) { s.history_size = engine::kMaxHistorySize + 1; },
     "config.history_size 100001 invalid"},
    {"steering", [](SceneSettings& s) { s.steering.path_points = 65; }, "config.steering.path_points 65 invalid"},
};

TEST(SceneSettingsTest, CreateRefusesABadSettingAndMakesNoScene) {
  auto core = MakeCore();
  for (const auto& bad : kBad) {
    SCOPED_TRACE(bad.what);
    SceneSettings s = Small();
    bad.spoil(s);
    auto made = core->CreateScene("a", s);
    ASSERT_EQ(made.status().code(), StatusCode::kInvalidArgument) << made.status().message();
    EXPECT_NE(made.status().message().find(bad.named), std::string::npos) << made.status().message();
    EXPECT_EQ(core->GetScene("a").status().code(), StatusCode::kNotFound);
    EXPECT_TRUE(core->ListScenes().empty());
  }
  // The same name is still free for good settings.
  ASSERT_OK(core->CreateScene("a", Small()).status());
}

TEST(SceneSettingsTest, UpdateRefusesABadSettingAndKeepsTheSceneAsItWas) {
  auto core = MakeCore();
  SceneSettings good = Small();
  good.history_size = 7;
  ASSERT_OK(core->CreateScene("a", good).status());
  ASSERT_OK(LandNow(*core, "a", testing::MakeBlobs(16), TimestepMeta{.step = 4, .bytes = 4}).status());
  ASSERT_OK(BestViewNow(*core, "a", {}).status());
  for (const auto& bad : kBad) {
    SCOPED_TRACE(bad.what);
    SceneSettings s = Small();
    bad.spoil(s);
    auto updated = core->UpdateScene("a", s);
    ASSERT_EQ(updated.status().code(), StatusCode::kInvalidArgument) << updated.status().message();
    EXPECT_NE(updated.status().message().find(bad.named), std::string::npos) << updated.status().message();
    ASSERT_OK_AND_ASSIGN(SceneView view, core->GetScene("a"));
    EXPECT_EQ(view.settings.history_size, 7);
    EXPECT_EQ(view.settings.view.metric.value_bins, 64);
    EXPECT_EQ(view.settings.optimiser.max_evals, 30);
    EXPECT_EQ(view.history.size(), 1u);  // the history kept (a history_size 0 would have emptied it)
    EXPECT_EQ(view.current.meta.step, 4);
  }
  // The scene still answers with its settings.
  ASSERT_OK_AND_ASSIGN(EvaluateReply ev, EvaluateNow(*core, "a", {{0.2, 0.1}}));
  EXPECT_EQ(ev.views.size(), 1u);
}

TEST(SceneSettingsTest, UpdateOfAMissingSceneIsNotFoundEvenWithBadSettings) {
  auto core = MakeCore();
  SceneSettings s = Small();
  s.view.metric.value_bins = 1;
  EXPECT_EQ(core->UpdateScene("zz", s).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace vopt::core
