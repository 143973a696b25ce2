// `mpirun -n 4 vopt-server --mpi` (docs/service.md "MPI service"), run as a
// child process: the shared volumes (data/) split 2 x 2 x 1, each brick
// pushed to its own rank's address, give the pose and MI of a plain CPU
// server on the whole volume, bit for bit; a step missing a brick is not
// served until it comes; an overlapping brick is refused naming the rank,
// the box and the grid, and loses nothing accepted; ranks > 0 refuse every
// other call, naming rank 0.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <future>
#include <thread>

#include "mpi/mpi_test_util.h"
#include "server_process.h"
#include "status_matchers.h"
#include "test_util.h"
#include "vopt/core/scene_settings.h"
#include "vopt/client/c_api.h"
#include "vopt/client/client.h"
#include "vopt/engine/io.h"
#include "vopt/server/server.h"

namespace vopt::testing {
namespace {

using client::BrickPlacement;
using client::Client;
constexpr int kRanks = 4;

::testing::AssertionResult Has(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

client::SceneSettings Settings() {
  client::SceneSettings s;
  const engine::ViewConfig small = SmallConfig(32, 32);
  s.camera = small.camera;
  s.metric.value_bins = small.metric.value_bins;
  s.metric.colour_levels = small.metric.colour_levels;
  const engine::OptimiserOptions o = SmallSearch();
  s.optimiser.coarse_views = o.coarse_views;
  s.optimiser.plane_views = o.plane_views;
  s.optimiser.starts = o.starts;
  s.optimiser.max_evals = o.max_evals;
  s.optimiser.evals_per_start = o.evals_per_start;
  s.optimiser.polish_evals = o.polish_evals;
  s.auto_search = core::AutoSearch::kNever;
  return s;
}

std::unique_ptr<Client> Connect(const std::string& address) {
  auto c = Client::Connect({.address = address});
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? std::move(c).value() : nullptr;
}

// Rank 0 among the descendants of `pid` (an mpirun): OpenMPI sets
// OMPI_COMM_WORLD_RANK in each rank's environment. -1 when not found.
pid_t RankZero(pid_t pid) {
  std::vector<pid_t> pending = {pid};
  while (!pending.empty()) {
    const pid_t p = pending.back();
    pending.pop_back();
    std::ifstream children("/proc/" + std::to_string(p) + "/task/" + std::to_string(p) + "/children");
    for (pid_t c; children >> c;) pending.push_back(c);
    if (p == pid) continue;
    std::ifstream env("/proc/" + std::to_string(p) + "/environ", std::ios::binary);
    for (std::string var; std::getline(env, var, '\0');) {
      if (var == "OMPI_COMM_WORLD_RANK=0") return p;
    }
  }
  return -1;
}

// The 4-rank MPI service and a plain CPU server, shared by the tests.
class MpiService : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // mpirun's environment as the other MPI tests have it (root in CI,
    // yielding ranks, no cross-memory attach).
    std::string env = VOPT_MPI_TEST_ENV;
    for (size_t at = 0; at < env.size();) {
      const size_t end = std::min(env.find(',', at), env.size());
      const std::string kv = env.substr(at, end - at);
      const size_t eq = kv.find('=');
      setenv(kv.substr(0, eq).c_str(), kv.substr(eq + 1).c_str(), 0);
      at = end + 1;
    }
    const std::string dir = ::testing::TempDir();
    port_file_ = dir + "vopt_mpi_server_ports";
    log_ = dir + "vopt_mpi_server.log";
    std::remove(port_file_.c_str());
    std::remove(log_.c_str());
    mpirun_ = new ServerProcess();
    std::string error;
    ASSERT_TRUE(mpirun_->Start(VOPT_MPIEXEC, {"-n", std::to_string(kRanks), "--oversubscribe", VOPT_SERVER_PATH,
                                              "--mpi", "--listen", "127.0.0.1:0", "--port-file", port_file_},
                               log_, &error))
        << error;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (addresses_.size() < kRanks && std::chrono::steady_clock::now() < until && !mpirun_->Exited()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling the file: no event to wait on
      std::ifstream in(port_file_);
      std::vector<std::string> lines;
      for (std::string l; std::getline(in, l);) lines.push_back(l);
      if (lines.size() == kRanks) addresses_ = lines;
    }
    ASSERT_EQ(addresses_.size(), kRanks) << LogTail(log_);
    server::ServerOptions o;
    o.listen = "127.0.0.1:0";
    o.engine = engine::EngineKind::kCpu;
    auto plain = server::Server::Start(o);
    ASSERT_TRUE(plain.ok()) << plain.status().ToString();
    plain_ = std::move(plain).value().release();
  }
  static void TearDownTestSuite() {
    if (mpirun_ != nullptr) {
      // SIGTERM to rank 0: it drains, then stops the others, and every rank
      // exits 0 (a signal to mpirun itself makes OpenMPI's mpirun exit 1).
      const pid_t zero = RankZero(mpirun_->pid());
      EXPECT_GT(zero, 0) << "rank 0 not found under mpirun";
      ::kill(zero > 0 ? zero : mpirun_->pid(), SIGTERM);
      for (int i = 0; i < 1000 && !mpirun_->Exited(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      EXPECT_TRUE(mpirun_->Exited()) << "vopt-server --mpi did not stop within 10 s";
      EXPECT_EQ(mpirun_->exit_status(), 0) << LogTail(log_);
      const std::string log = LogTail(log_, 1 << 20);
      int clean = 0;
      for (size_t at = 0; (at = log.find("event=stopped clean=true", at)) != std::string::npos; ++at) ++clean;
      EXPECT_EQ(clean, kRanks) << "every rank drains and stops cleanly";
      delete mpirun_;  // SIGKILL if still running
    }
    delete plain_;
  }
  void TearDown() override {
    if (HasFailure()) std::fprintf(stderr, "vopt-server --mpi log:\n%s\n", LogTail(log_).c_str());
  }

  // Each rank's brick of `v` (2 x 2 x 1), pushed to its own rank.
  static std::vector<engine::mpi::Box> Boxes(const engine::Volume& v) {
    return *engine::mpi::EvenDecomposition(GridOf(v), 2, 2, 1);
  }
  // The brick's nodes are v's inside b, or `nodes` when given (a box
  // outside v has none to take).
  static engine::StatusOr<client::PushResult> PushBrick(const std::string& scene, int64_t step,
                                                        const engine::Volume& v, const engine::mpi::Box& b, int rank,
                                                        const std::vector<float>* nodes = nullptr) {
    auto c = Connect(addresses_[rank]);
    if (!c) return engine::Unavailable("no client");
    const std::vector<float> mine = nodes ? *nodes : OwnedNodes(v, b);
    return c->PushBrick(scene, step, mine.data(), engine::DataType::kF32, {b.nx, b.ny, b.nz},
                        BrickPlacement{b.x0, b.y0, b.z0, {v.nx, v.ny, v.nz}}, {v.sx, v.sy, v.sz});
  }
  // Pushes of the given ranks' bricks, each on a thread of its own (a push
  // returns once its step landed).
  static std::vector<std::future<engine::StatusOr<client::PushResult>>> PushAsync(const std::string& scene,
                                                                                 int64_t step, const engine::Volume& v,
                                                                                 std::vector<int> ranks) {
    std::vector<std::future<engine::StatusOr<client::PushResult>>> out;
    const auto boxes = Boxes(v);
    for (int r : ranks) out.push_back(std::async(std::launch::async, [=] { return PushBrick(scene, step, v, boxes[r], r); }));
    return out;
  }

  static inline ServerProcess* mpirun_ = nullptr;
  static inline server::Server* plain_ = nullptr;
  static inline std::string port_file_, log_;
  static inline std::vector<std::string> addresses_;
};

TEST_F(MpiService, BricksGiveThePlainServersPoseOnTheSharedVolumes) {
  auto leader = Connect(addresses_[0]);
  auto plain = Connect(plain_->address());
  ASSERT_TRUE(leader && plain);
  for (const char* file : {"hydrogen.nrrd", "ironprot.nrrd", "neghip.nrrd"}) {
    SCOPED_TRACE(file);
    ASSERT_OK_AND_ASSIGN(engine::Volume v, engine::ReadVolume(DataPath(file)));
    const std::string scene = std::string("eq-") + std::string(file).substr(0, std::string(file).find('.'));
    ASSERT_OK(leader->CreateScene(scene, Settings()).status());
    ASSERT_OK(plain->CreateScene(scene, Settings()).status());
    for (auto& f : PushAsync(scene, 1, v, {0, 1, 2, 3})) {
      ASSERT_OK_AND_ASSIGN(client::PushResult r, f.get());
      EXPECT_EQ(r.timestep.step, 1);
      EXPECT_EQ(r.timestep.dims.nx, v.nx);
      EXPECT_EQ(r.timestep.dims.nz, v.nz);
    }
    ASSERT_OK(plain->PushTimestep(scene, 1, v.data.data(), engine::DataType::kF32, {v.nx, v.ny, v.nz},
                                  {v.sx, v.sy, v.sz})
                  .status());
    client::BestViewRequest req;
    req.warm_start = false;
    ASSERT_OK_AND_ASSIGN(client::BestViewResult want, plain->BestView(scene, req));
    ASSERT_OK_AND_ASSIGN(client::BestViewResult got, leader->BestView(scene, req));
    EXPECT_EQ(got.info.step, 1);
    EXPECT_TRUE(SameBits(want.pose.theta, got.pose.theta)) << want.pose.theta << " vs " << got.pose.theta;
    EXPECT_TRUE(SameBits(want.pose.phi, got.pose.phi)) << want.pose.phi << " vs " << got.pose.phi;
    EXPECT_TRUE(SameBits(want.best.mi.mi_bits, got.best.mi.mi_bits));
    EXPECT_EQ(want.evaluations, got.evaluations);
    const engine::Pose pose{0.4, -0.3};
    ASSERT_OK_AND_ASSIGN(engine::ViewResult we, plain->EvaluateView(scene, pose));
    ASSERT_OK_AND_ASSIGN(engine::ViewResult ge, leader->EvaluateView(scene, pose));
    EXPECT_TRUE(SameBits(we.mi.mi_bits, ge.mi.mi_bits));
    EXPECT_EQ(we.mi.samples, ge.mi.samples);
    EXPECT_TRUE(Has(got.info.engine, "mpi (4 ranks"));
  }
}

TEST_F(MpiService, AWholeVolumePushedToRankZeroIsSpreadOverTheRanks) {
  auto leader = Connect(addresses_[0]);
  auto plain = Connect(plain_->address());
  ASSERT_TRUE(leader && plain);
  ASSERT_OK_AND_ASSIGN(engine::Volume v, engine::ReadVolume(DataPath("neghip.nrrd")));
  for (Client* c : {leader.get(), plain.get()}) {
    ASSERT_OK(c->CreateScene("whole", Settings()).status());
    ASSERT_OK(c->PushTimestep("whole", 7, v.data.data(), engine::DataType::kF32, {v.nx, v.ny, v.nz},
                              {v.sx, v.sy, v.sz})
                  .status());
  }
  const std::vector<engine::Pose> poses = {{0.4, -0.3}, {-2.0, 1.1}, {3.0, 0.0}};
  client::CallInfo info;
  ASSERT_OK_AND_ASSIGN(auto want, plain->EvaluateViews("whole", poses));
  ASSERT_OK_AND_ASSIGN(auto got, leader->EvaluateViews("whole", poses, &info));
  EXPECT_EQ(info.step, 7);
  ASSERT_EQ(want.size(), got.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_TRUE(SameBits(want[i].mi.mi_bits, got[i].mi.mi_bits)) << i;
}

// The C API's vopt_push_brick: the four bricks land as the C++ client's do.
TEST_F(MpiService, TheCApiPushesBricks) {
  auto leader = Connect(addresses_[0]);
  ASSERT_TRUE(leader);
  ASSERT_OK_AND_ASSIGN(engine::Volume v, engine::ReadVolume(DataPath("ironprot.nrrd")));
  ASSERT_OK(leader->CreateScene("c-api", Settings()).status());
  const auto boxes = Boxes(v);
  std::vector<std::future<int>> pushes;
  for (int r = 0; r < kRanks; ++r) {
    pushes.push_back(std::async(std::launch::async, [&, r] {
      vopt_client* c = vopt_connect(addresses_[r].c_str(), nullptr);
      if (c == nullptr) return -1;
      const auto& b = boxes[r];
      const std::vector<float> mine = OwnedNodes(v, b);
      const int rc = vopt_push_brick(c, "c-api", 3, mine.data(), VOPT_F32, b.nx, b.ny, b.nz, b.x0, b.y0, b.z0,
                                     v.nx, v.ny, v.nz, v.sx, v.sy, v.sz, 0, 0, 0);
      vopt_close(c);
      return rc;
    }));
  }
  for (auto& f : pushes) EXPECT_EQ(f.get(), 0);
  client::CallInfo info;
  ASSERT_OK(leader->EvaluateViews("c-api", {{0.1, 0.2}}, &info).status());
  EXPECT_EQ(info.step, 3);
}

TEST_F(MpiService, AStepMissingABrickIsNotServedUntilItComes) {
  auto leader = Connect(addresses_[0]);
  ASSERT_TRUE(leader);
  ASSERT_OK_AND_ASSIGN(engine::Volume v, engine::ReadVolume(DataPath("hydrogen.nrrd")));
  ASSERT_OK(leader->CreateScene("missing", Settings()).status());
  for (auto& f : PushAsync("missing", 1, v, {0, 1, 2, 3})) ASSERT_OK(f.get().status());
  auto three = PushAsync("missing", 2, v, {0, 1, 2});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // several polls: the three are staged
  for (auto& f : three) EXPECT_EQ(f.wait_for(std::chrono::seconds(0)), std::future_status::timeout);
  engine::Pose pose{0.2, 0.1};
  client::CallInfo info;
  ASSERT_OK(leader->EvaluateViews("missing", {pose}, &info).status());
  EXPECT_EQ(info.step, 1) << "step 2 lacks rank 3's brick";
  auto last = PushAsync("missing", 2, v, {3});
  for (auto* group : {&three, &last}) {
    for (auto& f : *group) {
      ASSERT_OK_AND_ASSIGN(client::PushResult r, f.get());
      EXPECT_EQ(r.timestep.step, 2);
    }
  }
  ASSERT_OK(leader->EvaluateViews("missing", {pose}, &info).status());
  EXPECT_EQ(info.step, 2);
}

TEST_F(MpiService, AnOverlappingBrickIsRefusedNamingTheRankAndBoxAndLosesNothing) {
  auto leader = Connect(addresses_[0]);
  ASSERT_TRUE(leader);
  ASSERT_OK_AND_ASSIGN(engine::Volume v, engine::ReadVolume(DataPath("hydrogen.nrrd")));
  ASSERT_OK(leader->CreateScene("overlap", Settings()).status());
  const auto boxes = Boxes(v);
  auto first = PushAsync("overlap", 1, v, {0});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // rank 0's brick accepted first
  // Rank 1 sends rank 0's box again.
  auto bad = PushBrick("overlap", 1, v, boxes[0], 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), engine::StatusCode::kInvalidArgument);
  const std::string box = engine::mpi::ToString(boxes[0]);
  EXPECT_TRUE(Has(bad.status().message(), "rank 1's brick " + box));
  EXPECT_TRUE(Has(bad.status().message(), "overlaps rank 0's brick " + box));
  EXPECT_TRUE(Has(bad.status().message(),
                  "global grid " + std::to_string(v.nx) + "x" + std::to_string(v.ny) + "x" + std::to_string(v.nz)));
  // A brick outside the grid is refused at once by the rank it reaches.
  engine::mpi::Box outside = boxes[3];
  outside.x0 += 1;
  const std::vector<float> nodes = OwnedNodes(v, boxes[3]);  // the shifted box reaches past v
  auto far = PushBrick("overlap", 1, v, outside, 3, &nodes);
  ASSERT_FALSE(far.ok());
  EXPECT_TRUE(Has(far.status().message(), "does not lie inside the global grid"));
  // The right bricks complete the step; rank 0's was kept.
  for (auto* group : {&first}) {
    auto rest = PushAsync("overlap", 1, v, {1, 2, 3});
    for (auto& f : rest) ASSERT_OK(f.get().status());
    for (auto& f : *group) {
      ASSERT_OK_AND_ASSIGN(client::PushResult r, f.get());
      EXPECT_EQ(r.timestep.step, 1);
    }
  }
}

TEST_F(MpiService, RanksAboveZeroTakeOnlyBricksAndNameRankZero) {
  auto one = Connect(addresses_[1]);
  ASSERT_TRUE(one);
  auto got = one->GetScene("anything");
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.status().code(), engine::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Has(got.status().message(), "rank 1 of an MPI service"));
  EXPECT_TRUE(Has(got.status().message(), "rank 0 at " + addresses_[0]));
  const std::vector<float> whole(8, 1.0f);
  auto push = one->PushTimestep("anything", 1, whole.data(), engine::DataType::kF32, {2, 2, 2});
  ASSERT_FALSE(push.ok());
  EXPECT_TRUE(Has(push.status().message(), "rank 0 at " + addresses_[0]));
}

TEST_F(MpiService, APlainServerRefusesBricks) {
  auto plain = Connect(plain_->address());
  ASSERT_TRUE(plain);
  ASSERT_OK(plain->CreateScene("bricks", Settings()).status());
  const std::vector<float> data(8, 1.0f);
  auto r = plain->PushBrick("bricks", 1, data.data(), engine::DataType::kF32, {2, 2, 2}, BrickPlacement{0, 0, 0, {4, 4, 4}});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), engine::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Has(r.status().message(), "not an MPI service"));
}

// Flags that cannot work with --mpi are refused before MPI starts.
TEST(MpiServerFlags, RefusedNamingTheFlag) {
  for (const char* flags : {"--state-dir /tmp/x", "--engine cuda", "--engine-threads 2", "--listen unix:/tmp/s"}) {
    const std::string cmd = std::string(VOPT_SERVER_PATH) + " --mpi " + flags + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::string out;
    char buf[512];
    while (fgets(buf, sizeof buf, p)) out += buf;
    const int rc = pclose(p);
    EXPECT_NE(rc, 0) << flags;
    const std::string flag = std::string(flags).substr(0, std::string(flags).find(' '));
    EXPECT_TRUE(Has(out, flag + " ")) << out;
    EXPECT_TRUE(Has(out, "--mpi")) << out;
  }
}

}  // namespace
}  // namespace vopt::testing
