// The scene core's durable state (CoreOptions::state_dir) on its own: what
// a second core loads from the files a first one wrote, and what it refuses
// to serve (a damaged or partial file, a timestep of no scene, a leftover
// temporary). The crash itself is tests/durable_server_test.cc's.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "status_matchers.h"
#include "scene_fixtures.h"
#include "synthetic.h"
#include "vopt/core/scene_core.h"
#include "vopt/engine/crc32c.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt::core {
namespace {

namespace fs = std::filesystem;
using engine::StatusCode;

SceneSettings Small() { return testing::SmallSettings(); }

TimestepMeta Meta(int64_t step, uint32_t crc) { return testing::MetaOf(step, crc); }

class StateDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("vopt_state_");
    ASSERT_NE(dir_, "");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A durable core over dir_, its state loaded.
  std::unique_ptr<SceneCore> Open(SceneCore::StateReport* report = nullptr) {
    CoreOptions o;
    o.state_dir = dir_;
    auto core = std::make_unique<SceneCore>(std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value(), o);
    auto r = core->LoadState();
    EXPECT_TRUE(r.ok()) << r.status().message();
    if (report && r.ok()) *report = *r;
    return core;
  }
  std::string File(const std::string& name) const { return dir_ + "/" + name; }

  std::string dir_;
};

double MiAt(SceneCore& core, const std::string& scene) {
  auto ev = EvaluateNow(core, scene, {{0.4, 0.3}});
  EXPECT_TRUE(ev.ok()) << ev.status().message();
  return ev.ok() ? ev->views[0].mi.mi_bits : -1;
}

TEST_F(StateDirTest, ScenesSettingsAndTimestepsComeBack) {
  double mi_a = 0;
  {
    auto core = Open();
    SceneSettings s = Small();
    s.history_size = 9;
    s.steering.path_points = 3;
    ASSERT_OK(core->CreateScene("a", s).status());
    ASSERT_OK(core->CreateScene("b", Small()).status());
    ASSERT_OK(core->CreateScene("gone", Small()).status());
    engine::Volume v = testing::MakeBlobs(16);
    v.ox = 2.5;
    ASSERT_OK(LandNow(*core, "a", testing::MakeBlobs(12), Meta(1, 11)).status());
    ASSERT_OK(LandNow(*core, "a", v, Meta(2, 22)).status());  // replaces step 1
    ASSERT_OK(LandNow(*core, "gone", v, Meta(5, 55)).status());
    ASSERT_OK(core->DeleteScene("gone"));
    s.view.metric.value_bins = 48;
    ASSERT_OK(core->UpdateScene("a", s).status());
    mi_a = MiAt(*core, "a");
  }
  EXPECT_FALSE(fs::exists(File("gone.scene")));
  EXPECT_FALSE(fs::exists(File("gone.step")));
  SceneCore::StateReport report;
  auto core = Open(&report);
  EXPECT_EQ(report.scenes, 2);
  EXPECT_EQ(report.timesteps, 1);
  EXPECT_TRUE(report.skipped.empty()) << report.skipped[0];
  ASSERT_OK_AND_ASSIGN(SceneView a, core->GetScene("a"));
  EXPECT_EQ(a.settings.history_size, 9);
  EXPECT_EQ(a.settings.steering.path_points, 3);
  EXPECT_EQ(a.settings.view.metric.value_bins, 48);
  ASSERT_TRUE(a.has_timestep);
  EXPECT_EQ(a.current.meta.step, 2);
  EXPECT_EQ(a.current.meta.crc32c, 22u);
  EXPECT_EQ(a.current.nx, 16);
  EXPECT_EQ(a.current.origin[0], 2.5);
  EXPECT_EQ(MiAt(*core, "a"), mi_a);  // the same values, bit for bit
  ASSERT_OK_AND_ASSIGN(SceneView b, core->GetScene("b"));
  EXPECT_FALSE(b.has_timestep);
  EXPECT_EQ(core->GetScene("gone").status().code(), StatusCode::kNotFound);
}

TEST_F(StateDirTest, BinningSampleOffsetAndTheAutoEstimatorComeBack) {
  {
    auto core = Open();
    SceneSettings s = Small();
    s.view.metric.binning = engine::Binning::kLinear;
    s.view.metric.sample_offset = engine::SampleOffset::kR2;
    ASSERT_OK(core->CreateScene("lin", s).status());
    ASSERT_OK(core->CreateScene("plain", Small()).status());
    SceneSettings paper = Small();
    paper.view.metric.binning = engine::Binning::kNearest;
    paper.view.metric.sample_offset = engine::SampleOffset::kCentre;
    ASSERT_OK(core->CreateScene("paper", paper).status());
  }
  SceneCore::StateReport report;
  auto core = Open(&report);
  EXPECT_TRUE(report.skipped.empty()) << report.skipped[0];
  ASSERT_OK_AND_ASSIGN(SceneView lin, core->GetScene("lin"));
  EXPECT_EQ(lin.settings.view.metric.binning, engine::Binning::kLinear);
  EXPECT_EQ(lin.settings.view.metric.sample_offset, engine::SampleOffset::kR2);
  EXPECT_EQ(lin.settings.view.metric.estimator, engine::Estimator::kAuto);  // enum value 2
  ASSERT_OK_AND_ASSIGN(SceneView plain, core->GetScene("plain"));
  EXPECT_EQ(plain.settings.view.metric.binning, engine::MetricOptions{}.binning);
  EXPECT_EQ(plain.settings.view.metric.sample_offset, engine::MetricOptions{}.sample_offset);
  ASSERT_OK_AND_ASSIGN(SceneView paper, core->GetScene("paper"));
  EXPECT_EQ(paper.settings.view.metric.binning, engine::Binning::kNearest);
  EXPECT_EQ(paper.settings.view.metric.sample_offset, engine::SampleOffset::kCentre);
}

// The bytes version 3 appended to version 2's settings: the automatic
// search's budget, then every optimiser row not among version 2's
// positional ones by name (a frozen list: version 2's format).
size_t Version3Tail() {
  static const std::set<std::string> v2 = {"objective",    "coarse_views",    "scan_width",   "scan_height",
                                           "plane_views",  "starts",          "basin_sep_deg", "max_evals",
                                           "evals_per_start", "prune_rounds", "prune_margin", "polish_evals",
                                           "tol_deg",      "initial_step_deg", "speculate"};
  size_t tail = sizeof(double) + sizeof(uint32_t);
  for (const auto& row : engine::OptimiserOptionTable()) {
    if (!v2.contains(row.spec.name)) tail += sizeof(uint32_t) + std::string(row.spec.name).size() + sizeof(double);
  }
  return tail;
}

// A scene file as an older version wrote it: `magic` and the settings
// without the last `strip` bytes of today's.
void RewriteAs(const std::string& path, const std::string& magic, size_t strip) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.substr(0, 8), "VOPTSCN3");
  constexpr size_t kHead = 16, kCrc = 4;
  const std::string payload = bytes.substr(kHead, bytes.size() - kHead - kCrc - strip);
  const uint64_t length = payload.size();
  std::string out = magic + std::string(reinterpret_cast<const char*>(&length), sizeof length) + payload;
  const uint32_t crc = Crc32c(out.data(), out.size());
  out.append(reinterpret_cast<const char*>(&crc), sizeof crc);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << out;
}

// Version 1: before binning and sample offset (two trailing enums).
void RewriteAsVersion1(const std::string& path) {
  RewriteAs(path, "VOPTSCN1", Version3Tail() + 2 * sizeof(int32_t));
}

// It keeps the estimator it was measured with: nearest bins, centred samples.
TEST_F(StateDirTest, AVersion1SceneFileLoadsWithTheDefaults) {
  {
    auto core = Open();
    SceneSettings s = Small();
    s.view.metric.value_bins = 48;
    s.view.metric.estimator = engine::Estimator::kPlugin;
    ASSERT_OK(core->CreateScene("old", s).status());
    ASSERT_OK(LandNow(*core, "old", testing::MakeBlobs(12), Meta(4, 44)).status());
  }
  RewriteAsVersion1(File("old.scene"));
  SceneCore::StateReport report;
  auto core = Open(&report);
  EXPECT_EQ(report.scenes, 1);
  EXPECT_EQ(report.timesteps, 1);
  EXPECT_TRUE(report.skipped.empty()) << report.skipped[0];
  ASSERT_OK_AND_ASSIGN(SceneView old, core->GetScene("old"));
  EXPECT_EQ(old.settings.view.metric.value_bins, 48);
  EXPECT_EQ(old.settings.view.metric.estimator, engine::Estimator::kPlugin);
  EXPECT_EQ(old.settings.view.metric.binning, engine::Binning::kNearest);
  EXPECT_EQ(old.settings.view.metric.sample_offset, engine::SampleOffset::kCentre);
  EXPECT_EQ(old.current.meta.step, 4);
  // Written again in the current format.
  ASSERT_OK(core->UpdateScene("old", old.settings).status());
  std::ifstream f(File("old.scene"), std::ios::binary);
  std::string magic(8, '\0');
  f.read(magic.data(), 8);
  EXPECT_EQ(magic, "VOPTSCN3");
}

// Version 2 (before the budgets): the budgets' defaults.
TEST_F(StateDirTest, AVersion2SceneFileLoadsWithTheBudgetsDefaults) {
  {
    auto core = Open();
    SceneSettings s = Small();
    s.optimiser.pose_budget_ms = 250;
    s.auto_budget_ms = 40;
    s.view.metric.value_bins = 40;
    ASSERT_OK(core->CreateScene("two", s).status());
  }
  RewriteAs(File("two.scene"), "VOPTSCN2", Version3Tail());
  SceneCore::StateReport report;
  auto core = Open(&report);
  EXPECT_EQ(report.scenes, 1);
  EXPECT_TRUE(report.skipped.empty()) << report.skipped[0];
  ASSERT_OK_AND_ASSIGN(SceneView two, core->GetScene("two"));
  EXPECT_EQ(two.settings.view.metric.value_bins, 40);
  EXPECT_EQ(two.settings.optimiser.pose_budget_ms, engine::OptimiserOptions{}.pose_budget_ms);
  EXPECT_EQ(two.settings.auto_budget_ms, SceneSettings{}.auto_budget_ms);
}

// The options written by name come back, and a name this version lacks (a
// newer version's file) skips the scene naming the option.
TEST_F(StateDirTest, OptionsByNameRoundTripAndAnUnknownOneIsNamed) {
  {
    auto core = Open();
    SceneSettings s = Small();
    s.optimiser.pose_budget_ms = 250;
    s.auto_budget_ms = 40;
    ASSERT_OK(core->CreateScene("named", s).status());
    ASSERT_OK(core->CreateScene("newer", s).status());
  }
  {
    // Rename the option in newer.scene (same length: the frame's CRC is redone).
    std::ifstream in(File("newer.scene"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = bytes.find("pose_budget_ms");
    ASSERT_NE(at, std::string::npos);
    bytes.replace(at, 14, "pose_budget_xx");
    const uint32_t crc = Crc32c(bytes.data(), bytes.size() - 4);
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
    std::ofstream(File("newer.scene"), std::ios::binary | std::ios::trunc) << bytes;
  }
  SceneCore::StateReport report;
  auto core = Open(&report);
  EXPECT_EQ(report.scenes, 1);
  ASSERT_OK_AND_ASSIGN(SceneView named, core->GetScene("named"));
  EXPECT_EQ(named.settings.optimiser.pose_budget_ms, 250);
  EXPECT_EQ(named.settings.auto_budget_ms, 40);
  ASSERT_EQ(report.skipped.size(), 1u);
  EXPECT_NE(report.skipped[0].find("pose_budget_xx"), std::string::npos) << report.skipped[0];
}

TEST_F(StateDirTest, ARefusedPushLeavesTheKeptTimestep) {
  {
    auto core = Open();
    ASSERT_OK(core->CreateScene("a", Small()).status());
    ASSERT_OK(LandNow(*core, "a", testing::MakeBlobs(12), Meta(1, 11)).status());
    engine::Volume nan = testing::MakeBlobs(12);
    nan.data[5] = std::nanf("");
    EXPECT_FALSE(LandNow(*core, "a", nan, Meta(2, 22)).ok());  // nan policy reject: refused at upload
  }
  auto core = Open();
  ASSERT_OK_AND_ASSIGN(SceneView a, core->GetScene("a"));
  EXPECT_EQ(a.current.meta.step, 1);
  EXPECT_FALSE(fs::exists(File("a.step.tmp")));
}

TEST_F(StateDirTest, DamagedFilesAreNamedAndNotServed) {
  {
    auto core = Open();
    for (const char* n : {"cut", "flip", "badscene", "ok"}) {
      ASSERT_OK(core->CreateScene(n, Small()).status());
      ASSERT_OK(LandNow(*core, n, testing::MakeBlobs(12), Meta(3, 33)).status());
    }
  }
  fs::resize_file(File("cut.step"), fs::file_size(File("cut.step")) - 100);  // a partial write
  {
    std::fstream f(File("flip.step"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x5a');  // one byte of the values
  }
  {
    std::fstream f(File("badscene.scene"), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(20);
    f.put('\x01');
  }
  std::ofstream(File("ok.step.tmp")) << "an interrupted write";
  fs::copy_file(File("ok.step"), File("orphan.step"));
  SceneCore::StateReport report;
  auto core = Open(&report);
  std::string skipped;
  for (const auto& s : report.skipped) skipped += s + "\n";
  EXPECT_NE(skipped.find(File("cut.step") + ": "), std::string::npos) << skipped;
  EXPECT_NE(skipped.find("partial"), std::string::npos) << skipped;
  EXPECT_NE(skipped.find(File("flip.step") + ": '" + File("flip.step") + "' damaged: CRC-32C"), std::string::npos)
      << skipped;
  EXPECT_NE(skipped.find(File("badscene.scene")), std::string::npos) << skipped;
  EXPECT_EQ(report.removed.size(), 2u);
  EXPECT_FALSE(fs::exists(File("ok.step.tmp")));
  EXPECT_FALSE(fs::exists(File("orphan.step")));
  // The scenes whose timestep is damaged are there, without it; the scene
  // whose settings are damaged is not.
  ASSERT_OK_AND_ASSIGN(SceneView cut, core->GetScene("cut"));
  EXPECT_FALSE(cut.has_timestep);
  ASSERT_OK_AND_ASSIGN(SceneView flip, core->GetScene("flip"));
  EXPECT_FALSE(flip.has_timestep);
  EXPECT_EQ(core->GetScene("badscene").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(core->GetScene("orphan").status().code(), StatusCode::kNotFound);
  ASSERT_OK_AND_ASSIGN(SceneView ok, core->GetScene("ok"));
  EXPECT_EQ(ok.current.meta.step, 3);
  // A new scene of a damaged one's name starts clean: no stale timestep.
  ASSERT_OK(core->CreateScene("badscene", Small()).status());
  EXPECT_FALSE(fs::exists(File("badscene.step")));
}

TEST_F(StateDirTest, NamesThatAreNoFileNameAndCallsBeforeTheLoadAreRefused) {
  CoreOptions o;
  o.state_dir = dir_;
  SceneCore early(std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value(), o);
  EXPECT_EQ(early.CreateScene("a", Small()).status().code(), StatusCode::kFailedPrecondition);
  ASSERT_OK(early.LoadState().status());
  EXPECT_EQ(early.LoadState().status().code(), StatusCode::kFailedPrecondition);
  for (const char* bad : {"..", ".", "a/b", ""}) {
    auto r = early.CreateScene(bad, Small());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_TRUE(early.ListScenes().empty());
}

TEST_F(StateDirTest, AStateDirThatIsAFileIsInvalidArgument) {
  const std::string file = File("plain");
  std::ofstream(file) << "x";
  CoreOptions o;
  o.state_dir = file;
  SceneCore core(std::move(engine::CreateEngine(engine::EngineKind::kCpu)).value(), o);
  auto r = core.LoadState();
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find(file), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace vopt::core
