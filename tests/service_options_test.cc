// Service tests: search options (scene defaults and query overrides),
// queueing, deadlines, concurrent queries during pushes, drain.
#include "service_test_prelude.h"
#include "vopt/core/scene_settings.h"
#include "vopt/engine/presets.h"

namespace {

using vopt::engine::Objective;
using vopt::engine::OptimiserOptions;
using vopt::engine::OptimiserOverrides;

const std::vector<std::string> kOptimiserFields = {"objective", "coarse_views", "starts", "max_evals",
                                        "tol_deg", "initial_step_deg", "speculate"};

// Non-default in every field.
OptimiserOptions SceneOptimiser() {
  OptimiserOptions o;
  o.objective = Objective::kMinimize;
  o.coarse_views = 6;
  o.starts = 2;
  o.max_evals = 13;
  o.tol_deg = 2.0;
  o.initial_step_deg = 7.0;
  o.speculate = true;
  return o;
}

// A query value for one field that differs from the scene's and, where 0 or
// false means something, is that 0 or false.
OptimiserOverrides OneField(const std::string& field) {
  OptimiserOverrides v;
  if (field == "objective") v.objective = Objective::kMaximize;
  if (field == "coarse_views") v.coarse_views = 11;
  if (field == "starts") v.starts = 1;
  if (field == "max_evals") v.max_evals = 5;
  if (field == "tol_deg") v.tol_deg = 3.5;
  if (field == "initial_step_deg") v.initial_step_deg = 0.0;  // automatic
  if (field == "speculate") v.speculate = false;
  EXPECT_FALSE(v.empty()) << field;
  return v;
}

void ExpectSameOptions(const OptimiserOptions& a, const OptimiserOptions& b) {
  EXPECT_EQ(a.objective, b.objective);
  EXPECT_EQ(a.coarse_views, b.coarse_views);
  EXPECT_EQ(a.starts, b.starts);
  EXPECT_EQ(a.max_evals, b.max_evals);
  EXPECT_EQ(a.tol_deg, b.tol_deg);
  EXPECT_EQ(a.initial_step_deg, b.initial_step_deg);
  EXPECT_EQ(a.speculate, b.speculate);
}

// What the reply says about the search matches the options it reports.
void ExpectSearchFollows(const vopt::client::BestViewResult& r, const OptimiserOptions& o) {
  EXPECT_EQ(r.scan_evaluations, o.starts > 0 ? o.coarse_views + (o.plane_views ? 3 * o.plane_views - 6 : 0) : 0);
  EXPECT_GT(r.evaluations, r.scan_evaluations);
  EXPECT_LE(r.evaluations - r.scan_evaluations, o.max_evals);
  EXPECT_GE(r.starts, 1);  // a scan start near one already taken is skipped
  EXPECT_LE(r.starts, o.starts);
  EXPECT_EQ(static_cast<int>(r.views.size()), r.evaluations);
}

class OptimiserFieldTest : public ::testing::TestWithParam<std::string> {};

// A query that sets one field changes that field only: every other one is
// the scene's (the issue: --max-evals 60 used to drop the scene's starts).
TEST_P(OptimiserFieldTest, QuerySettingOneFieldKeepsTheScenesOthers) {
  const std::string field = GetParam();
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.optimiser = vopt::engine::OverridesOf(SceneOptimiser());
  ASSERT_TRUE(c->CreateScene("f", s).ok());
  Push(*c, "f", 1, TestVolume(16));

  vopt::client::BestViewRequest req;
  req.warm_start = false;
  req.options = OneField(field);
  auto r = c->BestView("f", req);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const OptimiserOptions want = vopt::engine::ApplyOverrides(SceneOptimiser(), req.options);
  ExpectSameOptions(r->effective_options, want);
  // Spelled out: the field is the query's, and differs from the scene's.
  const OptimiserOptions& e = r->effective_options;
  const OptimiserOptions scene = SceneOptimiser();
  if (field == "objective") EXPECT_TRUE(e.objective == Objective::kMaximize && scene.objective != e.objective);
  if (field == "coarse_views") EXPECT_TRUE(e.coarse_views == 11 && scene.coarse_views != 11);
  if (field == "starts") EXPECT_TRUE(e.starts == 1 && scene.starts != 1);
  if (field == "max_evals") EXPECT_TRUE(e.max_evals == 5 && scene.max_evals != 5);
  if (field == "tol_deg") EXPECT_TRUE(e.tol_deg == 3.5 && scene.tol_deg != 3.5);
  if (field == "initial_step_deg") EXPECT_TRUE(e.initial_step_deg == 0.0 && scene.initial_step_deg != 0.0);
  if (field == "speculate") EXPECT_TRUE(!e.speculate && scene.speculate);
  ExpectSearchFollows(*r, want);

  // The same merge on the wire without the client library: only the one
  // field present in the request's OptimiserOptions.
  RawStub raw(server->address());
  pb::BestViewRequest preq;
  preq.set_scene("f");
  preq.set_no_warm_start(true);
  *preq.mutable_optimiser() = vopt::wire::ToProto(req.options);
  int present = 0;
  const auto* d = preq.optimiser().GetDescriptor();
  const auto* refl = preq.optimiser().GetReflection();
  for (int i = 0; i < d->field_count(); ++i) present += refl->HasField(preq.optimiser(), d->field(i));
  EXPECT_EQ(present, 1);
  pb::BestViewResponse presp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(raw.stub->BestView(&ctx, preq, &presp).ok());
  auto echoed = vopt::wire::MergeOptimiser(OptimiserOptions{}, presp.effective_options(), "effective_options");
  ASSERT_TRUE(echoed.ok());
  ExpectSameOptions(*echoed, want);
  EXPECT_EQ(presp.scan_evaluations(), r->scan_evaluations);
  EXPECT_EQ(presp.evaluations(), r->evaluations);  // deterministic: the same search
  EXPECT_EQ(presp.launches(), r->launches);
  EXPECT_GE(presp.launches(), 1);
  EXPECT_LE(presp.launches(), presp.evaluations());
}

INSTANTIATE_TEST_SUITE_P(EveryField, OptimiserFieldTest, ::testing::ValuesIn(kOptimiserFields),
                         [](const auto& info) { return info.param; });

TEST(ServiceTest, QuerySettingNothingUsesTheScenesOptionsExactly) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.optimiser = vopt::engine::OverridesOf(SceneOptimiser());
  ASSERT_TRUE(c->CreateScene("n", s).ok());
  Push(*c, "n", 1, TestVolume(16));
  auto info = c->GetScene("n");
  ASSERT_TRUE(info.ok());
  ExpectSameOptions(vopt::engine::ApplyOverrides(OptimiserOptions{}, info->settings.optimiser), SceneOptimiser());

  vopt::client::BestViewRequest req;
  req.warm_start = false;
  auto r = c->BestView("n", req);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectSameOptions(r->effective_options, SceneOptimiser());
  ExpectSearchFollows(*r, SceneOptimiser());
  // An empty OptimiserOptions message on the wire is the same as none.
  RawStub raw(server->address());
  pb::BestViewRequest preq;
  preq.set_scene("n");
  preq.set_no_warm_start(true);
  preq.mutable_optimiser();
  pb::BestViewResponse presp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(raw.stub->BestView(&ctx, preq, &presp).ok());
  EXPECT_EQ(presp.evaluations(), r->evaluations);
  EXPECT_EQ(presp.pose().theta(), r->pose.theta);
  EXPECT_EQ(presp.pose().phi(), r->pose.phi);
}

// The symptom: --coarse 128 under the default budget cut the scan at 100 and
// ran no Nelder-Mead.
TEST(ServiceTest, CoarseScanIsMadeInFullAndNelderMeadStillRuns) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.optimiser = {};  // the engine's default search
  ASSERT_TRUE(c->CreateScene("c", s).ok());
  Push(*c, "c", 1, TestVolume(16));
  vopt::client::BestViewRequest req;
  req.warm_start = false;
  req.include_views = false;
  req.options.coarse_views = 128;
  auto r = c->BestView("c", req);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const int planes = 3 * OptimiserOptions{}.plane_views - 6;  // the default scan's plane views (issue 12)
  EXPECT_EQ(r->scan_evaluations, 128 + planes);
  EXPECT_GT(r->evaluations - r->scan_evaluations, 0);
  EXPECT_LE(r->evaluations - r->scan_evaluations, 170);
  EXPECT_EQ(r->effective_options.max_evals, 170);
  req.options.max_evals = 10;
  auto small = c->BestView("c", req);
  ASSERT_TRUE(small.ok()) << small.status().ToString();
  EXPECT_EQ(small->scan_evaluations, 128 + planes);
  EXPECT_GT(small->evaluations - small->scan_evaluations, 0);
  EXPECT_LE(small->evaluations - small->scan_evaluations, 10);
  EXPECT_TRUE(small->converged || small->evaluations - small->scan_evaluations > 10 - 2);
}

// UpdateScene replaces the whole configuration: its unset optimiser fields
// are docs/spec.md's defaults, not the scene's earlier values; set ones count even
// where 0 (initial_step_deg 0: automatic).
TEST(ServiceTest, UpdateSceneReplacesTheOptimiserOptions) {
  auto server = StartServer();
  RawStub raw(server->address());
  pb::CreateSceneRequest creq;
  creq.set_name("u");
  creq.mutable_config()->mutable_camera()->set_width(32);
  creq.mutable_config()->mutable_camera()->set_height(32);
  auto* o = creq.mutable_config()->mutable_optimiser();
  o->mutable_starts()->set_value(2);
  o->mutable_max_evals()->set_value(13);
  o->mutable_initial_step_deg()->set_value(7);
  pb::Scene scene;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(raw.stub->CreateScene(&ctx, creq, &scene).ok());
  }
  EXPECT_EQ(scene.config().optimiser().starts().value(), 2);
  EXPECT_EQ(scene.config().optimiser().max_evals().value(), 13);
  EXPECT_EQ(scene.config().optimiser().initial_step_deg().value(), 7.0);
  EXPECT_EQ(scene.config().optimiser().coarse_views().value(), 128);
  pb::UpdateSceneRequest ureq;
  ureq.set_name("u");
  *ureq.mutable_config() = creq.config();
  ureq.mutable_config()->mutable_optimiser()->clear_max_evals();
  ureq.mutable_config()->mutable_optimiser()->mutable_initial_step_deg()->set_value(0);
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(raw.stub->UpdateScene(&ctx, ureq, &scene).ok());
  }
  EXPECT_EQ(scene.config().optimiser().starts().value(), 2);
  EXPECT_EQ(scene.config().optimiser().max_evals().value(), OptimiserOptions{}.max_evals);
  EXPECT_EQ(scene.config().optimiser().initial_step_deg().value(), 0.0);
  EXPECT_TRUE(scene.config().optimiser().has_speculate());
}

TEST(ServiceTest, FullQueueAndDeadline) {
  ServerOptions o = LoopbackOptions();
  o.max_concurrent_queries = 1;
  auto server = StartServer(o);
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.camera.width = s.camera.height = 64;
  ASSERT_TRUE(c->CreateScene("q", s).ok());
  Push(*c, "q", 1, TestVolume(24));
  vopt::client::BestViewRequest slow;
  slow.options.max_evals = 192;  // + the 8-view scan: 200, as before
  slow.options.tol_deg = 1e-6;
  std::atomic<int> ok{0}, exhausted{0}, other{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 6; ++i) {
    threads.emplace_back([&] {
      auto r = c->BestView("q", slow);
      if (r.ok()) ++ok;
      else if (r.status().code() == StatusCode::kResourceExhausted) ++exhausted;
      else {
        ADD_FAILURE() << r.status().ToString();
        ++other;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_GE(ok.load(), 1);
  EXPECT_GE(exhausted.load(), 1);
  EXPECT_EQ(other.load(), 0);

  // The executor frees a slot just after the reply goes out.
  for (int i = 0; i < 200 && c->GetStats()->queue_depth > 0; ++i) std::this_thread::sleep_for(5ms);
  ClientOptions co;
  co.address = server->address();
  co.deadline = 30ms;
  auto hurried = std::move(Client::Connect(co)).value();
  auto late = hurried->BestView("q", slow);
  EXPECT_EQ(late.status().code(), StatusCode::kDeadlineExceeded) << late.status().ToString();
  std::this_thread::sleep_for(200ms);
  EXPECT_TRUE(c->EvaluateView("q", {0, 0}).ok());  // the cancelled search gave the engine back
}

TEST(ServiceTest, ConcurrentQueriesDuringPushSeeWholeTimesteps) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("cc", s).ok());
  const Volume a = TestVolume(22), b = TestVolume(22, 0.25f);
  Push(*c, "cc", 0, a);
  const Pose pose{0.7, 0.3};
  const double mi_a = c->EvaluateView("cc", pose)->mi.mi_bits;
  Push(*c, "cc", 1, b);
  const double mi_b = c->EvaluateView("cc", pose)->mi.mi_bits;
  ASSERT_NE(mi_a, mi_b);

  std::atomic<bool> done{false};
  std::atomic<int> queries{0}, failures{0}, torn{0};
  std::vector<std::thread> readers;
  for (int t = 0; t < 3; ++t) {
    readers.emplace_back([&] {
      auto rc = Connect(*server);
      while (!done) {
        vopt::client::CallInfo info;
        auto r = rc->EvaluateView("cc", pose, &info);
        if (!r.ok()) {
          ++failures;
          continue;
        }
        ++queries;
        const double want = info.step % 2 == 0 ? mi_a : mi_b;
        if (r->mi.mi_bits != want) ++torn;
      }
    });
  }
  for (int step = 2; step < 12; ++step) Push(*c, "cc", step, step % 2 == 0 ? a : b);
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_GT(queries.load(), 0);
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(torn.load(), 0);
}

TEST(ServiceTest, HealthFlipsDuringDrain) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.camera.width = s.camera.height = 64;
  ASSERT_TRUE(c->CreateScene("d", s).ok());
  Push(*c, "d", 1, TestVolume(24));
  ASSERT_TRUE(c->CheckHealth().ok());

  vopt::client::BestViewRequest slow;
  slow.options.max_evals = 112;  // + the 8-view scan: 120, as before
  slow.options.tol_deg = 1e-6;
  std::atomic<bool> finished{false};
  vopt::engine::Status slow_status;
  std::thread query([&] {
    auto r = c->BestView("d", slow);
    slow_status = r.status();
    finished = true;
  });
  // Wait until it runs.
  for (int i = 0; i < 200; ++i) {
    auto st = c->GetStats();
    if (st.ok() && st->queue_depth > 0) break;
    std::this_thread::sleep_for(5ms);
  }
  std::thread drain([&] { server->Drain(); });
  bool saw_not_serving = false, refused_new = false;
  for (int i = 0; i < 400 && !finished; ++i) {
    auto h = c->CheckHealth();
    if (!h.ok() && h.message().find("NOT_SERVING") != std::string::npos) saw_not_serving = true;
    if (saw_not_serving && !refused_new) {
      refused_new = c->EvaluateView("d", {0, 0}).status().code() == StatusCode::kUnavailable;
    }
    std::this_thread::sleep_for(5ms);
  }
  query.join();
  drain.join();
  EXPECT_TRUE(saw_not_serving);
  EXPECT_TRUE(refused_new);
  EXPECT_TRUE(slow_status.ok()) << slow_status.ToString();  // in-flight work finished
  EXPECT_FALSE(c->CheckHealth().ok());
}

// docs/spec.md §3-§5's binning, sample offset and AUTO estimator on the
// wire: UNSPECIFIED is the engine default, a reply names the estimator in
// effect (never AUTO), and an unknown value is refused naming the choices.
TEST(WireConvert, BinningSampleOffsetAndTheEstimatorInEffect) {
  using vopt::engine::Binning, vopt::engine::Estimator, vopt::engine::SampleOffset;
  pb::SceneConfig c;
  auto d = vopt::wire::FromProto(c);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(d->view.metric.binning, Binning::kLinear);  // the defaults (docs/spec.md §3-4)
  EXPECT_EQ(d->view.metric.sample_offset, SampleOffset::kR2);
  EXPECT_EQ(d->view.metric.estimator, Estimator::kAuto);
  pb::MetricOptions back = vopt::wire::ToProto(*d).metric();
  EXPECT_EQ(back.binning(), pb::BINNING_LINEAR);
  EXPECT_EQ(back.sample_offset(), pb::SAMPLE_OFFSET_R2);
  EXPECT_EQ(back.estimator(), pb::ESTIMATOR_PLUGIN);  // AUTO under LINEAR
  pb::SceneConfig paper;
  paper.mutable_metric()->set_binning(pb::BINNING_NEAREST);
  paper.mutable_metric()->set_sample_offset(pb::SAMPLE_OFFSET_CENTRE);
  auto p = vopt::wire::FromProto(paper);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(vopt::wire::ToProto(*p).metric().estimator(), pb::ESTIMATOR_MILLER_MADOW);  // AUTO under NEAREST

  c.mutable_metric()->set_binning(pb::BINNING_LINEAR);
  c.mutable_metric()->set_sample_offset(pb::SAMPLE_OFFSET_R2);
  auto lin = vopt::wire::FromProto(c);
  ASSERT_TRUE(lin.ok()) << lin.status().ToString();
  EXPECT_EQ(lin->view.metric.binning, Binning::kLinear);
  EXPECT_EQ(lin->view.metric.sample_offset, SampleOffset::kR2);
  EXPECT_EQ(lin->view.metric.estimator, Estimator::kAuto);
  back = vopt::wire::ToProto(*lin).metric();
  EXPECT_EQ(back.binning(), pb::BINNING_LINEAR);
  EXPECT_EQ(back.sample_offset(), pb::SAMPLE_OFFSET_R2);
  EXPECT_EQ(back.estimator(), pb::ESTIMATOR_PLUGIN);  // AUTO under LINEAR
  c.mutable_metric()->set_estimator(pb::ESTIMATOR_MILLER_MADOW);
  EXPECT_EQ(vopt::wire::FromProto(c)->view.metric.estimator, Estimator::kMillerMadow);  // explicit stays explicit

  for (const auto& [field, choices] : std::vector<std::pair<std::string, std::string>>{
           {"binning", "BINNING_UNSPECIFIED, BINNING_NEAREST or BINNING_LINEAR"},
           {"sample_offset", "SAMPLE_OFFSET_UNSPECIFIED, SAMPLE_OFFSET_CENTRE or SAMPLE_OFFSET_R2"},
           {"estimator", "ESTIMATOR_UNSPECIFIED, ESTIMATOR_MILLER_MADOW or ESTIMATOR_PLUGIN"}}) {
    pb::SceneConfig bad;
    auto* m = bad.mutable_metric();
    m->GetReflection()->SetEnumValue(m, m->GetDescriptor()->FindFieldByName(field), 7);
    auto r = vopt::wire::FromProto(bad);
    ASSERT_FALSE(r.ok()) << field;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find("config.metric." + field + " 7 invalid"), std::string::npos)
        << r.status().message();
    EXPECT_NE(r.status().message().find(choices), std::string::npos) << r.status().message();
  }
}

// The same through a server: the reply's config, and the engine's refusal
// of Miller-Madow on linear weights.
TEST(ServiceTest, SceneConfigCarriesBinningAndSampleOffset) {
  auto server = StartServer();
  RawStub raw(server->address());
  pb::CreateSceneRequest creq;
  creq.set_name("lin");
  creq.mutable_config()->mutable_camera()->set_width(16);
  creq.mutable_config()->mutable_camera()->set_height(16);
  creq.mutable_config()->mutable_metric()->set_binning(pb::BINNING_LINEAR);
  creq.mutable_config()->mutable_metric()->set_sample_offset(pb::SAMPLE_OFFSET_R2);
  pb::Scene scene;
  {
    grpc::ClientContext ctx;
    auto st = raw.stub->CreateScene(&ctx, creq, &scene);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  EXPECT_EQ(scene.config().metric().binning(), pb::BINNING_LINEAR);
  EXPECT_EQ(scene.config().metric().sample_offset(), pb::SAMPLE_OFFSET_R2);
  EXPECT_EQ(scene.config().metric().estimator(), pb::ESTIMATOR_PLUGIN);
  auto c = Connect(*server);
  auto info = c->GetScene("lin");
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->settings.metric.binning, vopt::engine::Binning::kLinear);
  EXPECT_EQ(info->settings.metric.sample_offset, vopt::engine::SampleOffset::kR2);

  creq.set_name("mm");
  creq.mutable_config()->mutable_metric()->set_estimator(pb::ESTIMATOR_MILLER_MADOW);
  grpc::ClientContext ctx;
  const auto st = raw.stub->CreateScene(&ctx, creq, &scene);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("miller-madow"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("linear"), std::string::npos) << st.error_message();
}

}  // namespace

// The automatic search's budget unset on the wire is the server engine's
// (engine::DefaultAutoBudgetMs: CPU 500, CUDA 60); one set, 0 included,
// stays. Through the client: a scene created without one reads the CPU
// server's back, and one with 40 reads 40.
TEST(WireConvert, AnUnsetAutoBudgetIsTheEnginesDefault) {
  using vopt::engine::DefaultAutoBudgetMs, vopt::engine::DefaultSearch, vopt::engine::EngineKind;
  EXPECT_EQ(DefaultAutoBudgetMs(EngineKind::kCpu), 500.0);
  EXPECT_EQ(DefaultAutoBudgetMs(EngineKind::kCuda), 60.0);
  pb::SceneConfig c;
  for (EngineKind k : {EngineKind::kCpu, EngineKind::kCuda}) {
    auto unset = vopt::wire::FromProto(c, "config", DefaultSearch(k), DefaultAutoBudgetMs(k));
    ASSERT_TRUE(unset.ok()) << unset.status().ToString();
    EXPECT_EQ(unset->auto_budget_ms, DefaultAutoBudgetMs(k));
  }
  c.mutable_auto_budget_ms()->set_value(0);
  auto none = vopt::wire::FromProto(c, "config", DefaultSearch(EngineKind::kCuda), 60);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->auto_budget_ms, 0.0);

  auto server = StartServer();
  auto client = Connect(*server);
  SceneSettings s = SmallScene();
  ASSERT_FALSE(s.auto_budget_ms.has_value());
  ASSERT_TRUE(client->CreateScene("unset", s).ok());
  s.auto_budget_ms = 40;
  ASSERT_TRUE(client->CreateScene("forty", s).ok());
  auto a = client->GetScene("unset");
  auto b = client->GetScene("forty");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->settings.auto_budget_ms, DefaultAutoBudgetMs(EngineKind::kCpu));
  EXPECT_EQ(b->settings.auto_budget_ms, 40.0);
}
