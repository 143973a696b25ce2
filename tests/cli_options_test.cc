// The CLI's search flags made from engine::OptimiserOptionTable(): every
// row has its flag (or a composite one), the flags check the row's domain,
// and docs/interface.md's table is what `vopt options` prints.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_run.h"
#include "test_util.h"
#include "vopt/engine/optimiser_table.h"

namespace vopt {
namespace {

std::string Iron() { return vopt::testing::DataPath("ironprot.nrrd"); }

TEST(CliOptions, InterfaceDocHoldsTheGeneratedTable) {
  const auto r = Vopt("options");
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream f(std::string(VOPT_SOURCE_DIR) + "/docs/interface.md");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string doc = ss.str();
  const size_t begin = doc.find("<!-- options:optimiser begin");
  const size_t end = doc.find("<!-- options:optimiser end -->");
  ASSERT_NE(begin, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  const size_t first = doc.find('\n', begin) + 1;
  EXPECT_EQ(doc.substr(first, end - first), r.out)
      << "docs/interface.md's optimiser table is stale: paste `vopt options` between its markers";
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

}  // namespace
}  // namespace vopt
