// The vopt CLI as a user runs it: JSON on stdout, one-line errors, files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cli_run.h"
#include "test_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/presets.h"
#include "vopt/engine/types.h"

namespace vopt {
namespace {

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

// The setting error in local mode: under the query's own configuration it
// is the search regret again; under a finer one its numbers hang together.
TEST(Cli, BestSettingError) {
  const std::string base = "best " + Iron() + " --width 24 --height 24 --max-evals 20 --engine cpu --json --reference "
                           "--reference-views 60 --setting-error";
  auto same = Vopt(base + " --setting-res 24x24 --setting-step 0.5");
  ASSERT_EQ(same.code, 0) << same.err;
  auto j = nlohmann::json::parse(same.out);
  ASSERT_TRUE(j.contains("setting_error")) << same.out;
  EXPECT_DOUBLE_EQ(j["setting_error"]["fraction"].get<double>(), j["regret_fraction"].get<double>());
  EXPECT_DOUBLE_EQ(j["setting_error"]["returned_mi_bits"].get<double>(), j["mi_bits"].get<double>());
  auto fine = Vopt(base + " --setting-res 40x40 --setting-step 0.25");
  ASSERT_EQ(fine.code, 0) << fine.err;
  auto f = nlohmann::json::parse(fine.out)["setting_error"];
  EXPECT_EQ(f["width"].get<int>(), 40);
  EXPECT_EQ(f["step_factor"].get<double>(), 0.25);
  EXPECT_NEAR(f["bits"].get<double>(), f["reference_mi_bits"].get<double>() - f["returned_mi_bits"].get<double>(), 1e-12);
  EXPECT_GE(f["reference_max_bits"].get<double>(), f["reference_mi_bits"].get<double>());
  auto alone = Vopt("best " + Iron() + " --width 24 --height 24 --engine cpu --setting-error");
  EXPECT_EQ(alone.code, 1) << alone.err;
  EXPECT_NE(alone.err.find("--setting-error needs --reference"), std::string::npos) << alone.err;
  auto bad = Vopt(base + " --setting-res 40by40");
  EXPECT_EQ(bad.code, 1) << bad.err;
  EXPECT_NE(bad.err.find("option --setting-res '40by40' invalid"), std::string::npos) << bad.err;
}

TEST(Cli, BestAndMapJson) {
  auto r = Vopt("best " + Iron() + " --width 24 --height 24 --max-evals 30 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  // The default scan (F(128) and 96 views per coordinate circle, issue 12),
  // then at most 30 Nelder-Mead evaluations.
  const engine::OptimiserOptions d;
  EXPECT_EQ(j["scan_evaluations"].get<int>(), d.coarse_views + 3 * d.plane_views - 6);
  EXPECT_LE(j["evaluations"].get<int>(), d.coarse_views + 3 * d.plane_views - 6 + 30);
  EXPECT_EQ(j["views"].size(), j["evaluations"].get<size_t>());
  // One launch for the scan, then at least one per Nelder-Mead round; never
  // more than the views.
  EXPECT_GE(j["launches"].get<int>(), 2);
  EXPECT_LT(j["launches"].get<int>(), j["evaluations"].get<int>());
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

// --transparent (docs/spec.md §3): alpha 0 where the rays saw nothing,
// between 0 and 255 over the data; the opaque render has alpha 255 everywhere
// and equals the transparent one composited over black; the annotation
// drawn over a transparent render is opaque.
TEST(Cli, TransparentRendersCarryTheOpacity) {
  const std::string opaque = TempPath("opaque.png"), clear = TempPath("clear.png"), drawn = TempPath("drawn.png");
  const std::string args = " --theta 0.4 --phi 0.3 --width 64 --height 64 --engine cpu --quiet --png ";
  ASSERT_EQ(Vopt("render " + Iron() + args + opaque + " --plain").code, 0);
  ASSERT_EQ(Vopt("render " + Iron() + args + clear + " --plain --transparent").code, 0);
  ASSERT_EQ(Vopt("render " + Iron() + args + drawn + " --transparent").code, 0);
  auto o = engine::ReadPng(opaque), t = engine::ReadPng(clear), d = engine::ReadPng(drawn);
  ASSERT_TRUE(o.ok() && t.ok() && d.ok());
  int translucent = 0, worst = 0;
  for (size_t q = 0; q < o->rgba.size(); q += 4) {
    EXPECT_EQ(o->rgba[q + 3], 255);
    translucent += t->rgba[q + 3] > 0 && t->rgba[q + 3] < 255;
    for (int k = 0; k < 3; ++k) {
      const int back = static_cast<int>(std::lround(t->rgba[q + k] * t->rgba[q + 3] / 255.0));
      worst = std::max(worst, std::abs(back - static_cast<int>(o->rgba[q + k])));
    }
  }
  EXPECT_EQ(t->rgba[3], 0);  // the top-left corner: background
  EXPECT_GT(translucent, 0);
  EXPECT_LE(worst, 2);
  int opaque_drawn = 0;
  for (size_t q = 0; q < d->rgba.size(); q += 4) opaque_drawn += d->rgba[q + 3] == 255 && t->rgba[q + 3] == 0;
  EXPECT_GT(opaque_drawn, 0);  // the outline over the empty background
}

// Issue 37 item 4, pictures that explain themselves: a constant field
// under a transparent TF renders black, so what is drawn is the
// annotation. At theta = phi = 0 the box's front face is an axis-aligned
// rectangle whose corners are where docs/spec.md §2 puts them; the colour
// bar shows the TF's end colours; --plain is the raw render.
TEST(Cli, RenderIsAnnotatedUnlessPlain) {
  engine::Volume v;
  v.nx = 9;
  v.ny = 7;
  v.nz = 5;
  v.data.assign(v.voxel_count(), 0.0f);
  const std::string vol = TempPath("annotate.nrrd"), tf = TempPath("annotate_tf.json");
  ASSERT_TRUE(engine::WriteNrrd(vol, v, false).ok());
  std::ofstream(tf) << R"({"table_size": 256, "points": [{"x": 0, "rgba": [1, 0, 0, 0]}, {"x": 1, "rgba": [0, 1, 0, 0]}]})";
  const std::string png = TempPath("annotated.png"), raw = TempPath("plain.png");
  const std::string args = " --theta 0 --phi 0 --distance 6 --tf " + tf + " --range 0:1 --engine cpu --quiet";
  auto r = Vopt("render " + vol + args + " --png " + png);
  ASSERT_EQ(r.code, 0) << r.err;
  r = Vopt("render " + vol + args + " --png " + raw + " --plain");
  ASSERT_EQ(r.code, 0) << r.err;
  auto im = engine::ReadPng(png), plain = engine::ReadPng(raw);
  ASSERT_TRUE(im.ok() && plain.ok());
  ASSERT_EQ(im->width, 256);
  ASSERT_EQ(im->height, 256);
  ASSERT_EQ(plain->width, 256);
  auto at = [](const engine::Image& i, int x, int y) { return &i.rgba[(static_cast<size_t>(y) * i.width + x) * 4]; };
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) ASSERT_EQ(at(*plain, x, y)[0] + at(*plain, x, y)[1] + at(*plain, x, y)[2], 0);
  // §2 at theta = phi = 0: eye = c + d R (0, 0, 1), fwd = -z, right = +x,
  // up = +y; a point (x, y, z) lands at column W/2 (1 + (x - cx) / (D a W/H))
  // and row H/2 (1 - (y - cy) / (D a)), D = eye_z - z, a = tan(fov / 2).
  const double cx = 4, cy = 3, cz = 2, radius = std::sqrt(cx * cx + cy * cy + cz * cz);
  const double depth = cz + 6 * radius - 4, a = std::tan(15.0 * M_PI / 180.0);
  auto bright = [](const uint8_t* p) { return p[0] >= 180 && p[1] >= 180 && p[2] >= 180; };
  for (const auto& [x, y] : {std::pair{0.0, 0.0}, std::pair{8.0, 0.0}, std::pair{0.0, 6.0}, std::pair{8.0, 6.0}}) {
    const double col = 128 * (1 + (x - cx) / (depth * a)), row = 128 * (1 - (y - cy) / (depth * a));
    const int i = static_cast<int>(std::floor(col)), j = static_cast<int>(std::floor(row));
    EXPECT_TRUE(bright(at(*im, i, j))) << "corner (" << x << ", " << y << ") at " << col << ", " << row;
    const int ox = x > cx ? 4 : -4, oy = y > cy ? -4 : 4;  // 4 px outside the corner
    EXPECT_EQ(at(*im, i + ox, j + oy)[0], 0) << "outside corner (" << x << ", " << y << ")";
  }
  EXPECT_EQ(at(*im, 128, 128)[0], 0) << "the face's inside";
  // The colour bar (bottom right): the TF's colours at the range's ends, red
  // left of green; the title over the top rows.
  int red_x = -1, green_x = -1;
  for (int y = 128; y < 256; ++y) {
    for (int x = 128; x < 256; ++x) {
      const uint8_t* p = at(*im, x, y);
      if (p[0] == 255 && p[1] == 0 && p[2] == 0 && red_x < 0) red_x = x;
      if (p[0] == 0 && p[1] == 255 && p[2] == 0) green_x = std::max(green_x, x);
    }
  }
  EXPECT_GE(red_x, 0) << "no TF low-end colour";
  EXPECT_GT(green_x, red_x + 40) << "no TF high-end colour right of the low end";
  int title = 0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 256; ++x) title += bright(at(*im, x, y));
  EXPECT_GT(title, 40) << "no title";
  for (const auto& f : {vol, tf, png, raw}) std::filesystem::remove(f);
}

TEST(Cli, PngSizeSizesThePictureAndIsChecked) {
  const std::string png = TempPath("png_size.png");
  auto r = Vopt("render " + Iron() + " --theta 0.3 --phi 0.2 --width 24 --height 24 --engine cpu --png-size 320x200 "
                "--png " + png);
  ASSERT_EQ(r.code, 0) << r.err;
  auto im = engine::ReadPng(png);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(im->width, 320);
  EXPECT_EQ(im->height, 200);
  r = Vopt("best " + Iron() + " --width 16 --height 16 --max-evals 8 --coarse 16 --plane-views 0 --engine cpu "
           "--png-size 200x120 --png " + png + " --plain");
  ASSERT_EQ(r.code, 0) << r.err;
  im = engine::ReadPng(png);
  ASSERT_TRUE(im.ok());
  EXPECT_EQ(im->width, 200);
  EXPECT_EQ(im->height, 120);
  std::filesystem::remove(png);
  for (const auto& [flags, message] :
       {std::pair<std::string, std::string>{"--png-size 320by200", "option --png-size '320by200' invalid: expected WxH"},
        {"--png-size 0x200", "option --png-size '0x200' invalid: each side must be in [1, 16384]"},
        {"--png-size 320x20000", "option --png-size '320x20000' invalid"}}) {
    const auto bad = Vopt("render " + Iron() + " --theta 0 --phi 0 --engine cpu --png " + png + " " + flags);
    EXPECT_EQ(bad.code, 1) << flags;
    EXPECT_NE(bad.err.find(message), std::string::npos) << flags << ": " << bad.err;
    EXPECT_FALSE(std::filesystem::exists(png)) << flags;
  }
  const auto alone = Vopt("best " + Iron() + " --width 16 --height 16 --engine cpu --png-size 320x200");
  EXPECT_EQ(alone.code, 1);
  EXPECT_NE(alone.err.find("option --png-size applies with --png OUT"), std::string::npos) << alone.err;
}

TEST(Cli, ErrorsAreOneLineAndNonZero) {
  for (const std::string& args :
       {std::string("eval /no/such/file.nrrd --theta 0 --phi 0"), "eval " + Iron() + " --theta 0",
        "eval " + Iron() + " --theta 0 --phi 0 --bins 1", "eval " + Iron() + " --theta x --phi 0",
        "map " + Iron() + " --grid 36by36", "eval " + Iron() + " --theta 0 --phi 0 --estimator magic",
        "eval " + Iron() + " --theta 0 --phi 0 --binning cubic", "eval " + Iron() + " --theta 0 --phi 0 --sample-offset x",
        "eval " + Iron() + " --theta 0 --phi 0 --estimator miller-madow --binning linear",
        "eval " + Iron() + " --theta 0 --phi 0 --frobnicate 2", std::string("frob"),
        "best " + Iron() + " --max-evals 0", "eval " + Iron() + " --theta 0 --phi 0 --tf /no/tf.json",
        "best " + Iron() + " --no-warm-start", "eval " + Iron() + " " + Iron() + " --theta 0 --phi 0"}) {
    // Plain: nothing on stdout, one line on stderr.
    const auto plain = Vopt(args);
    EXPECT_NE(plain.code, 0) << args;
    EXPECT_TRUE(plain.out.empty()) << args << ": stdout " << plain.out;
    ASSERT_FALSE(plain.err.empty()) << args;
    EXPECT_EQ(plain.err.find('\n'), plain.err.size() - 1) << args << ": " << plain.err;  // one line
    EXPECT_EQ(plain.err.rfind("vopt: ", 0), 0u) << plain.err;
    // --json: the same line on stderr, and one error object on stdout.
    const auto r = Vopt(args + " --json");
    EXPECT_NE(r.code, 0) << args;
    EXPECT_EQ(r.err, plain.err) << args;
    ASSERT_EQ(r.out.find('\n'), r.out.size() - 1) << args << ": stdout " << r.out;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_TRUE(j.contains("error")) << r.out;
    EXPECT_EQ(j["error"]["message"].get<std::string>(), plain.err.substr(6, plain.err.size() - 7)) << r.out;
    const std::string code = j["error"]["code"];
    EXPECT_TRUE(code == "INVALID_ARGUMENT" || code == "NOT_FOUND") << args << ": " << code;
  }
}

// vopt push --brick (a rank of vopt-server --mpi): its options are checked
// before any connection is made.
TEST(Cli, BrickPushOptionsAreChecked) {
  const std::string base = "push " + Iron() + " --scene s --server 127.0.0.1:1 ";
  for (const auto& [args, want] : std::vector<std::pair<std::string, std::string>>{
           {"--brick 0,0,0 --timestep 1", "options --brick and --global-dims go together"},
           {"--brick 0,0 --global-dims 4x4x4 --timestep 1", "option --brick value '0,0' invalid: expected X0,Y0,Z0"},
           {"--brick 0,0,0 --global-dims 4x4 --timestep 1", "option --global-dims value '4x4' invalid"},
           {"--brick 0,0,0 --global-dims 4x4x4", "option --brick needs --timestep N"}}) {
    const auto r = Vopt(base + args);
    EXPECT_NE(r.code, 0) << args;
    EXPECT_NE(r.err.find(want), std::string::npos) << args << ": " << r.err;
  }
}

TEST(Cli, UnknownOptionNamesItAndTheCommandsUsage) {
  const auto r = Vopt("best " + Iron() + " --frobnicate 2");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("usage: vopt best"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("vopt best --help"), std::string::npos) << r.err;
}

TEST(Cli, EveryCommandHasHelpWithDefaults) {
  for (const char* cmd : {"eval", "best", "map", "render", "report"}) {
    const auto r = Vopt(std::string(cmd) + " --help");
    EXPECT_EQ(r.code, 0) << cmd << ": " << r.err;
    EXPECT_NE(r.out.find("--json"), std::string::npos) << cmd;
    EXPECT_NE(r.out.find("--width INT=256"), std::string::npos) << cmd << ": " << r.out;
    EXPECT_NE(r.out.find("--estimator"), std::string::npos) << cmd;
  }
  const auto eval = Vopt("eval --help");
  for (const char* f : {"--estimator TEXT:{auto,miller-madow,plugin}=auto", "--binning TEXT:{nearest,linear}=linear",
                        "--sample-offset TEXT:{centre,r2}=r2"}) {
    EXPECT_NE(eval.out.find(f), std::string::npos) << f << ": " << eval.out;
  }
  const auto best = Vopt("best --help");
  EXPECT_NE(best.out.find("--max-evals INT=170"), std::string::npos) << best.out;
  EXPECT_NE(best.out.find("--coarse INT=128"), std::string::npos) << best.out;
  EXPECT_NE(best.out.find("--plane-views INT=96"), std::string::npos) << best.out;
  const auto top = Vopt("--help");
  EXPECT_EQ(top.code, 0);
  for (const char* cmd : {"eval", "best", "map", "render", "report"}) EXPECT_NE(top.out.find(cmd), std::string::npos);
}

// docs/spec.md §3-§5's --binning, --sample-offset and --estimator auto:
// unknown values name the choices, Miller-Madow with linear binning is the
// engine's refusal, and AUTO is the estimator of the binning.
TEST(Cli, BinningSampleOffsetAndTheAutoEstimator) {
  const std::string pose = " --theta 0.4 --phi 0.3 --width 24 --height 24 --engine cpu";
  for (const auto& [flag, choices] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"--binning cubic", {"nearest", "linear"}},
           {"--sample-offset random", {"centre", "r2"}},
           {"--estimator median", {"auto", "miller-madow", "plugin"}}}) {
    const auto r = Vopt("eval " + Iron() + pose + " " + flag);
    EXPECT_NE(r.code, 0) << flag;
    for (const auto& c : choices) EXPECT_NE(r.err.find(c), std::string::npos) << flag << ": " << r.err;
  }
  const auto mm = Vopt("eval " + Iron() + pose + " --estimator miller-madow --binning linear");
  EXPECT_NE(mm.code, 0);
  EXPECT_NE(mm.err.find("miller-madow"), std::string::npos) << mm.err;
  EXPECT_NE(mm.err.find("linear"), std::string::npos) << mm.err;
  auto eval = [&](const std::string& flags) {
    const auto r = Vopt("eval " + Iron() + pose + " " + flags + " --json");
    EXPECT_EQ(r.code, 0) << flags << ": " << r.err;
    return r.code == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
  };
  const auto nearest = eval("--binning nearest --sample-offset centre"), linear = eval("--binning linear --sample-offset r2");
  const auto auto_linear = eval("--estimator auto --binning linear --sample-offset r2");
  const auto defaults = eval("");  // linear and r2 (docs/spec.md §3-4)
  ASSERT_TRUE(nearest.contains("mi_bits") && linear.contains("mi_bits") && auto_linear.contains("mi_bits"));
  EXPECT_LT(nearest["mi_bits"].get<double>(), nearest["mi_plugin_bits"].get<double>());  // AUTO: Miller-Madow
  EXPECT_EQ(linear["mi_bits"].get<double>(), linear["mi_plugin_bits"].get<double>());    // AUTO: plug-in
  EXPECT_EQ(auto_linear["mi_bits"], linear["mi_bits"]);
  EXPECT_EQ(defaults["mi_bits"], linear["mi_bits"]);
  EXPECT_NE(linear["mi_plugin_bits"], nearest["mi_plugin_bits"]);  // the options reached the engine
}

// docs/spec.md §6 "How sure an answer is" in `best --json`: noise_bits
// (>= 0) and margin_bits, a number where the search evaluated a view a
// basin separation (15 degrees without a scan) away, null where it did not;
// the text output prints both.
TEST(Cli, BestSaysHowSureTheAnswerIs) {
  auto r = Vopt("best " + Iron() + " --width 24 --height 24 --max-evals 30 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.contains("noise_bits") && j["noise_bits"].is_number()) << r.out;
  EXPECT_GE(j["noise_bits"].get<double>(), 0.0);
  // The scan covers the sphere, and the answer is the best view evaluated:
  // its lead over the best view of another basin is a number, >= 0.
  ASSERT_TRUE(j.contains("margin_bits") && j["margin_bits"].is_number()) << r.out;
  EXPECT_GE(j["margin_bits"].get<double>(), 0.0);
  // No scan, one seed and four evaluations: every view within ~10 degrees
  // of the seed (the automatic first step), none a basin away.
  r = Vopt("best " + Iron() + " --width 24 --height 24 --coarse 0 --plane-views 0 --from 0.4,0.3 --max-evals 4" +
           " --polish 0 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["noise_bits"].get<double>(), 0.0);
  ASSERT_TRUE(j.contains("margin_bits")) << r.out;
  EXPECT_TRUE(j["margin_bits"].is_null()) << r.out;
  r = Vopt("best " + Iron() + " --width 24 --height 24 --max-evals 30 --engine cpu");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\nnoise "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" bits, margin "), std::string::npos) << r.out;
}

// eval, best and map name the metric choices of their answer (docs/interface.md
// "JSON fields"): "metric": {binning, sample_offset, estimator in effect}.
TEST(Cli, EvalBestAndMapNameTheirMetric) {
  const std::string size = " --width 16 --height 16 --engine cpu --json";
  const std::vector<std::string> commands = {"eval " + Iron() + " --theta 0.4 --phi 0.3",
                                             "best " + Iron() + " --coarse 16 --plane-views 0 --max-evals 6",
                                             "map " + Iron() + " --grid 4x3"};
  const engine::MetricOptions defaults;
  const nlohmann::json default_metric = {{"name", "data_colour_mi"},
                                         {"binning", engine::ToString(defaults.binning)},
                                         {"sample_offset", engine::ToString(defaults.sample_offset)},
                                         {"estimator", engine::ToString(engine::EffectiveEstimator(defaults))}};
  const nlohmann::json nearest = {
      {"name", "data_colour_mi"}, {"binning", "nearest"}, {"sample_offset", "centre"}, {"estimator", "miller-madow"}};
  const nlohmann::json linear = {
      {"name", "data_colour_mi"}, {"binning", "linear"}, {"sample_offset", "r2"}, {"estimator", "plugin"}};
  for (const auto& [flags, want] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"", default_metric},
           {" --binning nearest --sample-offset centre", nearest},
           {" --binning linear --sample-offset r2", linear},
           {" --binning linear --sample-offset r2 --estimator auto", linear},
           {" --binning nearest --sample-offset centre --estimator plugin",
            {{"name", "data_colour_mi"}, {"binning", "nearest"}, {"sample_offset", "centre"}, {"estimator", "plugin"}}}}) {
    for (const auto& c : commands) {
      const auto r = Vopt(c + size + flags);
      ASSERT_EQ(r.code, 0) << c << flags << ": " << r.err;
      const auto j = nlohmann::json::parse(r.out);
      ASSERT_TRUE(j.contains("metric")) << c << flags << ": " << r.out;
      EXPECT_EQ(j["metric"], want) << c << flags;
    }
  }
  // A search's other metric (docs/spec.md §5 "Other metrics") is named too,
  // and the text names it beside its score.
  const auto r = Vopt(commands[1] + size + " --metric depth_entropy");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["metric"]["name"], "depth_entropy");
  const auto text = Vopt(commands[1] + " --width 16 --height 16 --engine cpu --metric depth_entropy");
  ASSERT_EQ(text.code, 0) << text.err;
  char score[64];
  std::snprintf(score, sizeof score, "depth_entropy %.6f bits [16x16]", j["mi_bits"].get<double>());
  EXPECT_NE(text.out.find(score), std::string::npos) << score << " in " << text.out;
  // A file's map measures --metric too (its scores in [0, 1] under dds).
  const auto map = nlohmann::json::parse(Vopt(commands[2] + size + " --metric dds").out);
  EXPECT_EQ(map["metric"]["name"], "dds");
  for (const auto& v : map["views"]) {
    EXPECT_GE(v["mi_bits"].get<double>(), 0.0);
    EXPECT_LE(v["mi_bits"].get<double>(), 1.0);
  }
  const auto bad = Vopt(commands[1] + size + " --metric depth");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("--metric"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("depth_entropy"), std::string::npos) << bad.err;
}

// The report names the estimator in effect (never "auto"), the binning and
// the sample offset.
TEST(Cli, ReportNamesTheEstimatorInEffectAndTheBinning) {
  const auto dir = std::filesystem::temp_directory_path() / ("vopt_cli_report_" + std::to_string(::getpid()));
  const auto r = Vopt("report " + Iron() + " --out " + dir.string() +
                      " --grid 6x4 --width 16 --height 16 --coarse 8 --plane-views 0 --max-evals 6 --engine cpu"
                      " --binning linear --sample-offset r2 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream f(dir / "index.md");
  const std::string page((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find("estimator plugin, binning linear, sample offset r2"), std::string::npos) << page;
  std::filesystem::remove_all(dir);
}

TEST(Cli, VersionNamesTheProjectVersion) {
  const auto r = Vopt("--version");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind(std::string("vopt ") + VOPT_VERSION, 0), 0u) << r.out;
}

TEST(Cli, CoarseScanIsNeverCutByTheBudget) {
  const auto r = Vopt("best " + Iron() +
                      " --width 24 --height 24 --coarse 200 --plane-views 0 --max-evals 20 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["scan_evaluations"].get<int>(), 200);
  EXPECT_GT(j["evaluations"].get<int>(), 200);  // Nelder-Mead ran after the scan
  EXPECT_LE(j["evaluations"].get<int>(), 200 + 20);
}

TEST(Cli, PresetThenExplicitFlags) {
  const auto r = Vopt("best " + Iron() + " --preset fast --width 20 --height 20 --max-evals 5 --engine cpu --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto fast = engine::FindPreset("fast").value();
  const int scan = fast.search.coarse_views + 3 * fast.search.plane_views - 6;  // F(64) and 48 per coordinate circle
  EXPECT_EQ(j["scan_evaluations"].get<int>(), scan);
  EXPECT_LE(j["evaluations"].get<int>(), scan + 5);
}

double EvalMi(const std::string& file_and_flags) {
  const auto r = Vopt("eval " + file_and_flags + " --theta 0.4 --phi 0.3 --width 40 --height 40 --engine cpu --json");
  EXPECT_EQ(r.code, 0) << file_and_flags << ": " << r.err;
  if (r.code != 0) return -1;
  return nlohmann::json::parse(r.out)["mi_bits"].get<double>();
}

TEST(Cli, EveryFormatGivesTheMiOfTheSameVolumeInNrrd) {
  const std::string dir = VOPT_TEST_FILES_DIR;
  const double ref = EvalMi(dir + "/ref.nrrd");
  ASSERT_GT(ref, 0.0);
  // .vti and .mha/.mhd written by VTK (make_files.py), detached NRRD headers
  // written beside raw data.
  for (const char* f : {"ascii.vti", "binary.vti", "appended_raw.vti", "zlib_appended.vti", "zlib_base64.vti",
                        "big_endian.vti", "raw.mha", "zlib.mha", "raw.mhd", "zlib.mhd", "single.nhdr", "list.nhdr",
                        "printf.nhdr", "bzip2.nrrd"}) {
    EXPECT_EQ(EvalMi(dir + "/" + f), ref) << f;
  }
}

TEST(Cli, ArrayPicksAPointDataArrayByName) {
  const std::string file = std::string(VOPT_TEST_FILES_DIR) + "/arrays.vtk";
  const auto names = Vopt("eval " + file + " --array no_such_array --theta 0 --phi 0");
  ASSERT_NE(names.code, 0);
  EXPECT_NE(names.err.find("no_such_array"), std::string::npos) << names.err;
}

// A ParaView ColorMaps.json as ParaView ships it: several presets, trailing
// commas. --tf-name picks one; the file's first preset is another.
TEST(Cli, ParaViewColorMapsFileAndPresetByName) {
  const auto dir = std::filesystem::temp_directory_path() / ("vopt_cli_tf_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string cool =
      R"({"Name": "Cool to Warm", "ColorSpace": "Diverging", "RGBPoints": [0, 0.23137254902, 0.298039215686, )"
      R"(0.752941176471, 0.5, 0.865, 0.865, 0.865, 1, 0.705882352941, 0.0156862745098, 0.149019607843],})";
  const std::string rainbow = R"({"Name": "Blue to Red Rainbow", "ColorSpace": "HSV", "RGBPoints": [0,0,0,1, 1,1,0,0],})";
  const std::string many = (dir / "ColorMaps.json").string(), one = (dir / "cool.json").string();
  std::ofstream(many) << "[\n " << rainbow << ",\n " << cool << ",\n]\n";
  std::ofstream(one) << "[\n " << cool << ",\n]\n";
  const double picked = EvalMi(Iron() + " --tf " + many + " --tf-name \"Cool to Warm\"");
  const double picked_nocase = EvalMi(Iron() + " --tf " + many + " --tf-name \"cool to warm\"");
  const double alone = EvalMi(Iron() + " --tf " + one);
  const double first = EvalMi(Iron() + " --tf " + many);
  EXPECT_EQ(picked, alone);
  EXPECT_EQ(picked_nocase, alone);
  EXPECT_NE(first, alone);  // without a name: the file's first preset
  const auto unknown = Vopt("eval " + Iron() + " --theta 0 --phi 0 --tf " + many + " --tf-name \"cool warm\"");
  EXPECT_NE(unknown.code, 0);
  EXPECT_NE(unknown.err.find("Cool to Warm"), std::string::npos) << unknown.err;  // a close match
  std::filesystem::remove_all(dir);
}

TEST(Cli, FullyTransparentTransferFunctionIsWarnedAbout) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string tf = (dir / ("vopt_clear_" + std::to_string(::getpid()) + ".json")).string();
  std::ofstream(tf) << R"({"table_size": 256, "density": 1.0, "points": [{"x": 0.0, "rgba": [1,0,0,0]}, )"
                    << R"({"x": 1.0, "rgba": [0,1,0,0]}]})";
  const auto r = Vopt("eval " + Iron() + " --theta 0 --phi 0 --width 16 --height 16 --tf " + tf + " --json");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("fully transparent"), std::string::npos) << r.err;
  const auto quiet = Vopt("eval " + Iron() + " --theta 0 --phi 0 --width 16 --height 16 --quiet --tf " + tf);
  EXPECT_TRUE(quiet.err.empty()) << quiet.err;
  std::filesystem::remove(tf);
}

TEST(Cli, RawVolumesNeedTheirHeader) {
  const auto r = Vopt("eval " + Iron() + " --theta 0 --phi 0 --dtype u8");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("--dims"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace vopt
