// The other metrics through the service (docs/spec.md §5 "Other metrics"):
// `metric` as a scene's option and per query, the score every reply
// carries, the view cache keyed by the metric, bad names refused naming
// the option, and the C API's name=value text.
#include <gtest/gtest.h>

#include <vector>

#include "service_fixtures.h"
#include "test_util.h"
#include "vopt/client/c_api.h"
#include "vopt/client/client.h"
#include "vopt/engine/io.h"
#include "vopt/server/server.h"

namespace {

using vopt::engine::ViewMetric;

struct Served {
  std::unique_ptr<vopt::server::Server> server = vopt::testing::StartServer();
  std::unique_ptr<vopt::client::Client> c = vopt::testing::Connect(*server);
  Served() {
    auto vol = vopt::engine::ReadVolume(vopt::testing::DataPath("neghip.nrrd"));
    EXPECT_TRUE(vol.ok()) << vol.status().ToString();
    vopt::client::SceneSettings s = vopt::testing::SmallScene();
    s.auto_search = vopt::model::AutoSearch::kNever;
    s.optimiser.coarse_views = 16;
    s.optimiser.plane_views = 0;
    s.optimiser.starts = 2;
    s.optimiser.max_evals = 30;
    s.optimiser.metric = ViewMetric::kDepthEntropy;
    EXPECT_TRUE(c->CreateScene("m", s).ok());
    vopt::testing::Push(*c, "m", 1, *vol);
  }
};

TEST(MetricServiceTest, TheScenesMetricScoresEveryEvaluation) {
  Served f;
  auto info = f.c->GetScene("m");
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->settings.optimiser.metric, ViewMetric::kDepthEntropy);
  const std::vector<vopt::engine::Pose> poses = {{0.3, 0.2}, {-1.0, 0.6}};
  auto v = f.c->EvaluateViews("m", poses);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  for (const auto& r : *v) {
    EXPECT_EQ(r.mi.mi_bits, r.mi.depth_entropy_bits);
    EXPECT_GT(r.mi.depth_entropy_bits, 0.0);
    EXPECT_GT(r.mi.mi_plugin_bits, 0.0);  // the data-colour MI, still reported
    EXPECT_GE(r.mi.dds, 0.0);
    EXPECT_LE(r.mi.dds, 1.0);
  }
  auto b = f.c->BestView("m", vopt::client::BestViewRequest{.warm_start = false});
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->effective_options.metric, ViewMetric::kDepthEntropy);
  EXPECT_EQ(b->best.mi.mi_bits, b->best.mi.depth_entropy_bits);
}

// A query's metric scores that query only; the same poses evaluated before
// under another metric are not answered from the view cache.
TEST(MetricServiceTest, APerQueryMetricScoresThatQueryOnly) {
  Served f;
  vopt::client::BestViewRequest vmi{.warm_start = false};
  vmi.options.metric = ViewMetric::kVmi;
  vmi.options.objective = vopt::engine::Objective::kMinimize;
  auto a = f.c->BestView("m", vmi);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->effective_options.metric, ViewMetric::kVmi);
  EXPECT_EQ(a->best.mi.mi_bits, a->best.mi.vmi_bits);
  for (const auto& v : a->views) EXPECT_GE(v.mi.mi_bits, a->best.mi.mi_bits);  // minimised
  auto d = f.c->BestView("m", vopt::client::BestViewRequest{.warm_start = false});
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->effective_options.metric, ViewMetric::kDepthEntropy);
  ASSERT_FALSE(d->views.empty());
  for (const auto& v : d->views) EXPECT_EQ(v.mi.mi_bits, v.mi.depth_entropy_bits);
}

TEST(MetricServiceTest, BadMetricsAreRefusedNamingTheOption) {
  Served f;
  vopt_client* c = vopt_connect(f.server->address().c_str(), nullptr);
  ASSERT_NE(c, nullptr) << vopt_last_error(nullptr);
  std::vector<vopt_view> views(2);
  int count = 0;
  EXPECT_NE(vopt_best_view_top(c, "m", "metric=entropy", views.data(), 2, &count), 0);
  const std::string msg = vopt_last_error(c);
  EXPECT_NE(msg.find("metric"), std::string::npos) << msg;
  EXPECT_NE(msg.find("viewpoint_entropy"), std::string::npos) << msg;  // the names it takes
  // The scene still answers, and the C API takes a good name.
  ASSERT_EQ(vopt_best_view_top(c, "m", "metric=dds, top=1", views.data(), 2, &count), 0) << vopt_last_error(c);
  EXPECT_EQ(count, 1);
  EXPECT_GE(views[0].mi_bits, 0.0);
  EXPECT_LE(views[0].mi_bits, 1.0);
  vopt_close(c);
}

}  // namespace
