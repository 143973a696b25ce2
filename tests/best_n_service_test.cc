// Best-N through the service (docs/spec.md §6 "Best-N views"): top and
// min_separation_deg as per-query options, top_views with camera terms on
// the C++ client and the C API, bad values refused naming the option.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "service_fixtures.h"
#include "test_util.h"
#include "vopt/client/c_api.h"
#include "vopt/client/client.h"
#include "vopt/engine/io.h"
#include "vopt/server/server.h"

namespace {

using vopt::engine::StatusCode;
constexpr double kDeg = 180.0 / 3.14159265358979323846;

struct Served {
  std::unique_ptr<vopt::server::Server> server = vopt::testing::StartServer();
  std::unique_ptr<vopt::client::Client> c = vopt::testing::Connect(*server);
  Served() {
    auto vol = vopt::engine::ReadVolume(vopt::testing::DataPath("neghip.nrrd"));
    EXPECT_TRUE(vol.ok()) << vol.status().ToString();
    vopt::client::SceneSettings s = vopt::testing::SmallScene();
    s.auto_search = vopt::model::AutoSearch::kNever;
    s.optimiser.coarse_views = 32;  // several basins, each a run of its own
    s.optimiser.starts = 4;
    s.optimiser.max_evals = 80;
    s.optimiser.evals_per_start = 20;
    EXPECT_TRUE(c->CreateScene("n", s).ok());
    vopt::testing::Push(*c, "n", 1, *vol);
  }
};

TEST(BestNServiceTest, TopViewsAreDistinctBestFirstWithCameras) {
  Served f;
  vopt::client::BestViewRequest req;
  req.warm_start = false;
  req.include_views = false;
  req.options.top = 4;
  req.options.min_separation_deg = 25;
  auto b = f.c->BestView("n", req);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->effective_options.top, 4);
  EXPECT_EQ(b->effective_options.min_separation_deg, 25);
  ASSERT_GE(b->top_views.size(), 2u);
  ASSERT_LE(b->top_views.size(), 4u);
  EXPECT_EQ(b->top_views[0].mi.mi_bits, b->best.mi.mi_bits);
  for (size_t i = 0; i < b->top_views.size(); ++i) {
    const auto& v = b->top_views[i];
    ASSERT_TRUE(v.camera.has_value()) << i;
    EXPECT_GT(v.camera->view_angle_deg, 0.0);
    if (i > 0) EXPECT_LE(v.mi.mi_bits, b->top_views[i - 1].mi.mi_bits);
    for (size_t j = 0; j < i; ++j) {
      EXPECT_GE(vopt::engine::GreatCircleAngle(v.pose, b->top_views[j].pose) * kDeg, 25.0) << i << " " << j;
    }
  }
  // The scene's default (top 1): the answer alone.
  auto one = f.c->BestView("n", vopt::client::BestViewRequest{.warm_start = false, .include_views = false});
  ASSERT_TRUE(one.ok()) << one.status().ToString();
  EXPECT_EQ(one->top_views.size(), 1u);

  // The C API: the same search, the same views.
  vopt_client* c = vopt_connect(f.server->address().c_str(), nullptr);
  ASSERT_NE(c, nullptr) << vopt_last_error(nullptr);
  std::vector<vopt_view> views(8);
  int count = -1;
  ASSERT_EQ(vopt_best_view_top(c, "n", "top=4, min_separation_deg=25", views.data(), 8, &count), 0)
      << vopt_last_error(c);
  ASSERT_EQ(count, static_cast<int>(b->top_views.size()));
  for (int i = 0; i < count; ++i) {
    EXPECT_NEAR(views[i].mi_bits, b->top_views[i].mi.mi_bits, 1e-12) << i;
    EXPECT_EQ(views[i].camera.view_angle_deg, b->top_views[i].camera->view_angle_deg) << i;
  }
  // A capacity under the count: as many written, the count all of them.
  ASSERT_EQ(vopt_best_view_top(c, "n", "top=4, min_separation_deg=25", views.data(), 1, &count), 0);
  EXPECT_EQ(count, static_cast<int>(b->top_views.size()));
  EXPECT_EQ(vopt_best_view_top(c, "n", "top=4", views.data(), -1, &count), 3);
  EXPECT_NE(std::string(vopt_last_error(c)).find("capacity -1 invalid"), std::string::npos) << vopt_last_error(c);
  EXPECT_EQ(vopt_best_view_top(c, "n", "top=4", nullptr, 2, &count), 3);
  EXPECT_NE(std::string(vopt_last_error(c)).find("capacity 2 needs views"), std::string::npos) << vopt_last_error(c);
  EXPECT_EQ(vopt_best_view_top(c, "n", "top=0", views.data(), 8, &count), 3);
  EXPECT_NE(std::string(vopt_last_error(c)).find("top"), std::string::npos) << vopt_last_error(c);
  vopt_close(c);
}

TEST(BestNServiceTest, BadValuesAreRefusedNamingTheOption) {
  Served f;
  for (auto [top, sep, name] : {std::tuple{0, 30.0, "top"}, std::tuple{101, 30.0, "top"},
                                std::tuple{2, 0.0, "min_separation_deg"}, std::tuple{2, 181.0, "min_separation_deg"}}) {
    vopt::client::BestViewRequest req;
    req.options.top = top;
    req.options.min_separation_deg = sep;
    auto b = f.c->BestView("n", req);
    ASSERT_FALSE(b.ok()) << name;
    EXPECT_EQ(b.status().code(), StatusCode::kInvalidArgument) << name;
    EXPECT_NE(b.status().message().find(name), std::string::npos) << b.status().message();
  }
  // Nothing accepted was lost: the scene still answers.
  EXPECT_TRUE(f.c->BestView("n").ok());
}

}  // namespace
