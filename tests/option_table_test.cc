// engine::OptimiserOptionTable(): every row's domain, merging and the
// name=value text, and every row through the state directory; the wire's
// half is tests/option_wire_test.cc, the CLI's tests/cli_options_test.cc.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "option_rows.h"
#include "scene_fixtures.h"
#include "status_matchers.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt {
namespace {

using engine::OptimiserOptionRow;
using engine::OptimiserOptions;
using engine::OptimiserOverrides;

std::string Name(const OptimiserOptionRow& r) { return r.spec.name; }

TEST(OptimiserTable, NamesAreUniqueAndFound) {
  for (const auto& r : engine::OptimiserOptionTable()) {
    EXPECT_EQ(engine::FindOptimiserOption(r.spec.name), &r) << Name(r);
    EXPECT_NE(*r.spec.doc, '\0') << Name(r);
  }
  EXPECT_EQ(engine::FindOptimiserOption("coarse"), nullptr);
}

TEST(OptimiserTable, DefaultsAreInTheirDomain) {
  const OptimiserOptions d;
  for (const auto& r : engine::OptimiserOptionTable()) ASSERT_OK(engine::CheckValue(r.spec, r.get(d), r.spec.name));
  ASSERT_OK(engine::ValidateOptimiserOptions(d));
}

// Each row alone: a value in its domain passes validation and survives
// ApplyOverrides and OverridesOf; one outside is refused, naming the field.
TEST(OptimiserTable, EveryRowIsValidatedAndMerged) {
  for (const auto& r : engine::OptimiserOptionTable()) {
    SCOPED_TRACE(Name(r));
    const double v = testing::NonDefault(r);
    OptimiserOverrides ov;
    EXPECT_TRUE(ov.empty());
    r.set_override(ov, v);
    EXPECT_FALSE(ov.empty());
    OptimiserOptions o = engine::ApplyOverrides(OptimiserOptions{}, ov);
    if (Name(r) == "scan_width" || Name(r) == "scan_height") o.scan_width = o.scan_height = 32;
    ASSERT_OK(engine::ValidateOptimiserOptions(o));
    if (Name(r) != "scan_width" && Name(r) != "scan_height") EXPECT_EQ(r.get(o), v);
    for (const auto& other : engine::OptimiserOptionTable()) {
      if (&other == &r || Name(other).rfind("scan_", 0) == 0) continue;
      EXPECT_EQ(other.get(o), other.get(OptimiserOptions{})) << Name(other);
    }
    EXPECT_EQ(*r.get_override(engine::OverridesOf(o)), r.get(o));
    for (double bad : testing::OutOfDomain(r)) {
      const engine::Status st = engine::CheckValue(r.spec, bad, r.spec.name);
      EXPECT_EQ(st.code(), engine::StatusCode::kInvalidArgument) << bad;
      EXPECT_EQ(st.message().rfind(Name(r) + " ", 0), 0u) << st.message();
      if (r.spec.type == engine::OptionType::kBool || r.spec.type == engine::OptionType::kChoice) continue;
      OptimiserOptions b;
      r.set(b, bad);
      const engine::Status vs = engine::ValidateOptimiserOptions(b);
      EXPECT_NE(vs.message().find(Name(r)), std::string::npos) << vs.message();
    }
  }
}

TEST(OptimiserTable, AllRowsTogether) {
  OptimiserOverrides ov;
  for (const auto& r : engine::OptimiserOptionTable()) r.set_override(ov, testing::NonDefault(r));
  const OptimiserOptions o = engine::ApplyOverrides(OptimiserOptions{}, ov);
  ASSERT_OK(engine::ValidateOptimiserOptions(o));
  for (const auto& r : engine::OptimiserOptionTable()) EXPECT_EQ(r.get(o), testing::NonDefault(r)) << Name(r);
}

TEST(OptimiserTable, TextSetsEveryRowByName) {
  std::string text;
  for (const auto& r : engine::OptimiserOptionTable()) {
    text += std::string(r.spec.name) + "=" + engine::ValueText(r.spec, testing::NonDefault(r)) + ", ";
  }
  OptimiserOverrides ov;
  ASSERT_OK(engine::ParseOptimiserText(text, &ov, "search"));
  for (const auto& r : engine::OptimiserOptionTable()) {
    ASSERT_TRUE(r.get_override(ov)) << Name(r);
    EXPECT_NEAR(*r.get_override(ov), testing::NonDefault(r), 1e-5) << Name(r);
  }
}

TEST(OptimiserTable, BadTextSetsNothingAndNamesThePair) {
  OptimiserOverrides ov;
  ov.starts = 2;
  struct Case {
    const char* text;
    const char* message;
  };
  for (const Case& c : {Case{"coarse_views=64, stars=3", "'stars=3' invalid: expected NAME=VALUE with NAME one of"},
                        Case{"coarse_views=64 starts", "'starts' invalid"},
                        Case{"coarse_views=64.5", "search: coarse_views 64.5 invalid: must be an integer in [0, 1000000]"},
                        Case{"plane_views=6", "search: plane_views 6 invalid: must be a multiple of 4"},
                        Case{"tol_deg=0", "search: tol_deg 0 invalid: must be in (0, 180] degrees"},
                        Case{"objective=max", "objective 'max' invalid: must be maximize or minimize"},
                        Case{"speculate=yes", "speculate 'yes' invalid: must be true or false"}}) {
    const engine::Status st = engine::ParseOptimiserText(c.text, &ov, "search");
    EXPECT_EQ(st.code(), engine::StatusCode::kInvalidArgument) << c.text;
    EXPECT_NE(st.message().find(c.message), std::string::npos) << st.message();
    EXPECT_FALSE(ov.coarse_views) << c.text;
    EXPECT_EQ(ov.starts, 2) << c.text;
  }
}

// Every row goes through the state directory and comes back.
TEST(OptimiserTable, EveryRowSurvivesTheStateDirectory) {
  const std::string dir = testing::MakeTempDir("vopt_option_state_");
  ASSERT_NE(dir, "");
  core::CoreOptions co;
  co.state_dir = dir;
  core::SceneSettings s = testing::SmallSettings();
  for (const auto& r : engine::OptimiserOptionTable()) r.set(s.optimiser, testing::NonDefault(r));
  {
    core::SceneCore core(std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value(), co);
    ASSERT_OK(core.LoadState().status());
    ASSERT_OK(core.CreateScene("all", s).status());
  }
  core::SceneCore core(std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value(), co);
  ASSERT_OK(core.LoadState().status());
  ASSERT_OK_AND_ASSIGN(core::SceneView v, core.GetScene("all"));
  for (const auto& r : engine::OptimiserOptionTable()) {
    EXPECT_EQ(r.get(v.settings.optimiser), testing::NonDefault(r)) << Name(r);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace vopt
