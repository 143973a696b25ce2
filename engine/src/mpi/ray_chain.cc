// The segment march and the ray-state exchange of mpi/detail/ray_chain.h.
#include "mpi/detail/ray_chain.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "mpi/detail/segments.h"

namespace vopt::engine::mpi::detail {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// What one segment of a ray is on this rank.
struct Segment {
  uint32_t ray;  // view * pixels + pixel
  int k_begin, k_end;
  float t0;
  int next;      // rank owning the segment behind, -1 when the ray ends here
};

// The state handed from one segment to the next.
struct StateMessage {
  uint32_t ray;
  float r, g, b, a;
};
static_assert(sizeof(StateMessage) == 20);

// Runs of counted cells of one view.
struct RecordTarget {
  std::vector<std::pair<uint32_t, uint64_t>>* records;
  void Add(uint32_t cell, uint64_t n) { records->push_back({cell, n}); }
};

// A view's runs summed per cell in a dense scratch of every cell (zero on
// entry and on return), then listed in ascending cell order: linear in the
// runs, sorting only the distinct cells.
SparseHistogram Merge(const std::vector<std::pair<uint32_t, uint64_t>>& records, std::vector<uint64_t>* scratch) {
  SparseHistogram h;
  for (const auto& [cell, n] : records) {
    if ((*scratch)[cell] == 0) h.cells.push_back(cell);
    (*scratch)[cell] += n;
  }
  std::sort(h.cells.begin(), h.cells.end());
  h.counts.reserve(h.cells.size());
  for (uint32_t cell : h.cells) {
    h.counts.push_back((*scratch)[cell]);
    (*scratch)[cell] = 0;
  }
  return h;
}

// One call of RunChain: this rank's segments, marched in chunks while the
// states between them are exchanged, then the histograms merged.
class ChainRun {
 public:
  ChainRun(MPI_Comm comm, int tag, const BrickVolume& v, const kernels::MarchParams& p,
           std::span<const kernels::CameraFrame> frames, bool keep_final, ChainOutput* out)
      : comm_(comm), tag_(tag), v_(v), p_(p), frames_(frames), keep_final_(keep_final), out_(out),
        nv_(frames.size()),
        pixels_(nv_ == 0 ? 0 : static_cast<size_t>(frames[0].width) * frames[0].height),
        // A rendered colour is always the whole chain's.
        chained_(keep_final || !p.colour_sample || p.ert <= 1.0f),
        colour_bins_(p.colour_levels * p.colour_levels * p.colour_levels),
        sampler_{v.data.data(),
                 v.nx, v.ny, v.nz,
                 v.stored.x0, v.stored.y0, v.stored.z0,
                 static_cast<size_t>(v.stored.nx),
                 static_cast<size_t>(v.stored.nx) * v.stored.ny} {}

  void Run();

 private:
  // This rank's segments of every ray, and (chained) where each ray goes next.
  void FindSegments();
  // The segments that start their ray (all of them when not chained) are
  // ready; the others wait for a state.
  void QueueFirstSegments();
  // Marches one segment from its incoming state; queues the state behind it.
  void March(const Segment& s, const kernels::RayOutcome& in);
  // Up to kChunk ready segments.
  void MarchChunk();
  // Sends the queued states, then takes the states that came (waiting for
  // one when nothing is left to march); true when every state has come and
  // every segment is marched.
  bool Exchange();
  // Takes one arrived message of states into ready_.
  void Take(const MPI_Status& st);
  // Waits for the sends; the histograms and timings into out_.
  void Finish();

  // Segments are marched kChunk at a time and their states sent after each
  // chunk, so the ranks behind start while this one still marches: a view
  // seen along a column of p bricks then costs about one brick's march plus
  // p - 1 chunks, not p bricks' marches one after the other.
  static constexpr size_t kChunk = 2048;

  const MPI_Comm comm_;
  const int tag_;
  const BrickVolume& v_;
  const kernels::MarchParams& p_;
  const std::span<const kernels::CameraFrame> frames_;
  const bool keep_final_;
  ChainOutput* const out_;
  const size_t nv_;
  const size_t pixels_;
  const bool chained_;
  const int colour_bins_;
  const BrickSampler sampler_;

  std::vector<Segment> segments_;
  std::vector<int32_t> segment_of_ray_;
  std::vector<std::vector<std::pair<uint32_t, uint64_t>>> records_;
  std::vector<std::vector<StateMessage>> outbox_;
  std::vector<std::vector<StateMessage>> in_flight_;  // sent, not yet completed
  std::vector<MPI_Request> requests_;
  size_t expected_ = 0;  // states this rank waits for
  size_t received_ = 0;
  std::vector<std::pair<int32_t, kernels::RayOutcome>> ready_;  // segments with their incoming state
  size_t head_ = 0;  // ready_[head_, end) are still to march
  std::vector<StateMessage> inbox_;
  double march_ms_ = 0.0;
  double exchange_ms_ = 0.0;
};

void ChainRun::Run() {
  *out_ = ChainOutput{};
  out_->marched.assign(nv_, 0);
  out_->skipped.assign(nv_, 0);
  if (keep_final_) out_->final_rgb.assign(nv_ * pixels_, {0.0f, 0.0f, 0.0f});
  FindSegments();
  out_->stats.segments = segments_.size();

  records_.resize(nv_);
  outbox_.resize(v_.boxes.size());
  QueueFirstSegments();
  while (true) {
    const auto t_march = Clock::now();
    MarchChunk();
    march_ms_ += MsSince(t_march);
    const auto t_exchange = Clock::now();
    const bool done = Exchange();
    exchange_ms_ += MsSince(t_exchange);
    if (done) break;
  }
  Finish();
}

void ChainRun::FindSegments() {
  segment_of_ray_.assign(chained_ ? nv_ * pixels_ : 0, -1);
  const kernels::Vec3 zero{0.0f, 0.0f, 0.0f};
  for (size_t view = 0; view < nv_; ++view) {
    const kernels::CameraFrame& f = frames_[view];
    for (int j = 0; j < f.height; ++j) {
      for (int i = 0; i < f.width; ++i) {
        const kernels::Ray ray = kernels::PixelSampleRay(f, p_, i, j);
        float t0, t1;
        if (!kernels::IntersectBox(ray, zero, p_.box_hi, &t0, &t1)) continue;
        const int n = kernels::SampleCount(t0, t1, p_.step, ray.offset);
        int kb, ke;
        if (!FindSegment(p_, ray, t0, n, v_.cells, &kb, &ke)) continue;
        const uint32_t id = static_cast<uint32_t>(view * pixels_ + static_cast<size_t>(j) * f.width + i);
        int next = -1;
        if (ke < n && chained_) {
          const SampleCell c = CellOfSample(p_, ray, t0, ke);
          next = v_.owners->Owner(c.i, c.j, c.k);
        }
        if (chained_) segment_of_ray_[id] = static_cast<int32_t>(segments_.size());
        segments_.push_back({id, kb, ke, t0, ke < n ? next : -1});
      }
    }
  }
}

void ChainRun::QueueFirstSegments() {
  const kernels::RayOutcome zero_state{0.0f, 0.0f, 0.0f, 0.0f, 0u, 0u};
  for (size_t idx = 0; idx < segments_.size(); ++idx) {
    if (!chained_ || segments_[idx].k_begin == 0) {
      ready_.push_back({static_cast<int32_t>(idx), zero_state});
    } else {
      ++expected_;
    }
  }
}

void ChainRun::March(const Segment& s, const kernels::RayOutcome& in) {
  const size_t view = s.ray / pixels_, pixel = s.ray % pixels_;
  const kernels::CameraFrame& f = frames_[view];
  const kernels::Ray ray =
      kernels::PixelSampleRay(f, p_, static_cast<int>(pixel % f.width), static_cast<int>(pixel / f.width));
  const kernels::RayOutcome o = kernels::WithCountingSink<uint64_t>(
      p_, RecordTarget{&records_[view]}, colour_bins_,
      [&](auto& sink) { return kernels::MarchSegment(p_, sampler_, ray, s.t0, s.k_begin, s.k_end, in, sink); });
  out_->marched[view] += o.marched;
  out_->skipped[view] += o.skipped;
  if (s.next >= 0) {
    outbox_[s.next].push_back({s.ray, o.r, o.g, o.b, o.a});
  } else if (keep_final_) {
    out_->final_rgb[s.ray] = {o.r, o.g, o.b};
  }
}

void ChainRun::MarchChunk() {
  const size_t end = std::min(ready_.size(), head_ + kChunk);
  for (; head_ < end; ++head_) March(segments_[ready_[head_].first], ready_[head_].second);
  if (head_ == ready_.size()) {
    ready_.clear();
    head_ = 0;
  }
}

bool ChainRun::Exchange() {
  for (size_t dest = 0; dest < outbox_.size(); ++dest) {
    if (outbox_[dest].empty()) continue;
    in_flight_.push_back(std::move(outbox_[dest]));
    outbox_[dest].clear();
    const auto& msg = in_flight_.back();
    requests_.emplace_back();
    MPI_Isend(msg.data(), static_cast<int>(msg.size() * sizeof(StateMessage)), MPI_BYTE,
              static_cast<int>(dest), tag_, comm_, &requests_.back());
    out_->stats.state_messages += 1;
    out_->stats.state_bytes += msg.size() * sizeof(StateMessage);
  }
  const bool idle = ready_.empty();
  if (idle && received_ == expected_) return true;
  if (idle) {  // nothing to march: wait for one message
    ++out_->stats.rounds;
    MPI_Status st;
    MPI_Probe(MPI_ANY_SOURCE, tag_, comm_, &st);
    Take(st);
  }
  // Then take every message already here.
  for (int arrived = 1; received_ < expected_;) {
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, tag_, comm_, &arrived, &st);
    if (!arrived) break;
    Take(st);
  }
  return false;
}

void ChainRun::Take(const MPI_Status& st) {
  int bytes = 0;
  MPI_Get_count(&st, MPI_BYTE, &bytes);
  inbox_.resize(static_cast<size_t>(bytes) / sizeof(StateMessage));
  MPI_Recv(inbox_.data(), bytes, MPI_BYTE, st.MPI_SOURCE, tag_, comm_, MPI_STATUS_IGNORE);
  for (const StateMessage& m : inbox_) ready_.push_back({segment_of_ray_[m.ray], {m.r, m.g, m.b, m.a, 0u, 0u}});
  received_ += inbox_.size();
}

void ChainRun::Finish() {
  const auto t_wait = Clock::now();
  MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
  exchange_ms_ += MsSince(t_wait);

  out_->hist.resize(nv_);
  std::vector<uint64_t> scratch(static_cast<size_t>(p_.value_bins) * colour_bins_, 0);
  for (size_t view = 0; view < nv_; ++view) out_->hist[view] = Merge(records_[view], &scratch);
  out_->stats.march_ms = march_ms_;
  out_->stats.exchange_ms = exchange_ms_;
}

}  // namespace

void RunChain(MPI_Comm comm, int tag, const BrickVolume& v, const kernels::MarchParams& p,
              std::span<const kernels::CameraFrame> frames, bool keep_final, ChainOutput* out) {
  ChainRun(comm, tag, v, p, frames, keep_final, out).Run();
}

}  // namespace vopt::engine::mpi::detail
