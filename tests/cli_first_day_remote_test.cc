// Issue 38's CLI items in remote mode (a scene on a vopt-server in this
// process): --deg, the image and estimator beside every MI (best, scenes,
// watch), a flat landscape (map, watch), hidden data naming the scene's
// options.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <cstdlib>
#include <string>

#include "cli_run.h"
#include "service_fixtures.h"
#include "vopt/engine/io.h"
#include "vopt/server/server.h"

namespace vopt {
namespace {


class CliFirstDayRemote : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = server::Server::Start(vopt::testing::LoopbackOptions());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    server_ = std::move(s).value();
    at_ = " --server " + server_->address();
  }
  void TearDown() override {
    if (server_) server_->Drain();
  }
  // vopt push FILE as a new scene of 24x24 views that never searches on its own.
  void Push(const std::string& file, const std::string& scene) {
    const auto r = Vopt("push " + file + " --scene " + scene + at_ +
                        " --width 24 --height 24 --coarse 16 --plane-views 0 --max-evals 8 --auto-search never");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  std::unique_ptr<server::Server> server_;
  std::string at_;
};

TEST_F(CliFirstDayRemote, DegTagsFlatAndHiddenData) {
  const std::string blob = WriteVolume("remote_blob.nrrd", 20, [](int i, int j, int k) {
    const float x = (i - 9.5f) / 10, y = (j - 9.5f) / 10, z = (k - 9.5f) / 10;
    return std::exp(-3.0f * (x * x + 2 * y * y + 0.5f * z * z)) + 0.2f * x;
  });
  Push(blob, "blob");
  // --deg in remote mode.
  const auto e = Vopt("eval --scene blob --theta 30 --phi 20 --deg --json" + at_);
  ASSERT_EQ(e.code, 0) << e.err;
  const auto ej = nlohmann::json::parse(e.out);
  EXPECT_NEAR(ej["theta"].get<double>(), 30 * M_PI / 180, 1e-12);
  EXPECT_NEAR(ej["theta_deg"].get<double>(), 30, 1e-9);
  // The scene's image and estimator beside every MI.
  const auto best = Vopt("best --scene blob" + at_);
  ASSERT_EQ(best.code, 0) << best.err;
  EXPECT_NE(best.out.find(" bits [24x24 plugin]"), std::string::npos) << best.out;
  const auto scenes = Vopt("scenes" + at_);
  ASSERT_EQ(scenes.code, 0) << scenes.err;
  EXPECT_NE(scenes.out.find(" bits [24x24 plugin] (step 0)"), std::string::npos) << scenes.out;
  const auto watch = Vopt("watch --scene blob --count 1 --latest" + at_);
  ASSERT_EQ(watch.code, 0) << watch.err;
  EXPECT_NE(watch.out.find(" bits [24x24 plugin]"), std::string::npos) << watch.out;
  const auto wj = Vopt("watch --scene blob --count 1 --latest --json" + at_);
  ASSERT_EQ(wj.code, 0) << wj.err;
  EXPECT_FALSE(nlohmann::json::parse(wj.out)["flat_landscape"].get<bool>()) << wj.out;

  // A constant field: flat, in map and watch, and said.
  const std::string constant = WriteVolume("remote_constant.nrrd", 20, [](int, int, int) { return 2.0f; });
  Push(constant, "flat");
  const auto map = Vopt("map --scene flat --grid 4x3 --json" + at_);
  ASSERT_EQ(map.code, 0) << map.err;
  EXPECT_TRUE(nlohmann::json::parse(map.out)["flat_landscape"].get<bool>()) << map.out;
  EXPECT_NE(map.err.find("the MI landscape is flat"), std::string::npos) << map.err;
  EXPECT_NE(map.err.find("The field is constant (every value is 2)"), std::string::npos) << map.err;
  ASSERT_EQ(Vopt("best --scene flat --json" + at_).code, 0);
  const auto fw = Vopt("watch --scene flat --count 1 --latest --json" + at_);
  ASSERT_EQ(fw.code, 0) << fw.err;
  EXPECT_TRUE(nlohmann::json::parse(fw.out)["flat_landscape"].get<bool>()) << fw.out;
  EXPECT_NE(fw.err.find("the MI landscape is flat"), std::string::npos) << fw.err;

  // Hidden data: the warning names the scene's options, set at push.
  const std::string faint = WriteVolume("remote_faint.nrrd", 20, [](int i, int j, int k) {
    if (i == 10 && j == 10 && k == 10) return 1.0f;
    const float x = (i - 9.5f) / 10, y = (j - 9.5f) / 10, z = (k - 9.5f) / 10;
    return x * x + y * y + z * z < 0.5f ? 0.1f : 0.0f;
  });
  Push(faint, "faint");
  const auto hidden = Vopt("eval --scene faint --theta 0.3 --phi 0.2" + at_);
  ASSERT_EQ(hidden.code, 0) << hidden.err;
  EXPECT_NE(hidden.err.find("of the ray samples of this view are visible"), std::string::npos) << hidden.err;
  EXPECT_NE(hidden.err.find("--scene NAME --tf FILE --range LO:HI"), std::string::npos) << hidden.err;
  for (const auto& f : {blob, constant, faint}) std::filesystem::remove(f);
}

// Item 6: `vopt follow --help` works where the Python package is not
// installed (the source tree's script runs; its help needs only the
// standard library).
TEST(CliFollow, HelpWorksWithoutTheInstalledPackage) {
  ASSERT_EQ(setenv("VOPT_PYTHON", "/usr/bin/python3", 1), 0);
  const auto r = Vopt("follow --help");
  unsetenv("VOPT_PYTHON");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("--pattern"), std::string::npos) << r.out << r.err;
}

}  // namespace
}  // namespace vopt
