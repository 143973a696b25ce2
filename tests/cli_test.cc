// The vopt CLI as a user runs it: JSON on stdout, one-line errors, files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "test_util.h"
#include "vopt/engine/io.h"

namespace vopt {
namespace {

struct Run {
  int code;
  std::string out, err;
};

Run Vopt(const std::string& args) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string err_path = (dir / ("vopt_cli_err_" + std::to_string(::getpid()))).string();
  const std::string cmd = std::string(VOPT_CLI_PATH) + " " + args + " 2>" + err_path;
  Run r;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  r.code = WEXITSTATUS(pclose(p));
  FILE* e = fopen(err_path.c_str(), "r");
  while (e && (n = fread(buf.data(), 1, buf.size(), e)) > 0) r.err.append(buf.data(), n);
  if (e) fclose(e);
  std::filesystem::remove(err_path);
  return r;
}

std::string Iron() { return vopt::testing::DataPath("ironprot.nrrd"); }

TEST(Cli, EvalJsonHasTheInterfaceFields) {
  const auto r = Vopt("eval " + Iron() + " --theta 0.3 --phi 0.2 --width 32 --height 32 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);  // exactly one JSON object
  for (const char* f : {"theta", "phi", "mi_bits", "mi_plugin_bits", "h_x_bits", "h_y_bits", "h_xy_bits",
                        "samples", "occupied_cells", "samples_marched", "samples_skipped", "empty",
                        "engine", "elapsed_ms"}) {
    EXPECT_TRUE(j.contains(f)) << f;
  }
  EXPECT_GT(j["mi_bits"].get<double>(), 0.0);
  EXPECT_FALSE(j["empty"].get<bool>());
}

// docs/spec.md §2's camera terms in the JSON, in world coordinates: the same
// volume at two origins gives the same view-up and angle, and eye and focal
// point moved by the origin.
std::string WriteShifted(const std::string& name, double ox, double oy, double oz) {
  engine::Volume v;
  v.nx = 12;
  v.ny = 9;
  v.nz = 7;
  v.sx = 1.5f;
  v.sy = 0.5f;
  v.sz = 2.0f;
  v.ox = ox;
  v.oy = oy;
  v.oz = oz;
  v.data.resize(v.voxel_count());
  for (size_t i = 0; i < v.data.size(); ++i) v.data[i] = static_cast<float>((i * 7919) % 101) / 100.0f;
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  EXPECT_TRUE(engine::WriteNrrd(path, v, false).ok());
  return path;
}

TEST(Cli, CameraTermsMoveWithTheFilesOrigin) {
  const std::string at0 = WriteShifted("vopt_cli_cam0.nrrd", 0, 0, 0);
  const std::string moved = WriteShifted("vopt_cli_cam1.nrrd", -10, 5, 100);
  const std::string args = " --theta 0.4 --phi 1.2 --width 16 --height 12 --fov 25 --engine cpu --json";
  const auto a = Vopt("eval " + at0 + args), b = Vopt("eval " + moved + args);
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  for (const char* f : {"eye", "focal_point", "view_up", "view_angle_deg"}) {
    ASSERT_TRUE(ja.contains(f)) << f;
    ASSERT_TRUE(jb.contains(f)) << f;
  }
  const double o[3] = {-10, 5, 100}, centre[3] = {0.5 * 11 * 1.5, 0.5 * 8 * 0.5, 0.5 * 6 * 2.0};
  for (int k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(ja["focal_point"][k].get<double>(), centre[k]) << k;
    EXPECT_DOUBLE_EQ(jb["focal_point"][k].get<double>(), o[k] + centre[k]) << k;
    EXPECT_NEAR(jb["eye"][k].get<double>() - ja["eye"][k].get<double>(), o[k], 1e-9) << k;
    EXPECT_EQ(jb["view_up"][k].get<double>(), ja["view_up"][k].get<double>()) << k;
  }
  EXPECT_EQ(ja["view_angle_deg"].get<double>(), 25.0);
  EXPECT_EQ(jb["view_angle_deg"].get<double>(), 25.0);
  // The eye is d = 4 bounding radii from the focal point.
  double dist2 = 0, r2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = jb["eye"][k].get<double>() - jb["focal_point"][k].get<double>();
    dist2 += d * d;
    r2 += centre[k] * centre[k];
  }
  EXPECT_NEAR(std::sqrt(dist2), 4.0 * std::sqrt(r2), 1e-9);

  // render, best and map's best/worst/median carry them too.
  const std::string png = (std::filesystem::temp_directory_path() / "vopt_cli_cam.png").string();
  auto r = Vopt("render " + moved + args + " --png " + png);
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["eye"], jb["eye"]);
  EXPECT_EQ(j["view_up"], jb["view_up"]);
  r = Vopt("best " + moved + " --width 12 --height 12 --max-evals 8 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  for (const char* f : {"eye", "focal_point", "view_up", "view_angle_deg"}) EXPECT_TRUE(j.contains(f)) << f;
  r = Vopt("map " + moved + " --grid 4x3 --width 12 --height 12 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  for (const char* which : {"best", "worst", "median"}) {
    for (const char* f : {"eye", "focal_point", "view_up", "view_angle_deg"}) {
      EXPECT_TRUE(j[which].contains(f)) << which << "." << f;
    }
    EXPECT_DOUBLE_EQ(j[which]["focal_point"][2].get<double>(), 100 + centre[2]);
  }
  std::filesystem::remove(png);
  std::filesystem::remove(at0);
  std::filesystem::remove(moved);
}

TEST(Cli, BestAndMapJson) {
  auto r = Vopt("best " + Iron() + " --width 24 --height 24 --max-evals 30 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_LE(j["evaluations"].get<int>(), 32 + 30);  // the 32-view scan, then at most 30 Nelder-Mead
  EXPECT_EQ(j["views"].size(), j["evaluations"].get<size_t>());
  EXPECT_GE(j["theta"].get<double>(), -M_PI);
  EXPECT_LT(j["theta"].get<double>(), M_PI);
  for (const char* f : {"phi", "mi_bits", "starts", "converged", "engine", "elapsed_ms"}) EXPECT_TRUE(j.contains(f)) << f;

  const std::string png = (std::filesystem::temp_directory_path() / "vopt_cli_map.png").string();
  r = Vopt("map " + Iron() + " --grid 8x4 --width 16 --height 16 --engine cpu --json --png " + png);
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["grid"], "8x4");
  EXPECT_EQ(j["views"].size(), 32u);
  EXPECT_GE(j["best"]["mi_bits"].get<double>(), j["worst"]["mi_bits"].get<double>());
  auto img = engine::ReadPng(png);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_GT(img->width, 0);
  std::filesystem::remove(png);
}

TEST(Cli, RenderWritesAPng) {
  const std::string png = (std::filesystem::temp_directory_path() / "vopt_cli_render.png").string();
  const auto r = Vopt("render " + Iron() + " --theta 0 --phi 0 --width 40 --height 30 --engine cpu --png " + png);
  ASSERT_EQ(r.code, 0) << r.err;
  auto img = engine::ReadPng(png);
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->width, 40);
  EXPECT_EQ(img->height, 30);
  std::filesystem::remove(png);
}

TEST(Cli, ErrorsAreOneLineAndNonZero) {
  for (const std::string& args :
       {std::string("eval /no/such/file.nrrd --theta 0 --phi 0"), "eval " + Iron() + " --theta 0",
        "eval " + Iron() + " --theta 0 --phi 0 --bins 1", "eval " + Iron() + " --theta x --phi 0",
        "map " + Iron() + " --grid 36by36", "eval " + Iron() + " --theta 0 --phi 0 --estimator magic",
        "eval " + Iron() + " --theta 0 --phi 0 --frobnicate 2", std::string("frob"),
        "best " + Iron() + " --max-evals 0", "eval " + Iron() + " --theta 0 --phi 0 --tf /no/tf.json"}) {
    const auto r = Vopt(args + " --json");
    EXPECT_NE(r.code, 0) << args;
    EXPECT_TRUE(r.out.empty()) << args << ": stdout " << r.out;
    ASSERT_FALSE(r.err.empty()) << args;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << args << ": " << r.err;  // one line
    EXPECT_EQ(r.err.rfind("vopt: ", 0), 0u) << r.err;
  }
}

TEST(Cli, RawVolumesNeedTheirHeader) {
  const auto r = Vopt("eval " + Iron() + " --theta 0 --phi 0 --dtype u8");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("--dims"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vopt
