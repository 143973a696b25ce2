// Transfer-function files: the project's JSON, ParaView presets with and
// without points, validation and file errors.
#include <gtest/gtest.h>

#include <array>
#include <string>

#include "io_test_util.h"
#include "test_util.h"
#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

// ------------------------------------------------- transfer functions ----

TEST(TransferFunctionIo, ReadsRainbow) {
  StatusOr<TransferFunctionSpec> tf = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  EXPECT_EQ(tf->table_size, 256);
  EXPECT_EQ(tf->density, 1.0);
  ASSERT_EQ(tf->points.size(), 6u);
  EXPECT_EQ(tf->points[0].x, 0.0);
  EXPECT_EQ(tf->points[1].x, 0.15);
  EXPECT_EQ(tf->points[1].rgba, (std::array<double, 4>{0.1, 0.1, 0.6, 0.0}));
  EXPECT_EQ(tf->points[4].rgba, (std::array<double, 4>{1.0, 0.8, 0.1, 0.25}));
  EXPECT_EQ(tf->points[5].x, 1.0);
  EXPECT_EQ(tf->points[5].rgba[3], 0.6);
}

TEST(TransferFunctionIo, DefaultsAndSorting) {
  StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(
      R"({"points": [{"x": 1, "rgba": [1, 1, 1, 1]}, {"x": 0, "rgba": [0, 0, 0, 0]},
                     {"x": 0.5, "rgba": [0.2, 0, 0, 0]}, {"x": 0.5, "rgba": [0.8, 0, 0, 0]}]})",
      "t.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  EXPECT_EQ(tf->table_size, 256);
  EXPECT_EQ(tf->density, 1.0);
  ASSERT_EQ(tf->points.size(), 4u);
  EXPECT_EQ(tf->points[0].x, 0.0);
  EXPECT_EQ(tf->points[1].rgba[0], 0.2);  // stable among equal x
  EXPECT_EQ(tf->points[2].rgba[0], 0.8);
  EXPECT_EQ(tf->points[3].x, 1.0);

  tf = ParseTransferFunctionJson(
      R"({"table_size": 1024, "density": 2.5, "points": [{"x": 0.5, "rgba": [0, 0, 0, 0]}]})",
      "t.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  EXPECT_EQ(tf->table_size, 1024);
  EXPECT_EQ(tf->density, 2.5);
}

void ExpectPoint(const TfControlPoint& p, double x, std::array<double, 4> rgba) {
  EXPECT_NEAR(p.x, x, 1e-12);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(p.rgba[c], rgba[c], 1e-12) << "component " << c;
}

TEST(TransferFunctionIo, ParaViewPresetWithPoints) {
  // Colour knots at data values 0 and 100, opacity knots at 0, 25 and 100:
  // control points at the union {0, 0.25, 1}.
  StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(R"([
    {"ColorSpace": "RGB", "Name": "test",
     "RGBPoints": [100, 1, 0.5, 0,  0, 0, 0.5, 1],
     "Points": [0, 0, 0.5, 0,  25, 0.2, 0.5, 0,  100, 1, 0.5, 0]},
    {"Name": "ignored", "RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1]}
  ])", "preset.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->points.size(), 3u);
  ExpectPoint(tf->points[0], 0.0, {0.0, 0.5, 1.0, 0.0});
  ExpectPoint(tf->points[1], 0.25, {0.25, 0.5, 0.75, 0.2});
  ExpectPoint(tf->points[2], 1.0, {1.0, 0.5, 0.0, 1.0});

  // The opacity span wider than the colour span: colour is held at its ends.
  tf = ParseTransferFunctionJson(R"({"RGBPoints": [-10, 0, 0, 1,  10, 1, 0, 0],
                                     "Points": [-30, 0, 0.5, 0,  30, 1, 0.5, 0]})",
                                 "wide.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->points.size(), 4u);
  ExpectPoint(tf->points[0], 0.0, {0, 0, 1, 0});
  ExpectPoint(tf->points[1], 1.0 / 3.0, {0, 0, 1, 1.0 / 3.0});
  ExpectPoint(tf->points[2], 2.0 / 3.0, {1, 0, 0, 2.0 / 3.0});
  ExpectPoint(tf->points[3], 1.0, {1, 0, 0, 1});
}

TEST(TransferFunctionIo, ParaViewPresetWithoutPointsRamps) {
  StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(
      R"([{"Name": "rgb", "RGBPoints": [2, 1, 0, 0,  3, 0, 1, 0,  6, 0, 0, 1]}])", "ramp.json");
  ASSERT_TRUE(tf.ok()) << tf.status().ToString();
  ASSERT_EQ(tf->points.size(), 3u);
  ExpectPoint(tf->points[0], 0.0, {1, 0, 0, 0});
  ExpectPoint(tf->points[1], 0.25, {0, 1, 0, 0.25});
  ExpectPoint(tf->points[2], 1.0, {0, 0, 1, 1});
}

TEST(TransferFunctionIo, ValidationErrors) {
  struct Case {
    const char* json;
    const char* keyword;
  };
  const std::vector<Case> cases = {
      {R"({"points": [{"x": 0, "rgba": [0, 0, 0, 0]}, {"x": 0.5, "rgba": [0, 0, 0, 0]},
                      {"x": 1, "rgba": [0, 0, 0, 1.5]}]})",
       "tf.json: points[2].rgba[3] = 1.5 out of range: every component must be in [0, 1]"},
      {R"({"points": []})", "points empty"},
      {R"({"density": 1})", "'points' missing"},
      {R"({"points": {}})", "points is object"},
      {R"({"points": [{"x": 1.5, "rgba": [0, 0, 0, 0]}]})", "points[0].x = 1.5 out of range"},
      {R"({"points": [{"x": -0.1, "rgba": [0, 0, 0, 0]}]})", "points[0].x = -0.1"},
      {R"({"points": [{"x": "0", "rgba": [0, 0, 0, 0]}]})", "points[0].x is string"},
      {R"({"points": [{"rgba": [0, 0, 0, 0]}]})", "points[0].x missing"},
      {R"({"points": [{"x": 0}]})", "points[0].rgba missing"},
      {R"({"points": [{"x": 0, "rgba": [0, 0, 0]}]})", "points[0].rgba is an array of 3"},
      {R"({"points": [{"x": 0, "rgba": [0, -1, 0, 0]}]})", "points[0].rgba[1] = -1 out of range"},
      {R"({"points": [{"x": 0, "rgba": [0, 0, null, 0]}]})", "points[0].rgba[2] is null"},
      {R"({"points": [{"x": 0, "rgb": [0, 0, 0]}]})", "unknown key 'rgb'"},
      {R"({"points": [3]})", "points[0] is number"},
      {R"({"table_size": 1, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "table_size = 1"},
      {R"({"table_size": 65537, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "table_size"},
      {R"({"table_size": 2.5, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "integer"},
      {R"({"table_size": "256", "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "table_size is"},
      {R"({"density": 0, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "density = 0"},
      {R"({"density": -2, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "must be > 0"},
      {R"({"tabel_size": 256, "points": [{"x": 0, "rgba": [0, 0, 0, 0]}]})", "'tabel_size'"},
      {R"({"points": [{"x": 0, "rgba": [0, 0, 0, 0]}])", "malformed json"},
      {R"(42)", "top level is number"},
      {R"([])", "empty array"},
      {R"([{"Name": "x"}])", "RGBPoints"},
      {R"([{"RGBPoints": [0, 0, 0, 0, 1, 1, 1]}])", "[0].RGBPoints has 7 numbers"},
      {R"([{"RGBPoints": [0, 0, 0, 0, 1, 1, 2, 1]}])", "[0].RGBPoints[6] = 2 out of range"},
      {R"([{"RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1], "Points": [0, 1.5, 0.5, 0]}])",
       "[0].Points[1] = 1.5 out of range: every opacity"},
      {R"({"RGBPoints": [5, 0, 0, 0, 5, 1, 1, 1]})", "span"},
      {R"({"RGBPoints": "red"})", "RGBPoints is string"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.json);
    StatusOr<TransferFunctionSpec> tf = ParseTransferFunctionJson(c.json, "tf.json");
    ASSERT_FALSE(tf.ok());
    EXPECT_EQ(tf.status().code(), StatusCode::kInvalidArgument);
    EXPECT_CONTAINS(tf.status().message(), "tf.json: ");
    EXPECT_CONTAINS(tf.status().message(), c.keyword);
  }
}

TEST_F(IoTest, TransferFunctionFileErrors) {
  const std::string missing = Path("missing_tf.json");
  EXPECT_REFUSED(ReadTransferFunction(missing).status(), StatusCode::kNotFound, missing,
               "no such file");
  const std::string bad = Write("bad_tf.json", "{\"points\": [");
  EXPECT_REFUSED(ReadTransferFunction(bad).status(), StatusCode::kInvalidArgument, bad,
               "malformed json");
}

}  // namespace
}  // namespace vopt::engine
