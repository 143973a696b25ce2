// Golden cases on the real volumes: expected numbers come from
// tests/golden/reference.py, an independent double-precision implementation
// of docs/spec.md (numpy, no shared code), committed as tests/golden/expected.json.
// The engine is float, so a handful of samples may land in a neighbouring bin
// or flip visibility at a threshold: tolerances below are set by that.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

namespace vopt {
namespace {

using namespace engine;

TEST(Golden, RealVolumesMatchTheIndependentReference) {
  std::ifstream in(VOPT_GOLDEN_JSON);
  ASSERT_TRUE(in) << "cannot open " << VOPT_GOLDEN_JSON;
  const auto golden = nlohmann::json::parse(in);
  auto tf_spec = ReadTransferFunction(vopt::testing::DataPath(golden["tf"].get<std::string>()));
  ASSERT_TRUE(tf_spec.ok()) << tf_spec.status().ToString();
  ViewConfig c;
  c.camera.width = golden["width"];
  c.camera.height = golden["height"];
  c.tf = BuildTransferFunction(*tf_spec).value();
  auto engine = CreateEngine(EngineKind::kCpu).value();
  std::map<std::string, std::shared_ptr<const ResidentVolume>> volumes;
  int checked = 0;
  for (const auto& g : golden["cases"]) {
    const std::string name = g["volume"];
    if (!volumes.count(name)) {
      auto vol = ReadVolume(vopt::testing::DataPath(name));
      ASSERT_TRUE(vol.ok()) << vol.status().ToString();
      volumes[name] = engine->Upload(*vol, NanPolicy::kReject).value();
    }
    const Pose p{g["theta"], g["phi"]};
    const auto r = engine->EvaluateViews(*volumes[name], c, std::span(&p, 1)).value()[0];
    const double n_want = g["samples"];
    SCOPED_TRACE(name + " theta " + std::to_string(p.theta) + " phi " + std::to_string(p.phi));
    EXPECT_NEAR(static_cast<double>(r.mi.samples), n_want, 0.002 * n_want);
    EXPECT_NEAR(r.mi.mi_plugin_bits, g["mi_plugin_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.mi_bits, g["mi_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.h_x_bits, g["h_x_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.h_y_bits, g["h_y_bits"].get<double>(), 0.005);
    EXPECT_NEAR(r.mi.h_xy_bits, g["h_xy_bits"].get<double>(), 0.005);
    std::printf("%-14s theta %6.3f phi %6.3f: mi %.6f vs %.6f, N %llu vs %.0f\n", name.c_str(), p.theta, p.phi,
                r.mi.mi_bits, g["mi_bits"].get<double>(), static_cast<unsigned long long>(r.mi.samples), n_want);
    ++checked;
  }
  EXPECT_EQ(checked, 12);
}

}  // namespace
}  // namespace vopt
