// The MPI service (vopt/server/mpi_server.h): each rank's role, the start
// (engines, listeners, addresses), rank 0's poll of the staged bricks and
// their landing, and the stop.
#include "vopt/server/mpi_server.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <condition_variable>
#include <thread>

#include "mpi/brick_ledger.h"
#include "mpi/leader_engine.h"
#include "mpi_role.h"

namespace vopt::server {

using engine::Status;
using engine::StatusOr;

// How often rank 0 asks every rank which bricks it holds.
constexpr std::chrono::milliseconds kPollEvery{5};

class MpiServer::Role : public MpiRole {
 public:
  Role(int rank, int size, uint64_t max_brick_bytes, std::unique_ptr<engine::mpi::MpiEngine> engine)
      : rank_(rank), stage_(rank, max_brick_bytes), ledger_(size) {
    if (rank == 0) {
      auto leader = std::make_unique<mpi::LeaderEngine>(std::move(engine), &stage_);
      leader_ = leader.get();
      leader_engine_ = std::move(leader);
    } else {
      follower_engine_ = std::move(engine);
    }
  }

  int rank() const override { return rank_; }
  std::string leader_address() const override {
    std::lock_guard<std::mutex> lock(mu_);
    return leader_address_;
  }
  void set_leader_address(std::string a) {
    std::lock_guard<std::mutex> lock(mu_);
    leader_address_ = std::move(a);
  }
  std::unique_ptr<engine::Engine> TakeEngine() override { return std::move(leader_engine_); }
  void SetCore(core::SceneCore* core) override { core_ = core; }

  Status AddBrick(BrickPush p, core::Done<core::LandReply> done) override {
    mpi::BrickDesc d;
    d.scene = p.scene;
    d.step = p.step;
    d.box = {p.x0, p.y0, p.z0, p.brick.nx, p.brick.ny, p.brick.nz};
    d.grid = {p.gnx, p.gny, p.gnz, p.brick.sx, p.brick.sy, p.brick.sz};
    d.ox = p.brick.ox;
    d.oy = p.brick.oy;
    d.oz = p.brick.oz;
    d.bytes = p.meta.bytes;
    d.dtype = p.meta.dtype;
    return stage_.Add(std::move(d), std::move(p.brick.data), std::move(done));
  }
  void Stop(const Status& status) override { stage_.Stop(status); }

  // Rank 0, on its poll thread: every rank's new bricks checked, complete
  // steps handed to the core to land.
  void PollOnce() {
    const std::vector<mpi::BrickDesc> all = leader_->PollBricks();
    if (all.empty() || core_ == nullptr) return;
    mpi::BrickLedger::Update u;
    {
      std::lock_guard<std::mutex> lock(ledger_mu_);
      u = ledger_.Add(all, [this](const std::string& scene) { return core_->GetScene(scene).status(); });
      for (auto& o : u.refused) {
        spdlog::warn("event=brick_refused scene={} step={} rank={} message=\"{}\"", o.scene, o.step, o.rank,
                     o.status.message());
        leader_->Queue(std::move(o));
      }
    }
    for (const auto& c : u.complete) Land(c);
  }

  engine::Status RunFollower() { return mpi::RunFollower(follower_engine_.get(), &stage_); }
  // Rank 0, once every rank started: from here the leader engine (the
  // core's) tells the followers to stop. Before, a failed start may already
  // have freed it with its server.
  void Following() {
    if (leader_) leader_->Follow();
    following_ = leader_ != nullptr;
  }
  void StopFollowers() {
    if (following_) leader_->Stop();
  }

 private:
  void Land(const mpi::BrickLedger::Complete& c) {
    engine::Volume geometry;
    geometry.nx = c.first.grid.nx;
    geometry.ny = c.first.grid.ny;
    geometry.nz = c.first.grid.nz;
    geometry.sx = c.first.grid.sx;
    geometry.sy = c.first.grid.sy;
    geometry.sz = c.first.grid.sz;
    geometry.ox = c.first.ox;
    geometry.oy = c.first.oy;
    geometry.oz = c.first.oz;
    core::TimestepMeta meta;
    meta.step = c.step;
    meta.dtype = c.first.dtype;
    meta.bytes = c.bytes;
    mpi::LeaderEngine* leader = leader_;
    const std::string scene = c.scene;
    const int64_t step = c.step;
    core_->LandResident(
        scene, geometry, [leader, scene, step](engine::NanPolicy nan) { return leader->UploadBricks(scene, step, nan); },
        meta, [this, scene, step](StatusOr<core::LandReply> r) {
          // The record and the outcomes change together (a poll between
          // them would see the step's bricks as new).
          std::lock_guard<std::mutex> lock(ledger_mu_);
          for (auto& o : ledger_.Landed(scene, step, r.ok())) leader_->Queue(std::move(o));
          if (r.ok()) spdlog::info("event=bricks_landed scene={} step={}", scene, step);
          leader_->Queue({scene, step, -1, r.status(), r.ok() ? r->info : core::TimestepInfo{}});
        });
  }

  const int rank_;
  mpi::BrickStage stage_;
  std::mutex ledger_mu_;
  mpi::BrickLedger ledger_;
  mutable std::mutex mu_;
  std::string leader_address_;
  std::unique_ptr<engine::Engine> leader_engine_;  // until TakeEngine
  mpi::LeaderEngine* leader_ = nullptr;            // rank 0 (owned by the core)
  bool following_ = false;
  std::unique_ptr<engine::mpi::MpiEngine> follower_engine_;
  core::SceneCore* core_ = nullptr;
};

namespace {

// "HOST:PORT" with the port moved by `rank` (0 stays 0).
StatusOr<std::string> RankAddress(const std::string& listen, int rank) {
  const auto colon = listen.rfind(':');
  if (listen.rfind("unix:", 0) == 0 || colon == std::string::npos) {
    return engine::InvalidArgument("--listen '" + listen + "' invalid with --mpi: give HOST:PORT (rank r listens on "
                                   "PORT+r; port 0: each rank picks one)");
  }
  int port = 0;
  const std::string p = listen.substr(colon + 1);
  auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), port);
  if (ec != std::errc() || end != p.data() + p.size() || port < 0 || port > 65535) {
    return engine::InvalidArgument("--listen '" + listen + "': port '" + p + "' invalid");
  }
  if (port == 0) return listen;
  if (port + rank > 65535) {
    return engine::InvalidArgument("--listen '" + listen + "': rank " + std::to_string(rank) + " would listen on port " +
                                   std::to_string(port + rank) + ", past 65535");
  }
  return listen.substr(0, colon + 1) + std::to_string(port + rank);
}

// What others dial: a wildcard host becomes this node's name.
std::string Reachable(const std::string& address) {
  const auto colon = address.rfind(':');
  const std::string host = address.substr(0, colon);
  if (host != "0.0.0.0" && host != "[::]" && host != "::") return address;
  char name[256] = {};
  gethostname(name, sizeof name - 1);
  return std::string(name) + address.substr(colon);
}

std::vector<std::string> AllGather(MPI_Comm comm, const std::string& mine) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  int length = static_cast<int>(mine.size());
  std::vector<int> lengths(size), offsets(size);
  MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, comm);
  int total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[r] = total;
    total += lengths[r];
  }
  std::string all(total, '\0');
  MPI_Allgatherv(mine.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, comm);
  std::vector<std::string> out;
  for (int r = 0; r < size; ++r) out.push_back(all.substr(offsets[r], lengths[r]));
  return out;
}

}  // namespace

StatusOr<std::unique_ptr<MpiServer>> MpiServer::Start(const ServerOptions& options, MPI_Comm comm) {
  int level = 0;
  MPI_Query_thread(&level);
  std::unique_ptr<MpiServer> s(new MpiServer());
  MPI_Comm_rank(comm, &s->rank_);
  MPI_Comm_size(comm, &s->size_);
  Status local;
  if (level < MPI_THREAD_SERIALIZED) {
    local = engine::FailedPrecondition("MPI was initialised below MPI_THREAD_SERIALIZED");
  } else if (!options.state_dir.empty()) {
    local = engine::FailedPrecondition("--state-dir cannot be used with --mpi (bricks are never whole on one node)");
  }
  auto listen = RankAddress(options.listen, s->rank_);
  if (local.ok() && !listen.ok()) local = listen.status();
  VOPT_RETURN_IF_ERROR(engine::mpi::AgreeStatus(comm, local));
  auto engine = engine::mpi::CreateMpiEngine(comm);
  if (!engine.ok()) return engine.status();
  s->role_ = std::make_unique<Role>(s->rank_, s->size_, 2 * options.max_volume_bytes, std::move(engine).value());
  ServerOptions o = options;
  o.listen = *listen;
  if (s->rank_ > 0) o.metrics_listen.clear();  // rank 0's /metrics only (ranks may share a host)
  auto server = Server::Start(o, s->role_.get());
  VOPT_RETURN_IF_ERROR(engine::mpi::AgreeStatus(comm, server.status()));
  s->server_ = std::move(server).value();
  s->addresses_ = AllGather(comm, Reachable(s->server_->address()));
  s->role_->set_leader_address(s->addresses_[0]);
  s->role_->Following();
  spdlog::info("event=mpi_rank_serving rank={} ranks={} address={} role={}", s->rank_, s->size_, s->address(),
               s->rank_ == 0 ? "every call" : "brick pushes");
  return s;
}

MpiServer::~MpiServer() {
  if (server_) server_->Drain();
  if (role_) role_->StopFollowers();
}

Status MpiServer::Run() {
  if (rank_ > 0) {
    Status s = role_->RunFollower();
    server_->Drain();
    return s;
  }
  std::atomic<bool> stop{false};
  std::thread poll([&] {
    while (!stop.load()) {
      std::this_thread::sleep_for(kPollEvery);
      role_->PollOnce();
    }
  });
  server_->Wait();
  stop = true;
  poll.join();
  role_->StopFollowers();
  return Status::Ok();
}

void MpiServer::Drain() {
  if (rank_ == 0 && server_) server_->Drain();
}

}  // namespace vopt::server
