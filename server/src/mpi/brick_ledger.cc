#include "mpi/brick_ledger.h"

#include <algorithm>

namespace vopt::server::mpi {

using engine::Status;
using engine::mpi::ToString;

namespace {

std::string GridText(const BrickDesc& d) {
  char b[160];
  std::snprintf(b, sizeof b, "%dx%dx%d (spacing %g,%g,%g origin %g,%g,%g)", d.grid.nx, d.grid.ny, d.grid.nz,
                d.grid.sx, d.grid.sy, d.grid.sz, d.ox, d.oy, d.oz);
  return b;
}

bool SameGrid(const BrickDesc& a, const BrickDesc& b) {
  return a.grid.nx == b.grid.nx && a.grid.ny == b.grid.ny && a.grid.nz == b.grid.nz && a.grid.sx == b.grid.sx &&
         a.grid.sy == b.grid.sy && a.grid.sz == b.grid.sz && a.ox == b.ox && a.oy == b.oy && a.oz == b.oz &&
         a.dtype == b.dtype;
}

bool Overlap(const engine::mpi::Box& a, const engine::mpi::Box& b) {
  return a.x0 < b.x0 + b.nx && b.x0 < a.x0 + a.nx && a.y0 < b.y0 + b.ny && b.y0 < a.y0 + a.ny &&
         a.z0 < b.z0 + b.nz && b.z0 < a.z0 + a.nz;
}

std::string Brick(const BrickDesc& d) { return "rank " + std::to_string(d.rank) + "'s brick " + ToString(d.box); }

std::string StepText(const BrickDesc& d) {
  return "step " + std::to_string(d.step) + " of scene '" + d.scene + "'";
}

}  // namespace

BrickLedger::Update BrickLedger::Add(const std::vector<BrickDesc>& all,
                                     const std::function<Status(const std::string&)>& scene_ok) {
  Update u;
  std::set<std::pair<int, uint64_t>> reported;
  for (const BrickDesc& d : all) reported.insert({d.rank, d.id});
  std::erase_if(decided_, [&](const auto& k) { return reported.count(k) == 0; });
  for (const BrickDesc& d : all) {
    if (decided_.count({d.rank, d.id}) > 0) continue;  // its outcome is on its way
    Step& s = steps_[{d.scene, d.step}];
    if (s.accepted.count(d.rank) > 0 || s.landing) continue;  // known, still staged
    auto refuse = [&](Status st) {
      decided_.insert({d.rank, d.id});
      u.refused.push_back({d.scene, d.step, d.rank, std::move(st), {}});
    };
    if (Status st = scene_ok(d.scene); !st.ok()) {
      refuse(st);
      continue;
    }
    if (!s.accepted.empty() && !SameGrid(s.accepted.begin()->second, d)) {
      const BrickDesc& a = s.accepted.begin()->second;
      refuse(engine::InvalidArgument(Brick(d) + " of " + StepText(d) + " refused: its global grid " + GridText(d) +
                                     (a.dtype != d.dtype ? " or data type" : "") + " differs from " + Brick(a) +
                                     "'s, " + GridText(a)));
      continue;
    }
    const auto clash = std::find_if(s.accepted.begin(), s.accepted.end(),
                                    [&](const auto& a) { return Overlap(a.second.box, d.box); });
    if (clash != s.accepted.end()) {
      refuse(engine::InvalidArgument(Brick(d) + " of " + StepText(d) + " refused: it overlaps " + Brick(clash->second) +
                                     " (global grid " + GridText(d) + ")"));
      continue;
    }
    s.accepted[d.rank] = d;
  }
  for (auto it = steps_.begin(); it != steps_.end();) {
    Step& s = it->second;
    if (s.accepted.empty()) {
      it = steps_.erase(it);
      continue;
    }
    if (s.landing || static_cast<int>(s.accepted.size()) < ranks_) {
      ++it;
      continue;
    }
    const BrickDesc& first = s.accepted.begin()->second;
    std::vector<engine::mpi::Box> boxes;
    uint64_t bytes = 0;
    for (const auto& [rank, d] : s.accepted) {
      boxes.push_back(d.box);
      bytes += d.bytes;
    }
    if (Status st = engine::mpi::ValidateDecomposition(first.grid, boxes); !st.ok()) {
      // Every rank holds a brick and none overlaps, yet nodes are missing.
      u.refused.push_back({first.scene, first.step, -1,
                           engine::InvalidArgument("the bricks of " + StepText(first) +
                                                   " do not cover the global grid " + GridText(first) + ": " +
                                                   st.message()),
                           {}});
      Decided(s);
      it = steps_.erase(it);
      continue;
    }
    s.landing = true;
    u.complete.push_back({first.scene, first.step, first, bytes});
    ++it;
  }
  return u;
}

void BrickLedger::Decided(const Step& s) {
  for (const auto& [rank, d] : s.accepted) decided_.insert({rank, d.id});
}

std::vector<BrickOutcome> BrickLedger::Landed(const std::string& scene, int64_t step, bool ok) {
  if (auto it = steps_.find({scene, step}); it != steps_.end()) {
    Decided(it->second);
    steps_.erase(it);
  }
  std::vector<BrickOutcome> out;
  if (!ok) return out;
  for (auto it = steps_.lower_bound({scene, INT64_MIN}); it != steps_.end() && it->first.first == scene;) {
    if (it->first.second >= step) break;
    out.push_back({scene, it->first.second, -1,
                   Status(engine::StatusCode::kAborted, "step " + std::to_string(it->first.second) + " of scene '" +
                                                            scene + "' superseded: step " + std::to_string(step) +
                                                            " landed before all its bricks came"),
                   {}});
    Decided(it->second);
    it = steps_.erase(it);
  }
  return out;
}

}  // namespace vopt::server::mpi
