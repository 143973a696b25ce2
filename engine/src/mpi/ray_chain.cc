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

}  // namespace

void RunChain(MPI_Comm comm, int tag, const BrickVolume& v, const kernels::MarchParams& p,
              std::span<const kernels::CameraFrame> frames, bool keep_final, ChainOutput* out) {
  const size_t nv = frames.size();
  const size_t pixels = nv == 0 ? 0 : static_cast<size_t>(frames[0].width) * frames[0].height;
  // A rendered colour is always the whole chain's.
  const bool chained = keep_final || !p.colour_sample || p.ert <= 1.0f;
  const int colour_bins = p.colour_levels * p.colour_levels * p.colour_levels;
  const BrickSampler sampler{v.data.data(),
                             v.nx, v.ny, v.nz,
                             v.stored.x0, v.stored.y0, v.stored.z0,
                             static_cast<size_t>(v.stored.nx),
                             static_cast<size_t>(v.stored.nx) * v.stored.ny};
  *out = ChainOutput{};
  out->marched.assign(nv, 0);
  out->skipped.assign(nv, 0);
  if (keep_final) out->final_rgb.assign(nv * pixels, {0.0f, 0.0f, 0.0f});

  // This rank's segments of every ray, and (chained) where each ray goes next.
  std::vector<Segment> segments;
  std::vector<int32_t> segment_of_ray(chained ? nv * pixels : 0, -1);
  const kernels::Vec3 zero{0.0f, 0.0f, 0.0f};
  for (size_t view = 0; view < nv; ++view) {
    const kernels::CameraFrame& f = frames[view];
    for (int j = 0; j < f.height; ++j) {
      for (int i = 0; i < f.width; ++i) {
        const kernels::Ray ray = kernels::PixelSampleRay(f, p, i, j);
        float t0, t1;
        if (!kernels::IntersectBox(ray, zero, p.box_hi, &t0, &t1)) continue;
        const int n = kernels::SampleCount(t0, t1, p.step, ray.offset);
        int kb, ke;
        if (!FindSegment(p, ray, t0, n, v.cells, &kb, &ke)) continue;
        const uint32_t id = static_cast<uint32_t>(view * pixels + static_cast<size_t>(j) * f.width + i);
        int next = -1;
        if (ke < n && chained) {
          const SampleCell c = CellOfSample(p, ray, t0, ke);
          next = v.owners->Owner(c.i, c.j, c.k);
        }
        if (chained) segment_of_ray[id] = static_cast<int32_t>(segments.size());
        segments.push_back({id, kb, ke, t0, ke < n ? next : -1});
      }
    }
  }
  out->stats.segments = segments.size();

  std::vector<std::vector<std::pair<uint32_t, uint64_t>>> records(nv);
  const kernels::RayOutcome zero_state{0.0f, 0.0f, 0.0f, 0.0f, 0u, 0u};
  std::vector<std::vector<StateMessage>> outbox(v.boxes.size());
  std::vector<std::vector<StateMessage>> in_flight;  // sent, not yet completed
  std::vector<MPI_Request> requests;
  double march_ms = 0.0;

  // Marches one segment from its incoming state; queues the state behind it.
  auto march = [&](const Segment& s, const kernels::RayOutcome& in) {
    const size_t view = s.ray / pixels, pixel = s.ray % pixels;
    const kernels::CameraFrame& f = frames[view];
    const kernels::Ray ray =
        kernels::PixelSampleRay(f, p, static_cast<int>(pixel % f.width), static_cast<int>(pixel / f.width));
    const kernels::RayOutcome o = kernels::WithCountingSink<uint64_t>(
        p, RecordTarget{&records[view]}, colour_bins,
        [&](auto& sink) { return kernels::MarchSegment(p, sampler, ray, s.t0, s.k_begin, s.k_end, in, sink); });
    out->marched[view] += o.marched;
    out->skipped[view] += o.skipped;
    if (s.next >= 0) {
      outbox[s.next].push_back({s.ray, o.r, o.g, o.b, o.a});
    } else if (keep_final) {
      out->final_rgb[s.ray] = {o.r, o.g, o.b};
    }
  };

  size_t expected = 0;  // states this rank waits for
  std::vector<std::pair<int32_t, kernels::RayOutcome>> ready;  // segments with their incoming state
  for (size_t idx = 0; idx < segments.size(); ++idx) {
    if (!chained || segments[idx].k_begin == 0) {
      ready.push_back({static_cast<int32_t>(idx), zero_state});
    } else {
      ++expected;
    }
  }
  size_t received = 0;
  std::vector<StateMessage> inbox;
  double exchange_ms = 0.0;
  // Takes one arrived message of states into `ready`.
  auto take = [&](const MPI_Status& st) {
    int bytes = 0;
    MPI_Get_count(&st, MPI_BYTE, &bytes);
    inbox.resize(static_cast<size_t>(bytes) / sizeof(StateMessage));
    MPI_Recv(inbox.data(), bytes, MPI_BYTE, st.MPI_SOURCE, tag, comm, MPI_STATUS_IGNORE);
    for (const StateMessage& m : inbox) ready.push_back({segment_of_ray[m.ray], {m.r, m.g, m.b, m.a, 0u, 0u}});
    received += inbox.size();
  };
  // Segments are marched kChunk at a time and their states sent after each
  // chunk, so the ranks behind start while this one still marches: a view
  // seen along a column of p bricks then costs about one brick's march plus
  // p - 1 chunks, not p bricks' marches one after the other.
  constexpr size_t kChunk = 2048;
  size_t head = 0;  // ready[head, end) are still to march
  while (true) {
    const auto t_march = Clock::now();
    const size_t end = std::min(ready.size(), head + kChunk);
    for (; head < end; ++head) march(segments[ready[head].first], ready[head].second);
    if (head == ready.size()) {
      ready.clear();
      head = 0;
    }
    march_ms += MsSince(t_march);
    const auto t_exchange = Clock::now();
    for (size_t dest = 0; dest < outbox.size(); ++dest) {
      if (outbox[dest].empty()) continue;
      in_flight.push_back(std::move(outbox[dest]));
      outbox[dest].clear();
      const auto& msg = in_flight.back();
      requests.emplace_back();
      MPI_Isend(msg.data(), static_cast<int>(msg.size() * sizeof(StateMessage)), MPI_BYTE,
                static_cast<int>(dest), tag, comm, &requests.back());
      out->stats.state_messages += 1;
      out->stats.state_bytes += msg.size() * sizeof(StateMessage);
    }
    const bool idle = ready.empty();
    if (idle && received == expected) {
      exchange_ms += MsSince(t_exchange);
      break;
    }
    if (idle) {  // nothing to march: wait for one message
      ++out->stats.rounds;
      MPI_Status st;
      MPI_Probe(MPI_ANY_SOURCE, tag, comm, &st);
      take(st);
    }
    // Then take every message already here.
    for (int arrived = 1; received < expected;) {
      MPI_Status st;
      MPI_Iprobe(MPI_ANY_SOURCE, tag, comm, &arrived, &st);
      if (!arrived) break;
      take(st);
    }
    exchange_ms += MsSince(t_exchange);
  }
  const auto t_wait = Clock::now();
  MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
  exchange_ms += MsSince(t_wait);

  out->hist.resize(nv);
  std::vector<uint64_t> scratch(static_cast<size_t>(p.value_bins) * colour_bins, 0);
  for (size_t view = 0; view < nv; ++view) out->hist[view] = Merge(records[view], &scratch);
  out->stats.march_ms = march_ms;
  out->stats.exchange_ms = exchange_ms;
}

}  // namespace vopt::engine::mpi::detail
