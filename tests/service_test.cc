// Service tests over loopback TCP against the CPU engine (small volumes and
// images so they are quick): every RPC, camera terms, pushes, limits.
#include "service_test_prelude.h"
#include "test_util.h"
#include "vopt/core/scene_settings.h"

namespace {

TEST(ServiceTest, EveryRpc) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CheckHealth().ok());
  ASSERT_TRUE(c->CheckHealth("vopt.v1.ViewOptimiser").ok());

  auto created = c->CreateScene("s1", SmallScene());
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  EXPECT_EQ(created->settings.camera.width, 32);
  EXPECT_FALSE(created->has_timestep);
  EXPECT_EQ(c->CreateScene("s1", SmallScene()).status().code(), StatusCode::kAlreadyExists);

  // Watch before the push: a steering pose arrives when the timestep lands.
  std::atomic<int> poses{0};
  std::atomic<int64_t> watched_step{-1};
  auto watch = c->StartWatch("s1", [&](const vopt::client::SteeringPose& p) {
    watched_step = p.step;
    ++poses;
  });
  std::this_thread::sleep_for(100ms);

  const Volume v = TestVolume(20);
  Push(*c, "s1", 7, v);
  auto got = c->GetScene("s1");
  ASSERT_TRUE(got.ok());
  EXPECT_TRUE(got->has_timestep);
  EXPECT_EQ(got->current.step, 7);
  EXPECT_EQ(got->current.dims.nx, v.nx);
  EXPECT_EQ(got->current.bytes, v.data.size() * 4);

  vopt::client::CallInfo info;
  auto e = c->EvaluateView("s1", {0.3, 0.2}, &info);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_GT(e->mi.mi_bits, 0.0);
  EXPECT_GT(e->mi.samples, 0u);
  EXPECT_EQ(info.step, 7);
  EXPECT_NE(info.engine.find("cpu"), std::string::npos);

  auto many = c->EvaluateViews("s1", {{0, 0}, {1, 0.5}, {-2, -1}});
  ASSERT_TRUE(many.ok());
  EXPECT_EQ(many->size(), 3u);

  int progress_calls = 0;
  vopt::client::BestViewRequest breq;
  breq.progress = [&](int, int, Pose, double) { ++progress_calls; };
  auto best = c->BestView("s1", breq);
  ASSERT_TRUE(best.ok()) << best.status().ToString();
  EXPECT_GT(best->evaluations, 0);
  EXPECT_LE(best->evaluations, 24);
  EXPECT_EQ(best->scan_evaluations, 8);
  EXPECT_EQ(static_cast<int>(best->views.size()), best->evaluations);
  EXPECT_GT(progress_calls, 0);
  auto best2 = c->BestView("s1");
  ASSERT_TRUE(best2.ok());
  EXPECT_TRUE(best2->warm_started);
  EXPECT_FALSE(best2->regret.has_value());
  // Regret against a (small) reference scan, run server-side.
  vopt::client::BestViewRequest rreq;
  rreq.reference = true;
  rreq.reference_views = 40;
  auto reg = c->BestView("s1", rreq);
  ASSERT_TRUE(reg.ok()) << reg.status().ToString();
  ASSERT_TRUE(reg->regret.has_value());
  EXPECT_NEAR(reg->regret->bits, reg->regret->reference_mi_bits - reg->best.mi.mi_bits, 1e-12);
  EXPECT_GE(reg->regret->max_bits, reg->regret->reference_mi_bits - 1e-12);
  EXPECT_GT(reg->regret->reference_evaluations, 40);
  EXPECT_GE(reg->regret->angle_deg, 0.0);
  EXPECT_FALSE(reg->setting_error.has_value());
  // The setting error under the scene's own image size and ray step is the
  // search regret again (the same metric; the setting reference reads no
  // cached view), and under a finer one it is its own measurement.
  rreq.setting_width = rreq.setting_height = created->settings.camera.width;
  rreq.setting_step_factor = created->settings.metric.step_factor;
  auto same = c->BestView("s1", rreq);
  ASSERT_TRUE(same.ok()) << same.status().ToString();
  ASSERT_TRUE(same->regret && same->setting_error);
  EXPECT_DOUBLE_EQ(same->setting_error->reference_mi_bits, same->regret->reference_mi_bits);
  EXPECT_DOUBLE_EQ(same->setting_error->returned_mi_bits, same->best.mi.mi_bits);
  EXPECT_DOUBLE_EQ(same->setting_error->fraction, same->regret->fraction);
  rreq.setting_width = rreq.setting_height = 48;
  rreq.setting_step_factor = 0.25;
  auto fine = c->BestView("s1", rreq);
  ASSERT_TRUE(fine.ok()) << fine.status().ToString();
  ASSERT_TRUE(fine->setting_error.has_value());
  EXPECT_NE(fine->setting_error->returned_mi_bits, fine->best.mi.mi_bits);
  EXPECT_NEAR(fine->setting_error->bits,
              fine->setting_error->reference_mi_bits - fine->setting_error->returned_mi_bits, 1e-12);
  EXPECT_GT(fine->setting_error->reference_evaluations, 40);
  rreq.setting_height = 0;
  auto half = c->BestView("s1", rreq);
  EXPECT_EQ(half.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(half.status().message().find("setting reference image 48x0"), std::string::npos) << half.status().message();
  rreq.reference = false;
  rreq.setting_height = 48;
  EXPECT_EQ(c->BestView("s1", rreq).status().code(), StatusCode::kInvalidArgument);
  rreq.reference = true;
  rreq.setting_width = rreq.setting_height = 0;
  rreq.reference_views = -1;
  EXPECT_EQ(c->BestView("s1", rreq).status().code(), StatusCode::kInvalidArgument);

  int64_t last_done = 0;
  auto map = c->MapViews("s1", {vopt::client::ViewSet::kGrid, 6, 4, 0}, [&](int64_t d, int64_t) { last_done = d; });
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  EXPECT_EQ(map->views.size(), 24u);
  EXPECT_EQ(map->set_name, "grid");
  EXPECT_EQ(map->label, "6x4");
  EXPECT_EQ(last_done, 24);
  auto fib = c->MapViews("s1", {vopt::client::ViewSet::kFibonacci, 0, 0, 10});
  ASSERT_TRUE(fib.ok());
  EXPECT_EQ(fib->views.size(), 10u);
  EXPECT_GE(fib->views[fib->best_index].mi.mi_bits, fib->views[fib->worst_index].mi.mi_bits);

  auto png = c->RenderView("s1", {0.5, 0.1}, 40, 24);
  ASSERT_TRUE(png.ok()) << png.status().ToString();
  ASSERT_GT(png->png.size(), 8u);
  EXPECT_EQ(png->png[1], 'P');
  EXPECT_EQ(png->width, 40);
  EXPECT_EQ(png->height, 24);

  for (int i = 0; i < 300 && poses.load() == 0; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_GE(poses.load(), 1);
  EXPECT_EQ(watched_step.load(), 7);

  auto stats = c->GetStats();
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->pushes, 1u);
  EXPECT_GT(stats->evaluations, 0u);
  EXPECT_EQ(stats->scenes, 1);
  EXPECT_GT(stats->resident_bytes, 0u);

  auto list = c->ListScenes();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].name, "s1");
  EXPECT_FALSE((*list)[0].history.empty());

  SceneSettings upd = SmallScene();
  upd.camera.width = 48;
  auto updated = c->UpdateScene("s1", upd);
  ASSERT_TRUE(updated.ok());
  EXPECT_EQ(updated->settings.camera.width, 48);
  EXPECT_TRUE(updated->has_timestep);

  ASSERT_TRUE(c->DeleteScene("s1").ok());
  EXPECT_TRUE(watch->Join().ok());  // the watch stream ends with the scene
  EXPECT_EQ(c->GetScene("s1").status().code(), StatusCode::kNotFound);
}

// docs/spec.md §2's camera terms on every reply kind, in world coordinates:
// the pushed origin lands in TimestepInfo and every pose's terms equal the
// engine's ComputeCameraTerms under the scene's camera and the timestep's
// dims, spacing and origin.
void ExpectTerms(const std::optional<vopt::engine::CameraTerms>& got, const vopt::engine::CameraTerms& want,
                 const std::string& what) {
  ASSERT_TRUE(got.has_value()) << what << ": no camera terms";
  EXPECT_EQ(got->eye, want.eye) << what;
  EXPECT_EQ(got->focal_point, want.focal_point) << what;
  EXPECT_EQ(got->view_up, want.view_up) << what;
  EXPECT_EQ(got->view_angle_deg, want.view_angle_deg) << what;
}

TEST(ServiceTest, CameraTermsFromThePushedOriginOnEveryReply) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings settings = SmallScene();
  settings.camera.distance = 3.0;
  settings.camera.fov_y_deg = 20.0;
  ASSERT_TRUE(c->CreateScene("cam", settings).ok());
  const Volume v = TestVolume(12);
  const vopt::client::Spacing sp{1.5, 0.5, 2.0};
  const vopt::client::Origin o{-10.0, 5.0, 100.0};
  auto pushed = c->PushTimestep("cam", 7, v.data.data(), DataType::kF32, DimsOf(v), sp, o);
  ASSERT_TRUE(pushed.ok()) << pushed.status().ToString();
  EXPECT_EQ(pushed->timestep.origin.ox, -10.0);
  EXPECT_EQ(pushed->timestep.origin.oy, 5.0);
  EXPECT_EQ(pushed->timestep.origin.oz, 100.0);
  const auto terms = [&](Pose p, const vopt::engine::CameraOptions& cam) {
    return vopt::engine::ComputeCameraTerms(cam, v.nx, v.ny, v.nz, {sp.sx, sp.sy, sp.sz}, {o.ox, o.oy, o.oz}, p);
  };
  // The terms sit in world coordinates: the focal point is origin + centre.
  const auto t0 = terms({0.0, 0.0}, settings.camera);
  EXPECT_DOUBLE_EQ(t0.focal_point[0], -10.0 + 0.5 * 11 * 1.5);
  EXPECT_DOUBLE_EQ(t0.focal_point[1], 5.0 + 0.5 * 9 * 0.5);
  EXPECT_DOUBLE_EQ(t0.focal_point[2], 100.0 + 0.5 * 13 * 2.0);
  EXPECT_EQ(t0.view_angle_deg, 20.0);

  // EvaluateView, a non-canonical pose and a pole among them.
  const std::vector<Pose> poses = {{0.3, 0.2}, {0.5, 2.8}, {-1.0, M_PI / 2}};
  auto views = c->EvaluateViews("cam", poses);
  ASSERT_TRUE(views.ok()) << views.status().ToString();
  for (size_t i = 0; i < poses.size(); ++i) {
    ExpectTerms((*views)[i].camera, terms(poses[i], settings.camera), "EvaluateView " + std::to_string(i));
  }
  // Non-canonical (0.5, 2.8) reports the canonical pose's terms.
  ExpectTerms((*views)[1].camera, terms((*views)[1].pose, settings.camera), "canonical");

  // BestView: the answer and every view.
  auto best = c->BestView("cam");
  ASSERT_TRUE(best.ok()) << best.status().ToString();
  ExpectTerms(best->best.camera, terms(best->pose, settings.camera), "BestView best");
  ASSERT_FALSE(best->views.empty());
  for (const auto& x : best->views) ExpectTerms(x.camera, terms(x.pose, settings.camera), "BestView views");

  // MapViews.
  vopt::client::ViewSet set;
  set.n_theta = 4;
  set.n_phi = 3;
  auto map = c->MapViews("cam", set);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  ASSERT_EQ(map->views.size(), 12u);
  for (const auto& x : map->views) ExpectTerms(x.camera, terms(x.pose, settings.camera), "MapViews");

  // RenderView, at another size (the terms do not depend on it).
  auto img = c->RenderView("cam", {2.0, -0.4}, 20, 10);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  ExpectTerms(img->camera, terms({2.0, -0.4}, settings.camera), "RenderView");

  // The auto best view's StepResult (history) and its SteeringPose.
  std::optional<vopt::client::StepResult> last;
  for (int i = 0; i < 500 && !last; ++i) {
    auto scene = c->GetScene("cam");
    ASSERT_TRUE(scene.ok());
    EXPECT_EQ(scene->current.origin.ox, -10.0);
    EXPECT_EQ(scene->current.origin.oz, 100.0);
    for (const auto& h : scene->history) {
      if (h.step == 7) last = h;
    }
    if (!last) std::this_thread::sleep_for(10ms);
  }
  ASSERT_TRUE(last.has_value()) << "no steering pose for step 7";
  ExpectTerms(last->camera, terms(last->pose, settings.camera), "StepResult");
  std::optional<vopt::client::SteeringPose> steering;
  auto st = c->WatchBestView(
      "cam",
      [&](const vopt::client::SteeringPose& p) {
        steering = p;
        return false;
      },
      /*send_latest=*/true);
  ASSERT_TRUE(steering.has_value()) << st.ToString();
  ExpectTerms(steering->camera, terms(steering->pose, settings.camera), "SteeringPose");

  // A live SteeringPose after a second push, at another origin.
  std::mutex mu;
  std::condition_variable cv;
  std::optional<vopt::client::SteeringPose> live;
  auto watch = c->StartWatch("cam", [&](const vopt::client::SteeringPose& p) {
    std::lock_guard<std::mutex> lock(mu);
    if (p.step == 8) live = p;
    cv.notify_all();
  });
  const vopt::client::Origin o2{1.0, 2.0, 3.0};
  bool got = false;
  for (int attempt = 0; attempt < 50 && !got; ++attempt) {  // the watch may start after the push
    ASSERT_TRUE(c->PushTimestep("cam", 8, v.data.data(), DataType::kF32, DimsOf(v), sp, o2).ok());
    std::unique_lock<std::mutex> lock(mu);
    got = cv.wait_for(lock, 2s, [&] { return live.has_value(); });
  }
  watch->Stop();
  ASSERT_TRUE(got);
  ExpectTerms(live->camera,
              vopt::engine::ComputeCameraTerms(settings.camera, v.nx, v.ny, v.nz, {sp.sx, sp.sy, sp.sz},
                                               {o2.ox, o2.oy, o2.oz}, live->pose),
              "live SteeringPose");

  // A non-finite origin is refused, naming the field.
  auto bad = c->PushTimestep("cam", 9, v.data.data(), DataType::kF32, DimsOf(v), sp, {0.0, NAN, 0.0});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("header.origin.y"), std::string::npos) << bad.status().message();
  // A push without an origin puts node (0,0,0) at 0, 0, 0.
  auto plain = c->PushTimestep("cam", 10, v.data.data(), DataType::kF32, DimsOf(v), sp);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->timestep.origin.ox, 0.0);
  auto at0 = c->EvaluateView("cam", {0.3, 0.2});
  ASSERT_TRUE(at0.ok());
  ExpectTerms(at0->camera,
              vopt::engine::ComputeCameraTerms(settings.camera, v.nx, v.ny, v.nz, {sp.sx, sp.sy, sp.sz}, {0, 0, 0},
                                               {0.3, 0.2}),
              "origin 0");
}

// The scene's timestep (value range, views at poses) equals the CPU
// engine's local upload of v.
void ExpectServedAsLocal(vopt::client::Client& c, const std::string& scene, const Volume& v, const SceneSettings& s,
                         const vopt::client::TimestepInfo& pushed, const std::vector<Pose>& poses) {
  auto eng = std::move(vopt::engine::CreateEngine(vopt::engine::EngineKind::kCpu)).value();
  auto resident = eng->Upload(v, vopt::engine::NanPolicy::kReject);
  ASSERT_TRUE(resident.ok());
  EXPECT_EQ(pushed.value_min, (*resident)->value_min);
  EXPECT_EQ(pushed.value_max, (*resident)->value_max);
  vopt::engine::ViewConfig cfg;
  cfg.camera = s.camera;
  cfg.metric = s.metric;
  cfg.tf = std::move(vopt::engine::BuildTransferFunction(s.tf)).value();
  auto local = eng->EvaluateViews(**resident, cfg, poses);
  auto remote = c.EvaluateViews(scene, poses);
  ASSERT_TRUE(local.ok());
  ASSERT_TRUE(remote.ok());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ((*local)[i].mi.samples, (*remote)[i].mi.samples);
    EXPECT_EQ((*local)[i].mi.mi_bits, (*remote)[i].mi.mi_bits);
  }
}

TEST(ServiceTest, ChunkedPushEqualsFile) {
  // u16 data written to a file, read back by the local reader, and pushed in
  // many small chunks: the server's timestep equals the file's.
  Volume v = TestVolume(18);
  std::vector<uint16_t> raw(v.data.size());
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<uint16_t>(std::lround(v.data[i] * 20000.0f + 3000));
  const std::string path = (std::filesystem::temp_directory_path() / "vopt_service_chunked.raw").string();
  {
    FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(raw.data(), 2, raw.size(), f);
    std::fclose(f);
  }
  vopt::engine::RawVolumeSpec spec;
  spec.nx = v.nx;
  spec.ny = v.ny;
  spec.nz = v.nz;
  spec.dtype = DataType::kU16;
  auto file = vopt::engine::ReadRawVolume(path, spec);
  std::filesystem::remove(path);
  ASSERT_TRUE(file.ok()) << file.status().ToString();

  auto server = StartServer();
  ClientOptions co;
  co.address = server->address();
  co.chunk_bytes = 1000;  // ~24 chunks
  auto c = std::move(Client::Connect(co)).value();
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("f", s).ok());
  uint64_t progress_calls = 0;
  auto r = c->PushTimestep("f", 1, raw.data(), DataType::kU16, DimsOf(v), {}, [&](uint64_t, uint64_t) { ++progress_calls; });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(progress_calls, (raw.size() * 2 + 999) / 1000);

  ExpectServedAsLocal(*c, "f", *file, s, r->timestep, {{0.1, 0.2}, {2.0, -0.7}, {-1.3, 1.1}});
}

TEST(ServiceTest, OddSizedF32ChunksLandExactly) {
  // f32 chunks of 4093 bytes (floats split across chunks, unaligned offsets)
  // are copied and checksummed in one pass: the timestep equals the local
  // upload of the same volume.
  const Volume v = TestVolume(20);
  auto server = StartServer();
  ClientOptions co;
  co.address = server->address();
  co.chunk_bytes = 4093;
  auto c = std::move(Client::Connect(co)).value();
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("odd", s).ok());
  auto r = c->PushTimestep("odd", 1, v.data.data(), DataType::kF32, DimsOf(v), {}, nullptr);
  ASSERT_TRUE(r.ok()) << r.status().ToString();

  ExpectServedAsLocal(*c, "odd", v, s, r->timestep, {{0.3, -0.4}, {1.7, 0.9}});
}

TEST(ServiceTest, CutOffPushLeavesOldTimestep) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("cut", s).ok());
  const Volume a = TestVolume(20), b = TestVolume(20, 0.2f);
  Push(*c, "cut", 1, a);
  auto before = c->EvaluateView("cut", {0.4, 0.3});
  ASSERT_TRUE(before.ok());

  RawStub raw(server->address());
  const size_t bytes = b.data.size() * 4, chunk = 4096;
  {  // Broken off by the client mid-stream.
    grpc::ClientContext ctx;
    pb::PushTimestepResponse resp;
    auto w = raw.stub->PushTimestep(&ctx, &resp);
    pb::PushTimestepRequest m;
    *m.mutable_header() = HeaderFor("cut", 2, b);
    ASSERT_TRUE(w->Write(m));
    for (size_t off = 0; off < bytes / 2; off += chunk) {
      m.Clear();
      m.set_chunk(reinterpret_cast<const char*>(b.data.data()) + off, chunk);
      ASSERT_TRUE(w->Write(m));
    }
    std::this_thread::sleep_for(50ms);
    ctx.TryCancel();
    EXPECT_FALSE(w->Finish().ok());
  }
  {  // Ended early by the client (WritesDone before all bytes).
    grpc::ClientContext ctx;
    pb::PushTimestepResponse resp;
    auto w = raw.stub->PushTimestep(&ctx, &resp);
    pb::PushTimestepRequest m;
    *m.mutable_header() = HeaderFor("cut", 3, b);
    ASSERT_TRUE(w->Write(m));
    m.Clear();
    m.set_chunk(reinterpret_cast<const char*>(b.data.data()), chunk);
    ASSERT_TRUE(w->Write(m));
    w->WritesDone();
    grpc::Status st = w->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS) << st.error_message();
    EXPECT_NE(st.error_message().find("ended after 4096 bytes of"), std::string::npos) << st.error_message();
  }
  auto got = c->GetScene("cut");
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->current.step, 1);
  auto after = c->EvaluateView("cut", {0.4, 0.3});
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->mi.mi_bits, before->mi.mi_bits);
  const auto st = WaitForNoStaging(*c);
  EXPECT_EQ(st.staging_bytes, 0u);
  EXPECT_EQ(st.pushes_in_progress, 0);
  EXPECT_EQ(st.pushes, 1u);
  EXPECT_EQ(st.pushes_failed, 2u);
}

TEST(ServiceTest, ChecksumMismatchIsDataLoss) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("crc", SmallScene()).ok());
  const Volume a = TestVolume(16);
  Push(*c, "crc", 1, a);
  RawStub raw(server->address());
  pb::TimestepHeader h = HeaderFor("crc", 2, a);
  h.set_crc32c(h.crc32c() ^ 1u);
  bool written = false;
  const grpc::Status st = RawPush(raw, h, a, &written);
  ASSERT_TRUE(written);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS);
  EXPECT_NE(st.error_message().find("checksum mismatch"), std::string::npos) << st.error_message();
  EXPECT_EQ(c->GetScene("crc")->current.step, 1);
  EXPECT_EQ(WaitForNoStaging(*c).staging_bytes, 0u);
  // CRC-32C check value.
  EXPECT_EQ(vopt::Crc32c("123456789", 9), 0xE3069283u);
}

// The server keeps its own geometry rule (wire::CheckGeometry) for clients
// that are not this library: a raw header with a bad spacing or origin is
// refused naming the field, and the current timestep stays.
TEST(ServiceTest, ServerRefusesBadGeometryFromARawClient) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("geo", SmallScene()).ok());
  const Volume a = TestVolume(12);
  Push(*c, "geo", 1, a);
  RawStub raw(server->address());
  const struct {
    void (*spoil)(pb::TimestepHeader*);
    const char* message;
  } cases[] = {
      {[](pb::TimestepHeader* h) { h->set_sx(-2); }, "header.sx -2 invalid: spacing must be > 0 (0: default 1)"},
      {[](pb::TimestepHeader* h) { h->set_sz(NAN); }, "header.sz nan invalid: spacing must be > 0 (0: default 1)"},
      {[](pb::TimestepHeader* h) { h->mutable_origin()->set_z(-INFINITY); }, "header.origin.z -inf invalid: must be finite"},
  };
  for (const auto& k : cases) {
    pb::TimestepHeader h = HeaderFor("geo", 2, a);
    k.spoil(&h);
    const grpc::Status st = RawPush(raw, h, a);  // the server may answer before the data
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
    EXPECT_NE(st.error_message().find(k.message), std::string::npos) << st.error_message();
  }
  EXPECT_EQ(c->GetScene("geo")->current.step, 1);
  EXPECT_EQ(WaitForNoStaging(*c).staging_bytes, 0u);
}

// docs/spec.md §6 "How sure an answer is" on the wire: a BestView reply on a
// real volume carries noise_bits (> 0) and margin_bits (set), the scene's
// history (StepResult) and WatchBestView's SteeringPose the same values; a
// search that evaluates no view a basin separation away leaves margin_bits
// unset (the wire's DoubleValue absent), not 0.
TEST(ServiceTest, BestViewSaysHowSureTheAnswerIs) {
  auto server = StartServer();
  auto c = Connect(*server);
  auto vol = vopt::engine::ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
  ASSERT_TRUE(vol.ok()) << vol.status().ToString();
  SceneSettings s = SmallScene();
  s.optimiser.coarse_views = 16;
  s.auto_search = vopt::core::AutoSearch::kNever;  // the history holds the explicit queries only
  ASSERT_TRUE(c->CreateScene("iron", s).ok());
  Push(*c, "iron", 3, *vol);

  vopt::client::BestViewRequest req;
  req.warm_start = false;
  req.include_views = false;
  auto best = c->BestView("iron", req);
  ASSERT_TRUE(best.ok()) << best.status().ToString();
  EXPECT_GT(best->noise_bits, 0.0);
  ASSERT_TRUE(best->margin_bits.has_value());
  // The answer is the best view the search evaluated (maximize): its lead
  // over the best view of another basin is not negative.
  EXPECT_GE(*best->margin_bits, 0.0);
  RawStub raw(server->address());
  {
    pb::BestViewRequest r;
    r.set_scene("iron");
    r.set_no_warm_start(true);
    r.set_omit_views(true);
    pb::BestViewResponse reply;
    grpc::ClientContext ctx;
    ASSERT_TRUE(raw.stub->BestView(&ctx, r, &reply).ok());
    EXPECT_GT(reply.noise_bits(), 0.0);
    EXPECT_TRUE(reply.has_margin_bits());
  }

  auto scene = c->GetScene("iron");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  ASSERT_FALSE(scene->history.empty());
  const vopt::client::StepResult& h = scene->history.back();
  EXPECT_EQ(h.step, 3);
  EXPECT_EQ(h.noise_bits, best->noise_bits);
  EXPECT_EQ(h.margin_bits, best->margin_bits);
  std::optional<vopt::client::SteeringPose> watched;
  auto st = c->WatchBestView(
      "iron",
      [&](const vopt::client::SteeringPose& p) {
        watched = p;
        return false;
      },
      /*send_latest=*/true);
  ASSERT_TRUE(watched.has_value()) << st.ToString();
  EXPECT_EQ(watched->noise_bits, best->noise_bits);
  EXPECT_EQ(watched->margin_bits, best->margin_bits);

  // No scan, one seed, four evaluations within ~10 degrees of it: no margin.
  vopt::client::BestViewRequest near = req;
  near.options.coarse_views = 0;
  near.options.max_evals = 4;
  near.seeds = {{0.4, 0.3}};
  auto local = c->BestView("iron", near);
  ASSERT_TRUE(local.ok()) << local.status().ToString();
  EXPECT_GE(local->noise_bits, 0.0);
  EXPECT_FALSE(local->margin_bits.has_value()) << *local->margin_bits;
  pb::GetSceneRequest greq;
  greq.set_name("iron");
  pb::Scene wire;
  grpc::ClientContext ctx;
  ASSERT_TRUE(raw.stub->GetScene(&ctx, greq, &wire).ok());
  ASSERT_GT(wire.history_size(), 0);
  EXPECT_FALSE(wire.history(wire.history_size() - 1).has_margin_bits());
}

TEST(ServiceTest, LimitsAndCodes) {
  ServerOptions o = LoopbackOptions();
  o.max_volume_bytes = 64 << 10;
  o.max_scenes = 2;
  auto server = StartServer(o);
  auto c = Connect(*server);

  // Unknown scenes.
  EXPECT_EQ(c->GetScene("nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(c->EvaluateView("nope", {0, 0}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(c->BestView("nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(c->DeleteScene("nope").code(), StatusCode::kNotFound);
  const Volume small = TestVolume(12);
  EXPECT_EQ(c->PushTimestep("nope", 0, small.data.data(), DataType::kF32, DimsOf(small)).status().code(),
            StatusCode::kNotFound);

  // Malformed requests name the field and the value.
  SceneSettings bad = SmallScene();
  bad.camera.width = -5;
  auto r = c->CreateScene("bad", bad);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("config.camera.width -5"), std::string::npos) << r.status().message();
  EXPECT_EQ(c->CreateScene("bad name!", SmallScene()).status().code(), StatusCode::kInvalidArgument);

  ASSERT_TRUE(c->CreateScene("a", SmallScene()).ok());
  // Before any timestep.
  EXPECT_EQ(c->EvaluateView("a", {0, 0}).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(c->RenderView("a", {0, 0}).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(c->MapViews("a", {}).status().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(c->CreateScene("b", SmallScene()).ok());
  EXPECT_EQ(c->CreateScene("c", SmallScene()).status().code(), StatusCode::kResourceExhausted);

  // Too big: refused from the header, nothing staged.
  const Volume big = TestVolume(40);
  auto p = c->PushTimestep("a", 1, big.data.data(), DataType::kF32, DimsOf(big));
  EXPECT_EQ(p.status().code(), StatusCode::kResourceExhausted) << p.status().ToString();
  EXPECT_NE(p.status().message().find("--max-volume-bytes"), std::string::npos);
  EXPECT_EQ(WaitForNoStaging(*c).staging_bytes, 0u);

  // NaN under REJECT.
  Volume nan = small;
  nan.data[5] = std::nanf("");
  auto pn = c->PushTimestep("a", 2, nan.data.data(), DataType::kF32, DimsOf(nan));
  EXPECT_EQ(pn.status().code(), StatusCode::kInvalidArgument) << pn.status().ToString();

  // Poses and view sets.
  Push(*c, "a", 3, small);
  EXPECT_EQ(c->EvaluateView("a", {std::nan(""), 0}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(c->EvaluateViews("a", {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(c->MapViews("a", {vopt::client::ViewSet::kGrid, 0, 3, 0}).status().code(), StatusCode::kInvalidArgument);
  vopt::client::BestViewRequest br;
  br.options.tol_deg = -1;
  EXPECT_EQ(c->BestView("a", br).status().code(), StatusCode::kInvalidArgument);
  br.options = {};
  br.options.max_evals = 0;  // set: refused, not taken for "the default"
  auto zero = c->BestView("a", br);
  EXPECT_EQ(zero.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(zero.status().message().find("max_evals 0"), std::string::npos) << zero.status().ToString();
  EXPECT_NE(zero.status().message().find("Nelder-Mead"), std::string::npos) << zero.status().ToString();
}

}  // namespace
