// The leader/follower protocol of vopt/server mpi service (leader_engine.h).
#include "mpi/leader_engine.h"

#include <algorithm>
#include <map>

#include "mpi/packing.h"

namespace vopt::server::mpi {

using engine::Status;
using engine::StatusOr;
using engine::mpi::MpiEngine;
using Resident = std::shared_ptr<const engine::ResidentVolume>;

namespace {

enum Op : uint64_t { kStop = 1, kPoll, kLandBricks, kUpload, kEvaluate, kHistogram, kRender };

// Whole volumes go in pieces of at most 2^26 floats (MPI counts are int).
void BcastFloats(MPI_Comm comm, float* data, size_t n) {
  constexpr size_t kPiece = size_t{1} << 26;
  for (size_t at = 0; at < n; at += kPiece) {
    MPI_Bcast(data + at, static_cast<int>(std::min(kPiece, n - at)), MPI_FLOAT, 0, comm);
  }
}

void PutDesc(Packer* p, const BrickDesc& d) {
  p->PutString(d.scene);
  p->Put(d.step);
  p->Put(d.rank);
  p->Put(d.id);
  p->Put(d.box);
  p->Put(d.grid);
  p->Put(d.ox);
  p->Put(d.oy);
  p->Put(d.oz);
  p->Put(d.bytes);
  p->Put(d.dtype);
}

BrickDesc GetDesc(Unpacker* u) {
  BrickDesc d;
  d.scene = u->GetString();
  d.step = u->Get<int64_t>();
  d.rank = u->Get<int>();
  d.id = u->Get<uint64_t>();
  d.box = u->Get<engine::mpi::Box>();
  d.grid = u->Get<engine::mpi::GlobalGrid>();
  d.ox = u->Get<double>();
  d.oy = u->Get<double>();
  d.oz = u->Get<double>();
  d.bytes = u->Get<uint64_t>();
  d.dtype = u->Get<engine::DataType>();
  return d;
}

// Every rank's descriptions, on rank 0 (empty elsewhere).
std::vector<BrickDesc> GatherBricks(MPI_Comm comm, const std::vector<BrickDesc>& mine) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  Packer p;
  p.Put<uint64_t>(mine.size());
  for (const auto& d : mine) PutDesc(&p, d);
  int length = static_cast<int>(p.bytes().size());
  std::vector<int> lengths(size), offsets(size);
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, comm);
  int total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[r] = total;
    total += lengths[r];
  }
  std::string all(rank == 0 ? total : 0, '\0');
  MPI_Gatherv(p.bytes().data(), length, MPI_BYTE, all.data(), lengths.data(), offsets.data(), MPI_BYTE, 0, comm);
  std::vector<BrickDesc> out;
  if (rank != 0) return out;
  for (int r = 0; r < size; ++r) {
    const std::string part = all.substr(offsets[r], lengths[r]);
    Unpacker u(part);
    const uint64_t n = u.Get<uint64_t>();
    for (uint64_t i = 0; i < n; ++i) out.push_back(GetDesc(&u));
  }
  return out;
}

void PutOutcome(Packer* p, const BrickOutcome& o) {
  p->PutString(o.scene);
  p->Put(o.step);
  p->Put(o.rank);
  p->Put(o.status.code());
  p->PutString(o.status.message());
  p->Put(o.info);
}

BrickOutcome GetOutcome(Unpacker* u) {
  BrickOutcome o;
  o.scene = u->GetString();
  o.step = u->Get<int64_t>();
  o.rank = u->Get<int>();
  const auto code = u->Get<engine::StatusCode>();
  std::string message = u->GetString();
  o.status = code == engine::StatusCode::kOk ? Status::Ok() : Status(code, std::move(message));
  o.info = u->Get<core::TimestepInfo>();
  return o;
}

// A resident volume rank 0's service holds: the MPI engine's, and its id on
// the other ranks.
class LeaderVolume : public engine::ResidentVolume {
 public:
  LeaderVolume(Resident inner, uint64_t id, std::shared_ptr<LeaderEngine::Releases> releases)
      : inner(std::move(inner)), id(id), releases_(std::move(releases)) {
    const engine::ResidentVolume& v = *this->inner;
    nx = v.nx, ny = v.ny, nz = v.nz;
    sx = v.sx, sy = v.sy, sz = v.sz;
    value_min = v.value_min, value_max = v.value_max;
    nan_nodes = v.nan_nodes;
    bricks = v.bricks;
    device_bytes = v.device_bytes;
  }
  ~LeaderVolume() override;

  const Resident inner;
  const uint64_t id;

 private:
  std::shared_ptr<LeaderEngine::Releases> releases_;
};

// What a volume that no longer exists on this rank (never, on a correct
// leader) answers: the MPI engine's own agreed error.
const engine::ResidentVolume& Missing() {
  static const engine::ResidentVolume missing;
  return missing;
}

}  // namespace

struct LeaderEngine::Releases {
  std::mutex mu;
  std::vector<uint64_t> ids;
  std::vector<BrickOutcome> outcomes;
};

LeaderVolume::~LeaderVolume() {
  std::lock_guard<std::mutex> lock(releases_->mu);
  releases_->ids.push_back(id);
}

LeaderEngine::LeaderEngine(std::unique_ptr<MpiEngine> engine, BrickStage* stage)
    : engine_(std::move(engine)), stage_(stage), description_(engine_->description()),
      releases_(std::make_shared<Releases>()) {}

LeaderEngine::~LeaderEngine() { Stop(); }

void LeaderEngine::Follow() {
  std::lock_guard<std::mutex> lock(mu_);
  following_ = true;
}

void LeaderEngine::Stop() {
  std::lock_guard<std::mutex> lock(mu_);
  if (stopped_) return;
  if (following_) (void)Send(kStop, {});
  stopped_ = true;
}

void LeaderEngine::Queue(BrickOutcome outcome) {
  stage_->Resolve(outcome);
  if (outcome.rank == 0 || engine_->size() == 1) return;
  std::lock_guard<std::mutex> lock(releases_->mu);
  releases_->outcomes.push_back(std::move(outcome));
}

Status LeaderEngine::Send(int op, std::string args) {
  if (stopped_ || !following_) return engine::Unavailable("the MPI service has stopped");
  Packer p;
  {
    std::lock_guard<std::mutex> lock(releases_->mu);
    p.PutVector(releases_->ids);
    p.Put<uint64_t>(releases_->outcomes.size());
    for (const auto& o : releases_->outcomes) PutOutcome(&p, o);
    releases_->ids.clear();
    releases_->outcomes.clear();
  }
  p.bytes() += args;
  uint64_t head[2] = {static_cast<uint64_t>(op), p.bytes().size()};
  MPI_Bcast(head, 2, MPI_UINT64_T, 0, engine_->comm());
  MPI_Bcast(p.bytes().data(), static_cast<int>(head[1]), MPI_BYTE, 0, engine_->comm());
  return Status::Ok();
}

StatusOr<const engine::ResidentVolume*> LeaderEngine::Inner(const engine::ResidentVolume& v) const {
  const auto* l = dynamic_cast<const LeaderVolume*>(&v);
  if (l == nullptr) return engine::FailedPrecondition("volume was not uploaded to the MPI service's engine");
  return l->inner.get();
}

StatusOr<Resident> LeaderEngine::Wrap(StatusOr<Resident> inner, uint64_t id) {
  if (!inner.ok()) return inner.status();
  return Resident(std::make_shared<LeaderVolume>(std::move(inner).value(), id, releases_));
}

StatusOr<Resident> LeaderEngine::Upload(const engine::Volume& volume, engine::NanPolicy nan_policy) {
  std::lock_guard<std::mutex> lock(mu_);
  const uint64_t id = next_id_++;
  Packer p;
  p.Put(id);
  p.Put(nan_policy);
  p.Put(volume.nx);
  p.Put(volume.ny);
  p.Put(volume.nz);
  p.Put(volume.sx);
  p.Put(volume.sy);
  p.Put(volume.sz);
  p.Put<uint64_t>(volume.data.size());
  VOPT_RETURN_IF_ERROR(Send(kUpload, std::move(p.bytes())));
  BcastFloats(engine_->comm(), const_cast<float*>(volume.data.data()), volume.data.size());
  return Wrap(engine_->Upload(volume, nan_policy), id);
}

StatusOr<Resident> LeaderEngine::UploadBricks(const std::string& scene, int64_t step, engine::NanPolicy nan_policy) {
  std::lock_guard<std::mutex> lock(mu_);
  const uint64_t id = next_id_++;
  Packer p;
  p.PutString(scene);
  p.Put(step);
  p.Put(nan_policy);
  p.Put(id);
  VOPT_RETURN_IF_ERROR(Send(kLandBricks, std::move(p.bytes())));
  auto [desc, data] = stage_->Take(scene, step);
  return Wrap(engine_->UploadBrick({desc.grid, desc.box, data}, nan_policy), id);
}

std::vector<BrickDesc> LeaderEngine::PollBricks() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!Send(kPoll, {}).ok()) return {};
  return GatherBricks(engine_->comm(), stage_->Describe());
}

StatusOr<std::vector<engine::ViewResult>> LeaderEngine::EvaluateViews(const engine::ResidentVolume& volume,
                                                                      const engine::ViewConfig& config,
                                                                      std::span<const engine::Pose> poses,
                                                                      const engine::EvalControl& control) {
  if (control.cancelled && control.cancelled()) return engine::Cancelled("evaluation cancelled");
  std::lock_guard<std::mutex> lock(mu_);
  VOPT_ASSIGN_OR_RETURN(const engine::ResidentVolume* inner, Inner(volume));
  Packer p;
  p.Put(dynamic_cast<const LeaderVolume&>(volume).id);
  p.PutConfig(config);
  p.PutVector(std::vector<engine::Pose>(poses.begin(), poses.end()));
  VOPT_RETURN_IF_ERROR(Send(kEvaluate, std::move(p.bytes())));
  auto r = engine_->EvaluateViews(*inner, config, poses, {});
  if (r.ok() && control.progress) control.progress(poses.size(), poses.size());
  return r;
}

StatusOr<engine::JointHistogram> LeaderEngine::ViewHistogram(const engine::ResidentVolume& volume,
                                                             const engine::ViewConfig& config, engine::Pose pose,
                                                             engine::ViewResult* result) {
  std::lock_guard<std::mutex> lock(mu_);
  VOPT_ASSIGN_OR_RETURN(const engine::ResidentVolume* inner, Inner(volume));
  Packer p;
  p.Put(dynamic_cast<const LeaderVolume&>(volume).id);
  p.PutConfig(config);
  p.Put(pose);
  VOPT_RETURN_IF_ERROR(Send(kHistogram, std::move(p.bytes())));
  return engine_->ViewHistogram(*inner, config, pose, result);
}

StatusOr<engine::Image> LeaderEngine::Render(const engine::ResidentVolume& volume, const engine::ViewConfig& config,
                                             engine::Pose pose, const engine::EvalControl& control) {
  if (control.cancelled && control.cancelled()) return engine::Cancelled("render cancelled");
  std::lock_guard<std::mutex> lock(mu_);
  VOPT_ASSIGN_OR_RETURN(const engine::ResidentVolume* inner, Inner(volume));
  Packer p;
  p.Put(dynamic_cast<const LeaderVolume&>(volume).id);
  p.PutConfig(config);
  p.Put(pose);
  VOPT_RETURN_IF_ERROR(Send(kRender, std::move(p.bytes())));
  return engine_->Render(*inner, config, pose, {});
}

Status RunFollower(MpiEngine* e, BrickStage* stage) {
  std::map<uint64_t, Resident> volumes;
  auto find = [&](uint64_t id) -> const engine::ResidentVolume& {
    auto it = volumes.find(id);
    return it == volumes.end() ? Missing() : *it->second;
  };
  for (;;) {
    uint64_t head[2] = {0, 0};
    MPI_Bcast(head, 2, MPI_UINT64_T, 0, e->comm());
    std::string bytes(head[1], '\0');
    MPI_Bcast(bytes.data(), static_cast<int>(head[1]), MPI_BYTE, 0, e->comm());
    Unpacker u(bytes);
    for (uint64_t id : u.GetVector<uint64_t>()) volumes.erase(id);
    const uint64_t outcomes = u.Get<uint64_t>();
    for (uint64_t i = 0; i < outcomes; ++i) stage->Resolve(GetOutcome(&u));
    switch (head[0]) {
      case kStop:
        return Status::Ok();
      case kPoll:
        GatherBricks(e->comm(), stage->Describe());
        break;
      case kLandBricks: {
        const std::string scene = u.GetString();
        const auto step = u.Get<int64_t>();
        const auto nan = u.Get<engine::NanPolicy>();
        const auto id = u.Get<uint64_t>();
        auto [desc, data] = stage->Take(scene, step);
        auto v = e->UploadBrick({desc.grid, desc.box, data}, nan);
        if (v.ok()) volumes[id] = std::move(v).value();
        break;
      }
      case kUpload: {
        const auto id = u.Get<uint64_t>();
        const auto nan = u.Get<engine::NanPolicy>();
        engine::Volume volume;
        volume.nx = u.Get<int>();
        volume.ny = u.Get<int>();
        volume.nz = u.Get<int>();
        volume.sx = u.Get<float>();
        volume.sy = u.Get<float>();
        volume.sz = u.Get<float>();
        volume.data.resize(u.Get<uint64_t>());
        BcastFloats(e->comm(), volume.data.data(), volume.data.size());
        auto v = e->Upload(volume, nan);
        if (v.ok()) volumes[id] = std::move(v).value();
        break;
      }
      case kEvaluate: {
        const auto id = u.Get<uint64_t>();
        const engine::ViewConfig config = u.GetConfig();
        const auto poses = u.GetVector<engine::Pose>();
        (void)e->EvaluateViews(find(id), config, poses, {});
        break;
      }
      case kHistogram: {
        const auto id = u.Get<uint64_t>();
        const engine::ViewConfig config = u.GetConfig();
        const auto pose = u.Get<engine::Pose>();
        (void)e->ViewHistogram(find(id), config, pose, nullptr);
        break;
      }
      case kRender: {
        const auto id = u.Get<uint64_t>();
        const engine::ViewConfig config = u.GetConfig();
        const auto pose = u.Get<engine::Pose>();
        (void)e->Render(find(id), config, pose, {});
        break;
      }
      default:
        return engine::Internal("unknown command " + std::to_string(head[0]) + " from rank 0");
    }
  }
}

}  // namespace vopt::server::mpi
