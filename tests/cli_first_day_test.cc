// Issue 38, "A scientist's first day": the CLI's rough edges, as a new user
// meets them. Item 4: --deg, and a warning for radians that look like
// degrees. Item 5: a flat MI landscape is said. Item 9: an ambiguous .vti is
// refused, naming its arrays. Item 15: the image size and estimator beside
// every MI. Item 16: "not converged" explained. Item 17: hidden data warned
// about, naming the option to change.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.h"
#include "test_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/types.h"

namespace vopt {
namespace {

std::string Iron() { return vopt::testing::DataPath("ironprot.nrrd"); }


nlohmann::json Json(const Run& r) {
  EXPECT_EQ(r.code, 0) << r.err;
  return r.code == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
}

constexpr double kDeg = M_PI / 180.0;
const std::string kSmall = " --width 24 --height 24 --engine cpu";

// ------------------------------------------------------------ item 4

TEST(CliFirstDay, DegGivesTheAnglesInDegrees) {
  const auto deg = Json(Vopt("eval " + Iron() + " --theta 30 --phi 20 --deg --json" + kSmall));
  char pose[96];
  std::snprintf(pose, sizeof pose, " --theta %.17g --phi %.17g", 30 * kDeg, 20 * kDeg);
  const auto rad = Json(Vopt("eval " + Iron() + pose + " --json" + kSmall));
  ASSERT_TRUE(deg.contains("theta") && rad.contains("theta"));
  EXPECT_NEAR(deg["theta"].get<double>(), 30 * kDeg, 1e-12);
  EXPECT_NEAR(deg["phi"].get<double>(), 20 * kDeg, 1e-12);
  EXPECT_NEAR(deg["theta_deg"].get<double>(), 30, 1e-9);
  EXPECT_NEAR(deg["phi_deg"].get<double>(), 20, 1e-9);
  EXPECT_NEAR(deg["mi_bits"].get<double>(), rad["mi_bits"].get<double>(), 1e-6);
  // The text output gives the degrees back.
  const auto text = Vopt("eval " + Iron() + " --theta 30 --phi 20 --deg" + kSmall);
  ASSERT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find("30.0000 deg, 20.0000 deg"), std::string::npos) << text.out;
  // render and best --from take it too.
  const std::string png = TempPath("deg.png");
  const auto render = Json(Vopt("render " + Iron() + " --theta 30 --phi 20 --deg --png " + png + " --json" + kSmall));
  EXPECT_NEAR(render["theta"].get<double>(), 30 * kDeg, 1e-12);
  std::filesystem::remove(png);
  const auto best = Json(Vopt("best " + Iron() + " --coarse 0 --starts 0 --from 30,20 --deg --max-evals 3 --polish 0 "
                                                 "--json" + kSmall));
  ASSERT_TRUE(best.contains("views") && !best["views"].empty()) << best;
  EXPECT_NEAR(best["views"][0]["theta"].get<double>(), 30 * kDeg, 1e-12) << "the seed is the first view";
  EXPECT_NEAR(best["views"][0]["phi"].get<double>(), 20 * kDeg, 1e-12);
}

TEST(CliFirstDay, RadiansThatLookLikeDegreesAreWarnedAbout) {
  const auto r = Vopt("eval " + Iron() + " --theta 90 --phi 30" + kSmall);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("vopt: warning: option --theta 90 --phi 30 read as radians"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("|theta| > 2*pi and |phi| > pi/2 look like degrees"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("add --deg"), std::string::npos) << r.err;
  // phi alone past pi/2; --from too.
  const auto phi = Vopt("eval " + Iron() + " --theta 0.5 --phi 2" + kSmall);
  EXPECT_NE(phi.err.find("|phi| > pi/2 looks like degrees"), std::string::npos) << phi.err;
  const auto from = Vopt("best " + Iron() + " --coarse 0 --starts 0 --from 90,30 --max-evals 3 --polish 0" + kSmall);
  EXPECT_EQ(from.code, 0) << from.err;
  EXPECT_NE(from.err.find("option --from 90,30 read as radians"), std::string::npos) << from.err;
  // In range, or under --deg: no warning; --quiet silences it.
  for (const std::string& args : {std::string(" --theta 6.2 --phi -1.5"), std::string(" --theta 90 --phi 30 --deg"),
                                  std::string(" --theta 90 --phi 30 --quiet")}) {
    const auto ok = Vopt("eval " + Iron() + args + kSmall);
    EXPECT_EQ(ok.code, 0) << args << ": " << ok.err;
    EXPECT_EQ(ok.err.find("--deg"), std::string::npos) << args << ": " << ok.err;
  }
  // A non-finite angle is refused naming the option.
  const auto inf = Vopt("eval " + Iron() + " --theta inf --phi 0 --deg" + kSmall);
  EXPECT_NE(inf.code, 0);
  EXPECT_NE(inf.err.find("--theta"), std::string::npos) << inf.err;
}

// ------------------------------------------------------------ item 5

TEST(CliFirstDay, FlatLandscapeIsSaid) {
  const std::string constant = WriteVolume("constant.nrrd", 24, [](int, int, int) { return 3.0f; });
  const auto best = Vopt("best " + constant + " --coarse 16 --plane-views 0 --max-evals 10 --json" + kSmall);
  const auto bj = Json(best);
  ASSERT_TRUE(bj.contains("flat_landscape")) << best.out;
  EXPECT_TRUE(bj["flat_landscape"].get<bool>());
  EXPECT_NE(best.err.find("the MI landscape is flat"), std::string::npos) << best.err;
  EXPECT_NE(best.err.find("The field is constant (every value is 3)"), std::string::npos) << best.err;
  const auto text = Vopt("best " + constant + " --coarse 16 --plane-views 0 --max-evals 10" + kSmall);
  EXPECT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.err.find("vopt: warning: the MI landscape is flat"), std::string::npos) << text.err;
  const auto map = Vopt("map " + constant + " --grid 4x3 --json" + kSmall);
  const auto mj = Json(map);
  EXPECT_TRUE(mj["flat_landscape"].get<bool>()) << map.out;
  EXPECT_NE(map.err.find("every one of the 12 views of the map scored 0 bits"), std::string::npos) << map.err;
  const auto eval = Vopt("eval " + constant + " --theta 0.3 --phi 0.2" + kSmall);
  EXPECT_NE(eval.err.find("The field is constant"), std::string::npos) << eval.err;
  // A field that varies: not flat, no warning.
  const auto iron = Json(Vopt("best " + Iron() + " --coarse 16 --plane-views 0 --max-evals 10 --json" + kSmall));
  EXPECT_FALSE(iron["flat_landscape"].get<bool>());
  const auto iron_map = Vopt("map " + Iron() + " --grid 4x3 --json" + kSmall);
  EXPECT_FALSE(Json(iron_map)["flat_landscape"].get<bool>());
  EXPECT_EQ(iron_map.err.find("flat"), std::string::npos) << iron_map.err;
  std::filesystem::remove(constant);
}

// ------------------------------------------------------------ item 9

TEST(CliFirstDay, AmbiguousVtiIsRefusedNamingItsArrays) {
  const std::string dir = VOPT_TEST_FILES_DIR;
  // The committed file names its active scalars: read without --array.
  EXPECT_EQ(Vopt("eval " + dir + "/ascii.vti --theta 0.3 --phi 0.2" + kSmall).code, 0);
  // The same file without PointData Scalars=: two arrays, neither active.
  std::ifstream in(dir + "/ascii.vti");
  std::stringstream text;
  text << in.rdbuf();
  std::string vti = text.str();
  const std::string active = " Scalars=\"density\"";
  const size_t at = vti.find(active);
  ASSERT_NE(at, std::string::npos);
  vti.erase(at, active.size());
  const std::string path = TempPath("two_arrays.vti");
  std::ofstream(path) << vti;
  const auto r = Vopt("eval " + path + " --theta 0.3 --phi 0.2" + kSmall);
  EXPECT_NE(r.code, 0) << "the first array was taken silently: " << r.out;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'density'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'label'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--array"), std::string::npos) << r.err;
  // --array picks one.
  for (const char* name : {"density", "label"}) {
    const auto picked = Vopt("eval " + path + " --theta 0.3 --phi 0.2 --array " + name + kSmall);
    EXPECT_EQ(picked.code, 0) << name << ": " << picked.err;
  }
  std::filesystem::remove(path);
  // A legacy file without SCALARS and two one-component FIELD arrays: the same.
  const std::string legacy = TempPath("two_fields.vtk");
  std::ofstream(legacy) << "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 3 3\n"
                           "POINT_DATA 27\nFIELD f 2\n"
                        << "rho 1 27 float\n" << "0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26\n"
                        << "tau 1 27 float\n" << "26 25 24 23 22 21 20 19 18 17 16 15 14 13 12 11 10 9 8 7 6 5 4 3 2 1 0\n";
  const auto lr = Vopt("eval " + legacy + " --theta 0.3 --phi 0.2" + kSmall);
  EXPECT_NE(lr.code, 0) << lr.out;
  EXPECT_NE(lr.err.find("'rho', 'tau'"), std::string::npos) << lr.err;
  EXPECT_NE(lr.err.find("--array"), std::string::npos) << lr.err;
  EXPECT_EQ(Vopt("eval " + legacy + " --theta 0.3 --phi 0.2 --array tau" + kSmall).code, 0);
  std::filesystem::remove(legacy);
}

// ------------------------------------------------------------ item 15

// Every line of text output that gives an MI gives its image and estimator.
void ExpectEveryMiTagged(const std::string& out, const std::string& tag) {
  std::istringstream lines(out);
  std::string line;
  int mi_lines = 0;
  while (std::getline(lines, line)) {
    if (line.find(" mi ") == std::string::npos && line.rfind("mi ", 0) != 0) continue;
    ++mi_lines;
    EXPECT_NE(line.find(" bits " + tag), std::string::npos) << line;
  }
  EXPECT_GT(mi_lines, 0) << out;
}

TEST(CliFirstDay, EveryMiNamesItsImageAndEstimator) {
  const auto eval = Vopt("eval " + Iron() + " --theta 0.3 --phi 0.2" + kSmall);
  ASSERT_EQ(eval.code, 0) << eval.err;
  ExpectEveryMiTagged(eval.out, "[24x24 plugin]");
  const auto mm = Vopt("eval " + Iron() + " --theta 0.3 --phi 0.2 --binning nearest --estimator miller-madow" + kSmall);
  ExpectEveryMiTagged(mm.out, "[24x24 miller-madow]");
  const auto best = Vopt("best " + Iron() + " --coarse 16 --plane-views 0 --max-evals 10 --reference "
                                            "--reference-views 40 --width 20 --height 16 --engine cpu");
  ASSERT_EQ(best.code, 0) << best.err;
  ExpectEveryMiTagged(best.out, "[20x16 plugin]");
  const auto map = Vopt("map " + Iron() + " --grid 4x3 --preset fast --engine cpu");
  ASSERT_EQ(map.code, 0) << map.err;
  EXPECT_NE(map.out.find("best  "), std::string::npos) << map.out;
  std::istringstream lines(map.out);
  std::string line, tag;
  while (std::getline(lines, line)) {
    const size_t open = line.find(" bits [");
    if (open != std::string::npos) tag = line.substr(open + 6);
  }
  ASSERT_FALSE(tag.empty()) << map.out;
  EXPECT_NE(tag.find("x"), std::string::npos) << tag;  // the preset's image, whatever it is
  ExpectEveryMiTagged(map.out, tag);
  // The setting error's line names its own image.
  const auto setting = Vopt("best " + Iron() + " --coarse 8 --plane-views 0 --max-evals 6 --reference "
                                               "--reference-views 20 --setting-error --setting-res 32x32" + kSmall);
  ASSERT_EQ(setting.code, 0) << setting.err;
  EXPECT_NE(setting.out.find("the answer has"), std::string::npos) << setting.out;
  EXPECT_NE(setting.out.find("bits [32x32 plugin], the reference best"), std::string::npos) << setting.out;
}

// ------------------------------------------------------------ item 16

TEST(CliFirstDay, NotConvergedSaysWhatItMeansAndWhatToChange) {
  // The budget spent.
  const auto r = Vopt("best " + Iron() + " --coarse 16 --plane-views 0 --max-evals 5 --evals-per-start 4 --polish 0" +
                      kSmall);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_NE(r.out.find("not converged"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("not converged: the Nelder-Mead run that found the best view stopped before its simplex "
                       "spanned less than --tol 0.25 deg: the search's budget is spent"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("of --max-evals 5 evaluations after the scan"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("raise --max-evals (e.g. 10) or --evals-per-start (now 4)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("or loosen --tol"), std::string::npos) << r.out;
  // Budget left: the run's own cap or pruning stopped it.
  const auto pruned = Vopt("best " + Iron() + " --coarse 16 --plane-views 0 --max-evals 400 --evals-per-start 0 "
                                              "--tol 20" + kSmall);
  ASSERT_EQ(pruned.code, 0) << pruned.err;
  if (pruned.out.find("not converged") != std::string::npos) {
    EXPECT_NE(pruned.out.find("evaluations were used, so the run hit its own budget"), std::string::npos) << pruned.out;
    EXPECT_NE(pruned.out.find("--prune-rounds 0"), std::string::npos) << pruned.out;
  }
  // A converged answer carries no note.
  const auto c = Vopt("best " + Iron() + " --coarse 16 --plane-views 0 --max-evals 400 --evals-per-start 0 --tol 20 "
                                         "--prune-rounds 0" + kSmall);
  ASSERT_EQ(c.code, 0) << c.err;
  ASSERT_NE(c.out.find(", converged"), std::string::npos) << c.out;
  EXPECT_EQ(c.out.find("not converged"), std::string::npos) << c.out;
}

// ------------------------------------------------------------ item 17

TEST(CliFirstDay, HiddenDataIsWarnedAboutNamingTheOption) {
  // A faint cloud (0.1) around one bright voxel (1.0): under the built-in
  // transfer function (transparent below 15 % of the range) only the voxel
  // shows.
  const std::string faint = WriteVolume("faint.nrrd", 24, [](int i, int j, int k) {
    if (i == 12 && j == 12 && k == 12) return 1.0f;
    const float x = (i - 11.5f) / 12, y = (j - 11.5f) / 12, z = (k - 11.5f) / 12;
    return x * x + y * y + z * z < 0.5f ? 0.1f : 0.0f;
  });
  const auto r = Vopt("eval " + faint + " --theta 0.3 --phi 0.2" + kSmall);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("vopt: warning: only "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("% of the ray samples of this view are visible"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("transparent below 15% of the value range [0, 1]"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--tf FILE"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--range LO:HI"), std::string::npos) << r.err;
  const auto best = Vopt("best " + faint + " --coarse 8 --plane-views 0 --max-evals 4 --json" + kSmall);
  EXPECT_EQ(best.code, 0) << best.err;
  EXPECT_NE(best.err.find("of the best view are visible"), std::string::npos) << best.err;
  const auto map = Vopt("map " + faint + " --grid 4x3" + kSmall);
  EXPECT_NE(map.err.find("of the map's views are visible"), std::string::npos) << map.err;
  // --range over the cloud's values shows it: no warning.
  const auto shown = Vopt("eval " + faint + " --theta 0.3 --phi 0.2 --range 0:0.12" + kSmall);
  ASSERT_EQ(shown.code, 0) << shown.err;
  EXPECT_EQ(shown.err.find("visible"), std::string::npos) << shown.err;
  // The bundled volume under the default transfer function: no warning.
  const auto iron = Vopt("eval " + Iron() + " --theta 0.3 --phi 0.2" + kSmall);
  EXPECT_EQ(iron.err.find("visible"), std::string::npos) << iron.err;
  std::filesystem::remove(faint);
}

}  // namespace
}  // namespace vopt
