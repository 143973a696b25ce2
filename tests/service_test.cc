// Service tests over loopback TCP against the CPU engine (small volumes and
// images so they are quick).
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <future>
#include <fstream>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "vopt/client/client.h"
#include "vopt/engine/camera_terms.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/server/server.h"
#include "../server/src/auth.h"
#include "vopt/v1/view_optimiser.grpc.pb.h"
#include "vopt/wire/convert.h"
#include "vopt/engine/crc32c.h"
#include "service_fixtures.h"
#include "tls_certs.h"
#include "service_util.h"

namespace {

using namespace std::chrono_literals;
using vopt::testing::HeaderFor;
using vopt::testing::RawStub;
using vopt::testing::WaitForNoStaging;
using vopt::client::Client;
using vopt::client::ClientOptions;
using vopt::client::SceneSettings;
using vopt::engine::DataType;
using vopt::engine::Pose;
using vopt::engine::StatusCode;
using vopt::engine::Volume;
using vopt::server::Server;
using vopt::server::ServerOptions;
namespace pb = vopt::v1;

using vopt::testing::Connect;
using vopt::testing::DimsOf;
using vopt::testing::LoopbackOptions;
using vopt::testing::Push;
using vopt::testing::SmallScene;
using vopt::testing::StartServer;
using vopt::testing::TestVolume;
using vopt::testing::MakeTestCerts;
using vopt::testing::Slurp;
using vopt::testing::TestCerts;
using vopt::testing::TlsOptions;

// A raw stub for what the client library would never send.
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
  grpc::ClientContext ctx;
  pb::PushTimestepResponse resp;
  auto w = raw.stub->PushTimestep(&ctx, &resp);
  pb::PushTimestepRequest m;
  *m.mutable_header() = HeaderFor("crc", 2, a);
  m.mutable_header()->set_crc32c(m.header().crc32c() ^ 1u);
  ASSERT_TRUE(w->Write(m));
  m.Clear();
  m.set_chunk(a.data.data(), a.data.size() * 4);
  ASSERT_TRUE(w->Write(m));
  w->WritesDone();
  grpc::Status st = w->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DATA_LOSS);
  EXPECT_NE(st.error_message().find("checksum mismatch"), std::string::npos) << st.error_message();
  EXPECT_EQ(c->GetScene("crc")->current.step, 1);
  EXPECT_EQ(WaitForNoStaging(*c).staging_bytes, 0u);
  // CRC-32C check value.
  EXPECT_EQ(vopt::Crc32c("123456789", 9), 0xE3069283u);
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

// ---------------------------------------------------------------- options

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

TEST(ServiceTest, TokenEnforced) {
  ServerOptions o = LoopbackOptions();
  o.auth_token = "s3cret-token";
  auto server = StartServer(o);
  auto none = Connect(*server, "");
  auto wrong = Connect(*server, "s3cret-tokeX");
  auto right = Connect(*server, "s3cret-token");
  EXPECT_EQ(none->ListScenes().status().code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(wrong->ListScenes().status().code(), StatusCode::kUnauthenticated);
  const Volume v = TestVolume(12);
  EXPECT_EQ(none->PushTimestep("x", 0, v.data.data(), DataType::kF32, DimsOf(v)).status().code(),
            StatusCode::kUnauthenticated);
  EXPECT_EQ(none->WatchBestView("x", [](const auto&) { return false; }).code(), StatusCode::kUnauthenticated);
  ASSERT_TRUE(right->CreateScene("x", SmallScene()).ok());
  EXPECT_TRUE(right->ListScenes().ok());
  EXPECT_TRUE(none->CheckHealth().ok());  // probes need no token
}

// A health call with `token` (none when empty): Check's status and, OK, the
// serving status.
std::pair<grpc::Status, int> CheckHealthRaw(const Server& server, const std::string& token,
                                            const std::string& service = "") {
  auto stub = grpc::health::v1::Health::NewStub(grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  grpc::Status s = stub->Check(&ctx, req, &resp);
  return {s, static_cast<int>(resp.status())};
}

TEST(ServiceTest, HealthOpenByDefaultWithToken) {
  ServerOptions o = LoopbackOptions();
  o.auth_token = "s3cret-token";
  auto server = StartServer(o);
  const auto [status, serving] = CheckHealthRaw(*server, "");
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(serving, grpc::health::v1::HealthCheckResponse::SERVING);
  EXPECT_TRUE(CheckHealthRaw(*server, "", "vopt.v1.ViewOptimiser").first.ok());
}

TEST(ServiceTest, HealthBehindTokenWithoutOpenHealth) {
  ServerOptions o = LoopbackOptions();
  o.auth_token = "s3cret-token";
  o.open_health = false;
  auto server = StartServer(o);
  EXPECT_EQ(CheckHealthRaw(*server, "").first.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(CheckHealthRaw(*server, "wrong").first.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  auto [status, serving] = CheckHealthRaw(*server, "s3cret-token");
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(serving, grpc::health::v1::HealthCheckResponse::SERVING);
  EXPECT_TRUE(CheckHealthRaw(*server, "s3cret-token", "vopt.v1.ViewOptimiser").first.ok());
  EXPECT_EQ(CheckHealthRaw(*server, "s3cret-token", "no.Such").first.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_TRUE(Connect(*server, "s3cret-token")->CheckHealth().ok());  // the client library sends its token
  EXPECT_FALSE(Connect(*server, "")->CheckHealth().ok());

  // Watch: refused without the token; with it, SERVING then NOT_SERVING on
  // drain, then the stream ends.
  auto stub = grpc::health::v1::Health::NewStub(grpc::CreateChannel(server->address(), grpc::InsecureChannelCredentials()));
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 10s);
    auto w = stub->Watch(&ctx, req);
    EXPECT_FALSE(w->Read(&resp));
    EXPECT_EQ(w->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 20s);
  ctx.AddMetadata("authorization", "Bearer s3cret-token");
  auto w = stub->Watch(&ctx, req);
  ASSERT_TRUE(w->Read(&resp));
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  std::thread drain([&] { server->Drain(); });
  std::vector<int> seen;
  while (w->Read(&resp)) seen.push_back(resp.status());
  drain.join();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  EXPECT_NE(w->Finish().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);  // ended by the drain
}

TEST(ServiceTest, ControlBytesInNamesEscaped) {
  auto server = StartServer();
  auto c = Connect(*server);
  auto raw = [](const std::string& m) {
    return std::any_of(m.begin(), m.end(), [](char ch) {
      const auto u = static_cast<unsigned char>(ch);
      return u < 0x20 || u == 0x7f;
    });
  };
  for (const std::string name : {std::string("a\x1b[2Jb\r\x0b"), std::string(200, '\x1b')}) {
    auto created = c->CreateScene(name, SmallScene());
    ASSERT_FALSE(created.ok());
    EXPECT_EQ(created.status().code(), StatusCode::kInvalidArgument);
    EXPECT_FALSE(raw(created.status().message())) << created.status().message();
    EXPECT_NE(created.status().message().find("\\x1b"), std::string::npos) << created.status().message();
    auto got = c->GetScene(name);
    ASSERT_FALSE(got.ok());
    EXPECT_FALSE(raw(got.status().message())) << got.status().message();
  }
}

TEST(AuthTest, SameTokenAndBearer) {
  using vopt::server::SameToken;
  EXPECT_TRUE(SameToken("s3cret", "s3cret"));
  EXPECT_FALSE(SameToken("s3creX", "s3cret"));
  EXPECT_FALSE(SameToken("s3cre", "s3cret"));     // a prefix
  EXPECT_FALSE(SameToken("s3cret!", "s3cret"));   // longer
  EXPECT_FALSE(SameToken("", "s3cret"));
  EXPECT_FALSE(SameToken(std::string("s3cret\0", 7), "s3cret"));  // not cut at a NUL
  std::multimap<grpc::string_ref, grpc::string_ref> md;
  EXPECT_TRUE(vopt::server::CheckBearer(md, "").ok());  // no token configured
  EXPECT_EQ(vopt::server::CheckBearer(md, "s3cret").code(), StatusCode::kUnauthenticated);
  const std::string ok = "Bearer s3cret", no_scheme = "s3cret", wrong = "Bearer s3cre";
  md.emplace("authorization", no_scheme);
  EXPECT_EQ(vopt::server::CheckBearer(md, "s3cret").code(), StatusCode::kUnauthenticated);
  md.clear();
  md.emplace("authorization", wrong);
  const auto refused = vopt::server::CheckBearer(md, "s3cret");
  EXPECT_EQ(refused.code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(refused.message().find("s3cre"), std::string::npos);  // never echoed
  md.clear();
  md.emplace("authorization", ok);
  EXPECT_TRUE(vopt::server::CheckBearer(md, "s3cret").ok());
}

// ------------------------------------------------------------ --acl

// An ACL line granting `token` (hashed as the file holds it).
std::string AclLine(const std::string& token, const std::string& pattern, const std::string& actions) {
  return vopt::server::Sha256Hex(token) + " " + pattern + " " + actions + "\n";
}

ServerOptions AclOptions() {
  ServerOptions o = LoopbackOptions();
  o.acl_source = "test.acl";
  o.acl_text = "# runs: push and query, no delete\n" + AclLine("runner", "run-*", "push,query") +
               "\n" + AclLine("admin", "*", "all") +  // blank line and comments skipped
               AclLine("viewer", "other-1", "query") + AclLine("viewer", "run-2", "query  # a second grant");
  return o;
}

TEST(AclTest, Sha256Hex) {
  EXPECT_EQ(vopt::server::Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(vopt::server::Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(AclTest, PushQueryDeletePerScene) {
  auto server = StartServer(AclOptions());
  ASSERT_TRUE(server);
  auto runner = Connect(*server, "runner");
  auto admin = Connect(*server, "admin");
  auto viewer = Connect(*server, "viewer");
  const Volume v = TestVolume(12);

  // run-*: create, push, query, update; never delete.
  ASSERT_TRUE(runner->CreateScene("run-1", SmallScene()).ok());
  Push(*runner, "run-1", 0, v);
  EXPECT_TRUE(runner->EvaluateView("run-1", {30, 20}).ok());
  EXPECT_TRUE(runner->GetScene("run-1").ok());
  EXPECT_TRUE(runner->UpdateScene("run-1", SmallScene()).ok());
  const auto no_delete = runner->DeleteScene("run-1");
  EXPECT_EQ(no_delete.code(), StatusCode::kPermissionDenied) << no_delete.ToString();
  EXPECT_NE(no_delete.message().find("delete scene 'run-1'"), std::string::npos) << no_delete.message();
  EXPECT_EQ(no_delete.message().find("runner"), std::string::npos);  // never the token

  // other-1: the admin makes it; the runner may do nothing there.
  ASSERT_TRUE(admin->CreateScene("other-1", SmallScene()).ok());
  Push(*admin, "other-1", 0, v);
  const auto no_create = runner->CreateScene("other-2", SmallScene());
  EXPECT_EQ(no_create.status().code(), StatusCode::kPermissionDenied);
  EXPECT_NE(no_create.status().message().find("push scene 'other-2'"), std::string::npos) << no_create.status().message();
  const auto no_push = runner->PushTimestep("other-1", 1, v.data.data(), DataType::kF32, DimsOf(v));
  EXPECT_EQ(no_push.status().code(), StatusCode::kPermissionDenied) << no_push.status().ToString();
  EXPECT_NE(no_push.status().message().find("push scene 'other-1'"), std::string::npos);
  const auto no_query = runner->EvaluateView("other-1", {30, 20});
  EXPECT_EQ(no_query.status().code(), StatusCode::kPermissionDenied);
  EXPECT_NE(no_query.status().message().find("query scene 'other-1'"), std::string::npos) << no_query.status().message();
  EXPECT_EQ(runner->GetScene("other-1").status().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(runner->BestView("other-1").status().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(runner->RenderView("other-1", {30, 20}).status().code(), StatusCode::kPermissionDenied);
  {  // on a thread: were it let in, the watch would wait for a pose
    auto watch = std::async(std::launch::async, [&] {
      return runner->WatchBestView("other-1", [](const auto&) { return false; });
    });
    if (watch.wait_for(10s) == std::future_status::ready) {
      EXPECT_EQ(watch.get().code(), StatusCode::kPermissionDenied);
    } else {
      ADD_FAILURE() << "WatchBestView on other-1 was let in";
      server->Drain();  // ends the watch
    }
  }
  // Denied before the scene is looked up: no telling whether it exists.
  EXPECT_EQ(runner->DeleteScene("no-such").code(), StatusCode::kPermissionDenied);

  // Query only: no push, no update.
  EXPECT_TRUE(viewer->EvaluateView("other-1", {30, 20}).ok());
  EXPECT_EQ(viewer->PushTimestep("other-1", 2, v.data.data(), DataType::kF32, DimsOf(v)).status().code(),
            StatusCode::kPermissionDenied);
  EXPECT_EQ(viewer->UpdateScene("other-1", SmallScene()).status().code(), StatusCode::kPermissionDenied);

  // ListScenes: only the scenes the token may query.
  auto names = [](Client& c) {
    std::vector<std::string> out;
    auto list = c.ListScenes();
    EXPECT_TRUE(list.ok()) << list.status().ToString();
    if (list.ok()) {
      for (const auto& s : *list) out.push_back(s.name);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(names(*runner), std::vector<std::string>{"run-1"});
  EXPECT_EQ(names(*viewer), std::vector<std::string>{"other-1"});
  EXPECT_EQ(names(*admin), (std::vector<std::string>{"other-1", "run-1"}));
  EXPECT_TRUE(runner->GetStats().ok());  // server-wide: any known token

  // `*` with all: delete anything.
  EXPECT_TRUE(admin->DeleteScene("run-1").ok());
  EXPECT_TRUE(admin->DeleteScene("other-1").ok());
}

TEST(AclTest, UnknownTokenUnauthenticated) {
  ServerOptions o = AclOptions();
  o.open_health = false;
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  for (const std::string& token : std::vector<std::string>{"", "runneR", "runner2", "unner", vopt::server::Sha256Hex("runner")}) {
    auto c = Connect(*server, token);
    EXPECT_EQ(c->ListScenes().status().code(), StatusCode::kUnauthenticated) << token;
    EXPECT_EQ(c->CreateScene("run-9", SmallScene()).status().code(), StatusCode::kUnauthenticated) << token;
    EXPECT_EQ(CheckHealthRaw(*server, token).first.error_code(), grpc::StatusCode::UNAUTHENTICATED) << token;
  }
  // The hash in the file is not itself a token (asserted above); any ACL
  // token passes health behind the token.
  EXPECT_TRUE(CheckHealthRaw(*server, "viewer").first.ok());
}

TEST(AclTest, BadLinesRefusedWithTheLineNumber) {
  const std::string good = AclLine("t", "*", "all");
  const std::string hash = vopt::server::Sha256Hex("t");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {good + "\n" + hash + " run-*\n", "test.acl:3: expected 3 fields"},
      {good + "plain-token-here run-* push\n", "test.acl:2: first field is not a SHA-256"},
      {hash.substr(1) + " run-* push\n", "test.acl:1: first field is not a SHA-256"},
      {hash.substr(0, 63) + "g run-* push\n", "test.acl:1: first field is not a SHA-256"},
      {"# c\n" + hash + " r*n push\n", "test.acl:2: scene pattern 'r*n' invalid"},
      {hash + " bad/name query\n", "test.acl:1: scene pattern 'bad/name' invalid"},
      {hash + " run-* push,write\n", "test.acl:1: action 'write' unknown"},
      {hash + " run-* push,\n", "test.acl:1: action '' unknown"},
      {"# only comments\n\n", "test.acl: no grants"},
  };
  for (const auto& [text, want] : cases) {
    auto acl = vopt::server::Acl::Parse(text, "test.acl");
    ASSERT_FALSE(acl.ok()) << text;
    EXPECT_EQ(acl.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(acl.status().message().find(want), std::string::npos) << acl.status().message();
    EXPECT_EQ(acl.status().message().find("plain-token-here"), std::string::npos);  // never quoted
  }
  // The server refuses to start on one, and with a token file too.
  ServerOptions o = LoopbackOptions();
  o.acl_source = "test.acl";
  o.acl_text = good + hash + " run-* push,write\n";
  auto s = Server::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("test.acl:2: action 'write' unknown"), std::string::npos) << s.status().ToString();
  o.acl_text = good;
  o.auth_token = "t";
  s = Server::Start(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--acl and --auth-token-file"), std::string::npos) << s.status().ToString();
  // Upper-case hex is the same hash.
  std::string upper = hash;
  std::transform(upper.begin(), upper.end(), upper.begin(), [](unsigned char ch) { return std::toupper(ch); });
  auto acl = vopt::server::Acl::Parse(upper + " * query\n", "test.acl");
  ASSERT_TRUE(acl.ok()) << acl.status().ToString();
  ASSERT_NE((*acl)->Find("t"), nullptr);
  EXPECT_TRUE((*acl)->Find("t")->May("anything", vopt::server::kAclQuery));
  EXPECT_FALSE((*acl)->Find("t")->May("anything", vopt::server::kAclPush));
  EXPECT_EQ((*acl)->Find("u"), nullptr);
}

TEST(ServiceTest, AsyncPusherDropOldestAndBlock) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("async", s).ok());
  const Volume v = TestVolume(20);
  {
    std::atomic<int> done{0};
    vopt::client::AsyncPusher pusher(c.get(), "async", 1, vopt::client::AsyncPusher::Policy::kDropOldest,
                                     [&](const vopt::client::AsyncPusher::Result& r) {
                                       EXPECT_TRUE(r.status.ok()) << r.status.ToString();
                                       ++done;
                                     });
    for (int step = 0; step < 8; ++step) ASSERT_TRUE(pusher.Push(step, v.data.data(), DataType::kF32, DimsOf(v)).ok());
    pusher.Flush();
    const auto k = pusher.counters();
    EXPECT_EQ(k.queued, 8u);
    EXPECT_EQ(k.pushed + k.dropped, 8u);
    EXPECT_EQ(k.failed, 0u);
    EXPECT_EQ(done.load(), static_cast<int>(k.pushed));
  }
  EXPECT_EQ(c->GetScene("async")->current.step, 7);  // the newest always lands
  {
    vopt::client::AsyncPusher pusher(c.get(), "async", 1, vopt::client::AsyncPusher::Policy::kBlock);
    for (int step = 10; step < 14; ++step) ASSERT_TRUE(pusher.Push(step, v.data.data(), DataType::kF32, DimsOf(v)).ok());
    pusher.Flush();
    EXPECT_EQ(pusher.counters().pushed, 4u);
    EXPECT_EQ(pusher.counters().dropped, 0u);
  }
  EXPECT_EQ(c->GetScene("async")->current.step, 13);
}

// A client of `server` over TLS trusting `certs`' ca; presenting
// `client_cert` (NAME.pem/NAME.key) unless empty.
std::unique_ptr<Client> ConnectTls(const Server& server, const TestCerts& certs, const std::string& client_cert,
                                   std::chrono::milliseconds deadline = 10s) {
  ClientOptions co;
  co.address = server.address();
  co.tls_root_cert_file = certs.Pem("ca");
  if (!client_cert.empty()) {
    co.tls_cert_file = certs.Pem(client_cert);
    co.tls_key_file = certs.Key(client_cert);
  }
  co.deadline = deadline;
  auto c = Client::Connect(co);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(c).value() : nullptr;
}

TEST(ServiceTest, Tls) {
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  auto server = StartServer(TlsOptions(*certs));
  ASSERT_TRUE(server);
  auto secure = ConnectTls(*server, *certs, "");
  EXPECT_TRUE(secure->ListScenes().ok()) << secure->ListScenes().status().ToString();
  auto with_cert = ConnectTls(*server, *certs, "client");  // not asked for, not in the way
  EXPECT_TRUE(with_cert->ListScenes().ok()) << with_cert->ListScenes().status().ToString();
  ClientOptions co;
  co.address = server->address();
  co.deadline = 2s;
  auto plain = std::move(Client::Connect(co)).value();
  EXPECT_FALSE(plain->ListScenes().ok());  // plaintext against TLS
  server->Drain();
}

TEST(ServiceTest, MutualTls) {
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  ServerOptions o = TlsOptions(*certs);
  o.tls_client_ca_pem = Slurp(certs->Pem("ca"));
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  auto good = ConnectTls(*server, *certs, "client");
  auto listed = good->ListScenes();
  EXPECT_TRUE(listed.ok()) << listed.status().ToString();
  EXPECT_TRUE(good->CheckHealth().ok());
  // No certificate, and one from another CA: the handshake fails.
  auto none = ConnectTls(*server, *certs, "", 3s);
  EXPECT_EQ(none->ListScenes().status().code(), StatusCode::kUnavailable);
  EXPECT_FALSE(none->CheckHealth().ok());
  auto other = ConnectTls(*server, *certs, "other-client", 3s);
  EXPECT_EQ(other->ListScenes().status().code(), StatusCode::kUnavailable);
  // A self-signed server-side certificate presented as a client's.
  auto self = ConnectTls(*server, *certs, "other-ca", 3s);
  EXPECT_EQ(self->ListScenes().status().code(), StatusCode::kUnavailable);
  EXPECT_TRUE(good->ListScenes().ok());  // refusals leave the server serving
  server->Drain();
}

TEST(ServiceTest, MutualTlsNeedsTls) {
  ServerOptions o = LoopbackOptions();
  o.tls_client_ca_pem = "-----BEGIN CERTIFICATE-----\n";
  auto server = Server::Start(o);
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(server.status().message().find("--tls-client-ca"), std::string::npos) << server.status().ToString();
}

TEST(ServiceTest, ClientCertificateOptionsChecked) {
  ClientOptions co;
  co.address = "127.0.0.1:1";
  co.tls_cert_file = "/nonexistent/client.pem";
  co.tls_key_file = "/nonexistent/client.key";
  auto no_tls = Client::Connect(co);  // a client certificate without TLS
  ASSERT_FALSE(no_tls.ok());
  EXPECT_NE(no_tls.status().message().find("--tls-ca"), std::string::npos) << no_tls.status().ToString();
  auto certs = MakeTestCerts();
  if (!certs) GTEST_SKIP() << "openssl not available";
  co.tls_root_cert_file = certs->Pem("ca");
  co.tls_key_file.clear();
  auto half = Client::Connect(co);
  ASSERT_FALSE(half.ok());
  EXPECT_NE(half.status().message().find("--tls-key"), std::string::npos) << half.status().ToString();
  co.tls_key_file = certs->Key("client");
  auto unreadable = Client::Connect(co);
  ASSERT_FALSE(unreadable.ok());
  EXPECT_NE(unreadable.status().message().find("/nonexistent/client.pem"), std::string::npos);
}

TEST(ServiceTest, UnixSocket) {
  ServerOptions o = LoopbackOptions();
  const std::string path = (std::filesystem::temp_directory_path() / ("vopt_test_" + std::to_string(::getpid()) + ".sock")).string();
  o.listen = "unix:" + path;
  auto server = StartServer(o);
  ASSERT_TRUE(server);
  EXPECT_EQ(server->address(), "unix:" + path);
  auto c = Connect(*server);
  EXPECT_TRUE(c->ListScenes().ok());
  server->Drain();
  std::filesystem::remove(path);
}

}  // namespace

// Review finding 1: a stream cancelled after its first message must not leave
// the executor task touching the freed call (an ASan build aborted on the
// 2nd-3rd cancel). Cancels each stream kind 20 times, then the server must
// still answer.
TEST(ServiceTest, CancelledStreamsAfterFirstMessageLeaveTheServerWhole) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  s.camera.width = s.camera.height = 64;
  ASSERT_TRUE(c->CreateScene("cx", s).ok());
  Push(*c, "cx", 1, TestVolume(24));
  RawStub raw(server->address());
  int best_first = 0, map_first = 0;
  for (int i = 0; i < 20; ++i) {
    {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + 30s);
      pb::BestViewRequest req;
      req.set_scene("cx");
      req.mutable_optimiser()->mutable_max_evals()->set_value(400);
      req.mutable_optimiser()->mutable_tol_deg()->set_value(1e-6);
      req.mutable_optimiser()->mutable_coarse_views()->set_value(64);
      auto reader = raw.stub->BestViewStream(&ctx, req);
      pb::BestViewEvent e;
      if (reader->Read(&e)) ++best_first;
      ctx.TryCancel();
      while (reader->Read(&e)) {
      }
      reader->Finish();
    }
    {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + 30s);
      pb::MapViewsRequest req;
      req.set_scene("cx");
      req.mutable_grid()->set_n_theta(60);
      req.mutable_grid()->set_n_phi(60);
      auto reader = raw.stub->MapViewsStream(&ctx, req);
      pb::MapViewsEvent e;
      if (reader->Read(&e)) ++map_first;
      ctx.TryCancel();
      while (reader->Read(&e)) {
      }
      reader->Finish();
    }
  }
  EXPECT_GE(best_first, 15);
  EXPECT_GE(map_first, 15);
  // Still answering, from a fresh connection too.
  EXPECT_TRUE(c->EvaluateView("cx", {0.3, 0.2}).ok());
  auto c2 = Connect(*server);
  EXPECT_TRUE(c2->EvaluateView("cx", {0.1, 0.4}).ok());
  EXPECT_TRUE(c2->GetStats().ok());
}

// Review finding 2: a render past its deadline ran on and held the one engine
// thread (the next EvaluateView waited 207 s). The render must stop soon
// after its deadline and give the engine back.
TEST(ServiceTest, RenderPastItsDeadlineGivesTheEngineBack) {
  auto server = StartServer();
  auto c = Connect(*server);
  SceneSettings s = SmallScene();
  s.auto_search = vopt::core::AutoSearch::kNever;
  ASSERT_TRUE(c->CreateScene("rd", s).ok());
  Push(*c, "rd", 1, TestVolume(24));
  RawStub raw(server->address());
  grpc::ClientContext ctx;
  const auto deadline = std::chrono::system_clock::now() + 300ms;
  ctx.set_deadline(deadline);
  pb::RenderViewRequest req;
  req.set_scene("rd");
  req.mutable_pose()->set_theta(0.4);
  req.mutable_pose()->set_phi(0.3);
  req.set_width(8192);  // tens of seconds on two CPU threads
  req.set_height(8192);
  pb::RenderViewResponse resp;
  const grpc::Status st = raw.stub->RenderView(&ctx, req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << st.error_message();
  ClientOptions co;
  co.address = server->address();
  co.deadline = 1s;  // counted from the render's deadline below
  auto quick = std::move(Client::Connect(co)).value();
  auto r = quick->EvaluateView("rd", {0.1, 0.2});
  const auto answered = std::chrono::system_clock::now();
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(answered - deadline, 1s);
  // The server's own account: the render ended as DEADLINE_EXCEEDED.
  grpc::ClientContext ctx2;
  pb::RenderViewRequest small = req;
  small.set_width(16);
  small.set_height(16);
  pb::RenderViewResponse resp2;
  EXPECT_TRUE(raw.stub->RenderView(&ctx2, small, &resp2).ok());
}

namespace {
// The status of a push that sends only header h.
grpc::Status PushHeaderOnly(const Server& server, const pb::TimestepHeader& h) {
  RawStub raw(server.address());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  pb::PushTimestepResponse resp;
  auto w = raw.stub->PushTimestep(&ctx, &resp);
  pb::PushTimestepRequest m;
  *m.mutable_header() = h;
  w->Write(m);
  w->WritesDone();
  return w->Finish();
}
}  // namespace

// Review finding 4: dims 2^30 x 2^30 x 4 said "(0 bytes as float)" (the
// product wrapped at 2^64).
TEST(ServiceTest, HugeDimsNameTheRealSize) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("big", SmallScene()).ok());
  pb::TimestepHeader h;
  h.set_scene("big");
  h.set_step(1);
  h.set_nx(1 << 30);
  h.set_ny(1 << 30);
  h.set_nz(4);
  h.set_dtype(pb::DATA_TYPE_U8);
  h.set_total_bytes(uint64_t{1} << 62);
  grpc::Status st = PushHeaderOnly(*server, h);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_EQ(st.error_message().find("(0 bytes"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("18446744073709551616 bytes as float"), std::string::npos) << st.error_message();
  EXPECT_EQ(st.error_message().find('\n'), std::string::npos);
  // f32: the size itself is past 2^64, so total_bytes can never match.
  h.set_dtype(pb::DATA_TYPE_F32);
  st = PushHeaderOnly(*server, h);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("needs 18446744073709551616 bytes"), std::string::npos) << st.error_message();
}

// Review finding 3: a second server on the same port started (gRPC's
// SO_REUSEPORT) and took half the new connections.
TEST(ServiceTest, SecondServerOnTheSamePortIsRefused) {
  auto first = StartServer();
  ASSERT_NE(first, nullptr);
  ServerOptions o = LoopbackOptions();
  o.listen = first->address();
  auto second = Server::Start(o);
  ASSERT_FALSE(second.ok()) << "a second server started on " << first->address();
  EXPECT_EQ(second.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(second.status().message().find("'" + first->address() + "'"), std::string::npos)
      << second.status().message();
  EXPECT_EQ(second.status().message().find('\n'), std::string::npos);
  auto c = Connect(*first);  // the first still serves
  EXPECT_TRUE(c->ListScenes().ok());
}

// Review finding 5: f64 +-1e308 was refused as "-inf" (the cast to float
// overflowed); the refusal names the value and float's range.
TEST(ServiceTest, F64BeyondFloatRangeIsNamed) {
  auto server = StartServer();
  auto c = Connect(*server);
  ASSERT_TRUE(c->CreateScene("f64", SmallScene()).ok());
  const Volume v = TestVolume(8);
  for (double bad : {1e308, -1e308, 3.5e38}) {
    std::vector<double> d(v.data.begin(), v.data.end());
    d[3 + v.nx * (2 + v.ny * static_cast<size_t>(1))] = bad;  // node (3,2,1)
    auto r = c->PushTimestep("f64", 1, d.data(), DataType::kF64, DimsOf(v));
    ASSERT_FALSE(r.ok());
    const std::string m = r.status().message();
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << m;
    EXPECT_EQ(m.find("inf"), std::string::npos) << m;
    EXPECT_NE(m.find("node (3,2,1)"), std::string::npos) << m;
    char want[64];
    std::snprintf(want, sizeof want, "is %.17g", bad);
    EXPECT_NE(m.find(want), std::string::npos) << m;
    EXPECT_NE(m.find("exceeds float's range"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  // In range: accepted.
  std::vector<double> d(v.data.begin(), v.data.end());
  d[0] = 3.0e38;
  EXPECT_TRUE(c->PushTimestep("f64", 2, d.data(), DataType::kF64, DimsOf(v)).ok());
}
