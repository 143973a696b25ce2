// The CLI's search flags made from engine::OptimiserOptionTable(): every
// row has its flag (or a composite one), the flags check the row's domain,
// and docs/interface.md's table is what `vopt options` prints.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_run.h"
#include "test_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt {
namespace {

std::string Iron() { return vopt::testing::DataPath("ironprot.nrrd"); }

TEST(CliOptions, InterfaceDocHoldsTheGeneratedTables) {
  std::ifstream f(std::string(VOPT_SOURCE_DIR) + "/docs/interface.md");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string doc = ss.str();
  for (const auto& [group, command] : {std::pair{"optimiser", "options"}, std::pair{"steering", "options --steering"}}) {
    const auto r = Vopt(command);
    ASSERT_EQ(r.code, 0) << r.err;
    const size_t begin = doc.find(std::string("<!-- options:") + group + " begin");
    const size_t end = doc.find(std::string("<!-- options:") + group + " end -->");
    ASSERT_NE(begin, std::string::npos) << group;
    ASSERT_NE(end, std::string::npos) << group;
    const size_t first = doc.find('\n', begin) + 1;
    EXPECT_EQ(doc.substr(first, end - first), r.out)
        << "docs/interface.md's " << group << " table is stale: paste `vopt " << command << "` between its markers";
  }
}

TEST(CliOptions, EveryRowHasAFlagInHelpAndJson) {
  const auto help = Vopt("best --help");
  ASSERT_EQ(help.code, 0) << help.err;
  const auto json = Vopt("options --json");
  ASSERT_EQ(json.code, 0) << json.err;
  const auto rows = nlohmann::json::parse(json.out)["optimiser"];
  ASSERT_EQ(rows.size(), engine::OptimiserOptionTable().size());
  for (const auto& row : rows) {
    const std::string flag = row["flag"].get<std::string>();
    ASSERT_FALSE(flag.empty()) << row["name"];
    const std::string name = flag.substr(0, flag.find(' '));
    EXPECT_NE(help.out.find(name), std::string::npos) << name << " missing from vopt best --help";
  }
}

TEST(CliOptions, FlagsAreCheckedAgainstTheirRow) {
  const std::string base = "best " + Iron() + " --width 16 --height 16 --engine cpu ";
  struct Case {
    const char* flags;
    const char* message;
  };
  for (const Case& c : {Case{"--coarse -1", "option --coarse -1 invalid: must be in [0, 1000000] (0: no scan)"},
                        Case{"--plane-views 6", "option --plane-views 6 invalid: must be a multiple of 4"},
                        Case{"--starts two", "option --starts 'two' invalid: expected an integer in [0, 1000]"},
                        Case{"--tol nan", "option --tol nan invalid: must be in (0, 180] degrees"},
                        Case{"--prune-margin -0.5", "option --prune-margin -0.5 invalid: must be in [0, 1000]"},
                        Case{"--scan-res 20000x8", "option --scan-res scan_width 20000 invalid"}}) {
    const auto r = Vopt(base + c.flags);
    EXPECT_NE(r.code, 0) << c.flags;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.flags << ": " << r.err;
  }
  // A flag the table added: it reaches the search (basins 120 degrees apart (at most 3) on
  // a 16-view scan leave fewer starts than asked for).
  const auto wide = Vopt(base + "--coarse 16 --plane-views 0 --starts 6 --basin-sep 120 --json");
  ASSERT_EQ(wide.code, 0) << wide.err;
  const auto near = Vopt(base + "--coarse 16 --plane-views 0 --starts 6 --json");
  ASSERT_EQ(near.code, 0) << near.err;
  EXPECT_LT(nlohmann::json::parse(wide.out)["starts"].get<int>(), nlohmann::json::parse(near.out)["starts"].get<int>());
}

// Best-N (--top, --min-separation, two rows of the table): the JSON's
// top_views, best first, far enough apart, with camera terms; the text's list.
TEST(CliOptions, TopGivesDistinctViews) {
  const std::string base = "best " + Iron() + " --width 32 --height 32 --engine cpu --coarse 32 --plane-views 0 "
                           "--starts 5 --top 4 --min-separation 30 ";
  const auto j = Vopt(base + "--json");
  ASSERT_EQ(j.code, 0) << j.err;
  const auto top = nlohmann::json::parse(j.out)["top_views"];
  ASSERT_GE(top.size(), 2u) << j.out.substr(0, 400);
  ASSERT_LE(top.size(), 4u);
  EXPECT_EQ(top[0]["mi_bits"], nlohmann::json::parse(j.out)["mi_bits"]);
  for (size_t i = 0; i < top.size(); ++i) {
    ASSERT_TRUE(top[i].contains("eye")) << i;
    const engine::Pose a{top[i]["theta"].get<double>(), top[i]["phi"].get<double>()};
    for (size_t k = 0; k < i; ++k) {
      const engine::Pose b{top[k]["theta"].get<double>(), top[k]["phi"].get<double>()};
      EXPECT_GE(engine::GreatCircleAngle(a, b) * 180.0 / 3.14159265358979323846, 30.0) << i << " " << k;
    }
  }
  const auto t = Vopt(base);
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("top " + std::to_string(top.size()) + " distinct views at least 30 deg apart:"),
            std::string::npos)
      << t.out;
  // --png with the views: their contact sheet (tiles of 32 x 32 renders in
  // cells of 64, a title band, a caption under each, the colour bar's
  // 46 px band under the grid; --plain: no band).
  const std::string sheet = ::testing::TempDir() + "/top_sheet.png";
  const auto p = Vopt(base + "--png " + sheet);
  ASSERT_EQ(p.code, 0) << p.err;
  auto img = engine::ReadPng(sheet);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  const int n = static_cast<int>(top.size());
  const int cols = static_cast<int>(std::ceil(std::sqrt(n))), rows = (n + cols - 1) / cols;
  EXPECT_EQ(img->width, 10 + cols * 74);
  EXPECT_EQ(img->height, 38 + rows * 64 + 46);
  for (int i = 0; i < n; ++i) {
    const int x = 10 + (i % cols) * 74 + 16, y = 38 + (i / cols) * 64;
    const uint8_t* centre = &img->rgba[(static_cast<size_t>(y + 16) * img->width + x + 16) * 4];
    EXPECT_FALSE(centre[0] == 255 && centre[1] == 255 && centre[2] == 255) << "tile " << i << " is blank";
  }
  const auto plain = Vopt(base + "--png " + sheet + " --plain");
  ASSERT_EQ(plain.code, 0) << plain.err;
  img = engine::ReadPng(sheet);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->height, 38 + rows * 64);
  std::filesystem::remove(sheet);
  const auto bad = Vopt("best " + Iron() + " --width 16 --height 16 --engine cpu --top 0");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("option --top 0 invalid: must be in [1, 100]"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace vopt
