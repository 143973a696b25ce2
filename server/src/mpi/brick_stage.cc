#include "mpi/brick_stage.h"

namespace vopt::server::mpi {

using engine::Status;

Status BrickStage::Add(BrickDesc desc, std::vector<float> data, BrickDone done) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!stopped_.ok()) return stopped_;
  desc.rank = rank_;
  desc.id = next_id_++;
  auto key = std::make_pair(desc.scene, desc.step);
  if (auto it = held_.find(key); it != held_.end()) {
    return Status(engine::StatusCode::kAlreadyExists, "rank " + std::to_string(rank_) + " already holds brick " +
                                 engine::mpi::ToString(it->second.desc.box) + " of step " + std::to_string(desc.step) +
                                 " of scene '" + desc.scene + "' (one brick per rank and step): brick " +
                                 engine::mpi::ToString(desc.box) + " refused");
  }
  const uint64_t bytes = data.size() * sizeof(float);
  if (bytes_ + bytes > max_bytes_) {
    return engine::ResourceExhausted("rank " + std::to_string(rank_) + " holds " + std::to_string(bytes_) +
                                     " bytes of bricks waiting for their steps' other bricks; brick " +
                                     engine::mpi::ToString(desc.box) + " of step " + std::to_string(desc.step) +
                                     " (" + std::to_string(bytes) + " bytes) would pass " +
                                     std::to_string(max_bytes_) + " (twice --max-volume-bytes)");
  }
  bytes_ += bytes;
  held_.emplace(std::move(key), Held{std::move(desc), std::move(data), std::move(done)});
  return Status::Ok();
}

std::vector<BrickDesc> BrickStage::Describe() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<BrickDesc> out;
  for (const auto& [key, h] : held_) {
    if (!h.taken) out.push_back(h.desc);
  }
  return out;
}

std::pair<BrickDesc, std::vector<float>> BrickStage::Take(const std::string& scene, int64_t step) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = held_.find({scene, step});
  if (it == held_.end()) return {};
  it->second.taken = true;
  bytes_ -= it->second.data.size() * sizeof(float);
  return {it->second.desc, std::move(it->second.data)};
}

void BrickStage::Resolve(const BrickOutcome& o) {
  if (o.rank != -1 && o.rank != rank_) return;
  BrickDone done;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = held_.find({o.scene, o.step});
    if (it == held_.end()) return;
    done = std::move(it->second.done);
    bytes_ -= it->second.data.size() * sizeof(float);  // 0 once taken
    held_.erase(it);
  }
  if (!o.status.ok()) return done(o.status);
  core::LandReply r;
  r.info = o.info;
  done(std::move(r));
}

void BrickStage::Stop(const Status& status) {
  std::map<std::pair<std::string, int64_t>, Held> held;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopped_ = status;
    held.swap(held_);
    bytes_ = 0;
  }
  for (auto& [key, h] : held) h.done(status);
}

}  // namespace vopt::server::mpi
