// The MPI engine of vopt/engine/mpi.h: uploads (a whole volume split by the
// decomposition, or each rank's own brick), and the collective evaluations
// over mpi/detail/ray_chain.h and the histogram reduction.
#include <algorithm>
#include <chrono>
#include <cstring>

#include "kernels/march.h"
#include "mpi/detail/brick_volume.h"
#include "mpi/detail/collectives.h"
#include "mpi/detail/ray_chain.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/mpi.h"

namespace vopt::engine::mpi {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// FNV-1a over the bytes of everything a view's result depends on: ranks
// that were handed different configurations or poses would otherwise wait
// on each other's messages, or return different answers.
struct Digest {
  uint64_t h = 1469598103934665603ull;
  void Add(const void* bytes, size_t n) {
    const auto* b = static_cast<const unsigned char*>(bytes);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <class T>
  void Add(const T& x) {
    Add(&x, sizeof x);
  }
};

uint64_t DigestOf(const ViewConfig& c, std::span<const Pose> poses) {
  Digest d;
  d.Add(c.camera.distance);
  d.Add(c.camera.fov_y_deg);
  d.Add(c.camera.width);
  d.Add(c.camera.height);
  const MetricOptions& m = c.metric;
  d.Add(m.value_bins);
  d.Add(m.colour_levels);
  d.Add(m.step_factor);
  d.Add(static_cast<int>(m.count));
  d.Add(static_cast<int>(m.colour));
  d.Add(static_cast<int>(m.estimator));
  d.Add(m.ert);
  d.Add(m.fixed_range);
  d.Add(m.range_lo);
  d.Add(m.range_hi);
  d.Add(m.empty_space_skipping);
  d.Add(static_cast<int>(m.binning));
  d.Add(static_cast<int>(m.sample_offset));
  d.Add(c.tf.density);
  if (!c.tf.table.empty()) d.Add(c.tf.table.data(), c.tf.table.size() * sizeof(c.tf.table[0]));
  for (const Pose& p : poses) {
    d.Add(p.theta);
    d.Add(p.phi);
  }
  return d.h;
}

class MpiEngineImpl : public MpiEngine {
 public:
  MpiEngineImpl(MPI_Comm comm, const MpiEngineOptions& options) : options_(options) {
    MPI_Comm_dup(comm, &comm_);
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  ~MpiEngineImpl() override { MPI_Comm_free(&comm_); }

  EngineKind kind() const override { return EngineKind::kCpu; }
  std::string description() const override {
    return "mpi (" + std::to_string(size_) + " rank" + (size_ == 1 ? "" : "s") + ", cpu march)";
  }
  MPI_Comm comm() const override { return comm_; }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  ExchangeStats last_exchange() const override { return last_; }

  StatusOr<std::shared_ptr<const ResidentVolume>> Upload(const Volume& volume,
                                                         NanPolicy nan_policy) override {
    const GlobalGrid grid{volume.nx, volume.ny, volume.nz, volume.sx, volume.sy, volume.sz};
    VOPT_RETURN_IF_ERROR(CheckSame(comm_, "the volume's dims and spacing", &grid, sizeof grid).WithContext("upload"));
    VOPT_RETURN_IF_ERROR(detail::AgreeStatus(comm_, ValidateVolume(volume, nan_policy)));
    std::vector<Box> boxes = options_.decomposition;
    if (boxes.empty()) {
      int dims[3] = {0, 0, 0};
      MPI_Dims_create(size_, 3, dims);
      VOPT_ASSIGN_OR_RETURN(boxes, EvenDecomposition(grid, dims[0], dims[1], dims[2]));
    }
    if (static_cast<int>(boxes.size()) != size_) {
      return InvalidArgument("decomposition has " + std::to_string(boxes.size()) + " boxes for " +
                             std::to_string(size_) + " ranks");
    }
    VOPT_RETURN_IF_ERROR(ValidateDecomposition(grid, boxes));
    auto v = std::make_shared<detail::BrickVolume>();
    v->grid = grid;
    v->boxes = std::move(boxes);
    v->owned = v->boxes[rank_];
    detail::CopyFromWhole(volume, v.get());
    return Finish(std::move(v), nan_policy);
  }

  StatusOr<std::shared_ptr<const ResidentVolume>> UploadBrick(const Brick& brick,
                                                              NanPolicy nan_policy) override {
    Status local;
    if (brick.data.size() != brick.box.count()) {
      local = InvalidArgument("brick " + ToString(brick.box) + " needs " + std::to_string(brick.box.count()) +
                              " values but " + std::to_string(brick.data.size()) + " were given");
    }
    VOPT_RETURN_IF_ERROR(detail::AgreeStatus(comm_, local));
    VOPT_RETURN_IF_ERROR(CheckSame(comm_, "the global grid (dims and spacing)", &brick.grid, sizeof brick.grid));
    int mine[6] = {brick.box.x0, brick.box.y0, brick.box.z0, brick.box.nx, brick.box.ny, brick.box.nz};
    std::vector<int> all(6 * size_);
    MPI_Allgather(mine, 6, MPI_INT, all.data(), 6, MPI_INT, comm_);
    auto v = std::make_shared<detail::BrickVolume>();
    v->grid = brick.grid;
    for (int r = 0; r < size_; ++r) {
      const int* b = &all[6 * r];
      v->boxes.push_back({b[0], b[1], b[2], b[3], b[4], b[5]});
    }
    VOPT_RETURN_IF_ERROR(ValidateDecomposition(v->grid, v->boxes));
    v->owned = brick.box;
    VOPT_RETURN_IF_ERROR(detail::ExchangeGhosts(comm_, rank_, brick.data, v.get()));
    return Finish(std::move(v), nan_policy);
  }

  StatusOr<std::vector<ViewResult>> EvaluateViews(const ResidentVolume& volume, const ViewConfig& config,
                                                  std::span<const Pose> poses,
                                                  const EvalControl& control) override {
    const auto t = Clock::now();
    std::vector<detail::SparseHistogram> hist;
    std::vector<uint64_t> counters;
    VOPT_RETURN_IF_ERROR(Evaluate(volume, config, poses, control, &hist, &counters));
    std::vector<ViewResult> results = Results(hist, counters, config, poses, MsSince(t));
    if (control.progress) control.progress(poses.size(), poses.size());
    return results;
  }

  StatusOr<JointHistogram> ViewHistogram(const ResidentVolume& volume, const ViewConfig& config, Pose pose,
                                         ViewResult* result) override {
    const auto t = Clock::now();
    std::vector<detail::SparseHistogram> hist;
    std::vector<uint64_t> counters;
    VOPT_RETURN_IF_ERROR(Evaluate(volume, config, std::span(&pose, 1), {}, &hist, &counters));
    if (result != nullptr) *result = Results(hist, counters, config, std::span(&pose, 1), MsSince(t))[0];
    JointHistogram h;
    const int l = config.metric.colour_levels;
    h.value_bins = config.metric.value_bins;
    h.colour_bins = l * l * l;
    h.counts.assign(static_cast<size_t>(h.value_bins) * h.colour_bins, 0);
    for (size_t c = 0; c < hist[0].cells.size(); ++c) h.counts[hist[0].cells[c]] = hist[0].counts[c];
    return h;
  }

  StatusOr<Image> Render(const ResidentVolume& volume, const ViewConfig& config, Pose pose,
                         const EvalControl& control) override {
    VOPT_ASSIGN_OR_RETURN(const detail::BrickVolume* v, Prepare(volume, config, std::span(&pose, 1), control));
    kernels::MarchParams params = Params(*v, config);
    const kernels::CameraFrame frame = MakeCameraFrame(*v, config.camera, CanonicalPose(pose));
    detail::ChainOutput out;
    detail::RunChain(comm_, NextTag(), *v, params, std::span(&frame, 1), /*keep_final=*/true, &out);
    last_ = out.stats;
    Image img;
    img.width = frame.width;
    img.height = frame.height;
    img.rgba.assign(static_cast<size_t>(img.width) * img.height * 4, 0);
    for (size_t px = 0; px < out.final_rgb.size(); ++px) {
      const auto& c = out.final_rgb[px];
      PixelRgba8(c[0], c[1], c[2], 1.0f, /*transparent=*/false, &img.rgba[px * 4]);  // alpha 255 on every rank
    }
    // Each pixel's colour comes from the one rank that ended its ray (zero
    // elsewhere): the maximum over the ranks is that colour.
    MPI_Allreduce(MPI_IN_PLACE, img.rgba.data(), static_cast<int>(img.rgba.size()), MPI_UNSIGNED_CHAR,
                  MPI_MAX, comm_);
    return img;
  }

  MemoryInfo Memory() const override { return {}; }

 private:
  StatusOr<std::shared_ptr<const ResidentVolume>> Finish(std::shared_ptr<detail::BrickVolume> v,
                                                         NanPolicy nan_policy) {
    VOPT_RETURN_IF_ERROR(detail::Describe(comm_, nan_policy, v.get()));
    v->owners = std::make_shared<detail::CellOwners>(v->grid, v->boxes);
    return std::shared_ptr<const ResidentVolume>(std::move(v));
  }

  Status CheckSame(MPI_Comm comm, const std::string& what, const void* bytes, int n) {
    return detail::CheckSame(comm, what, bytes, n);
  }

  int NextTag() { return 100 + static_cast<int>(calls_++ % 1000); }

  // The checks every collective evaluation starts with, agreed over the ranks.
  StatusOr<const detail::BrickVolume*> Prepare(const ResidentVolume& volume, const ViewConfig& config,
                                               std::span<const Pose> poses, const EvalControl& control) {
    const auto* v = dynamic_cast<const detail::BrickVolume*>(&volume);
    Status local = ValidateViewConfig(config);
    if (v == nullptr) local = FailedPrecondition("volume was not uploaded to the mpi engine");
    if (local.ok() && config.camera.transparent) {
      local = Unimplemented("a transparent render is unavailable on the mpi engine: its ranks exchange colour only");
    }
    if (local.ok() && config.metric.view_metric != ViewMetric::kDataColourMi) {
      local = Unimplemented(std::string("metric ") + ToString(config.metric.view_metric) +
                            " unavailable on the mpi engine: it computes data_colour_mi only (the other metrics "
                            "count whole pixels, which no rank holds)");
    }
    if (local.ok() && control.cancelled && control.cancelled()) local = Cancelled("evaluation cancelled");
    VOPT_RETURN_IF_ERROR(detail::AgreeStatus(comm_, local));
    const uint64_t digest = DigestOf(config, poses);
    VOPT_RETURN_IF_ERROR(CheckSame(comm_, "the view configuration and poses", &digest, sizeof digest));
    return v;
  }

  kernels::MarchParams Params(const detail::BrickVolume& v, const ViewConfig& config) {
    kernels::MarchParams params = MakeMarchParams(v, config);
    tf_.clear();
    for (const auto& e : config.tf.table) tf_.push_back({e[0], e[1], e[2], e[3]});
    params.tf = tf_.data();
    skip_ = BrickSkipTable(v, config);
    if (skip_ && !skip_->empty()) {
      params.brick_skip = skip_->data();
      params.bx0 = v.bx0;
      params.by0 = v.by0;
      params.bz0 = v.bz0;
    }
    return params;
  }

  Status Evaluate(const ResidentVolume& volume, const ViewConfig& config, std::span<const Pose> poses,
                  const EvalControl& control, std::vector<detail::SparseHistogram>* hist,
                  std::vector<uint64_t>* counters) {
    VOPT_ASSIGN_OR_RETURN(const detail::BrickVolume* v, Prepare(volume, config, poses, control));
    const kernels::MarchParams params = Params(*v, config);
    std::vector<kernels::CameraFrame> frames;
    frames.reserve(poses.size());
    for (const Pose& p : poses) frames.push_back(MakeCameraFrame(*v, config.camera, CanonicalPose(p)));
    // Rays are numbered view * pixels + pixel in 32 bits, and each rank
    // indexes its segments by ray: at most 2^26 rays (256 MiB of index) go
    // in one exchange, larger batches in several.
    const size_t pixels = static_cast<size_t>(config.camera.width) * config.camera.height;
    const size_t per_exchange = std::max<size_t>(1, (size_t{1} << 26) / std::max<size_t>(1, pixels));
    hist->clear();
    counters->clear();
    ExchangeStats total;
    for (size_t first = 0; first < frames.size(); first += per_exchange) {
      const size_t count = std::min(per_exchange, frames.size() - first);
      detail::ChainOutput out;
      detail::RunChain(comm_, NextTag(), *v, params, std::span(frames).subspan(first, count), /*keep_final=*/false,
                       &out);
      const auto t_reduce = Clock::now();
      std::vector<uint64_t> part(2 * count);
      for (size_t i = 0; i < count; ++i) {
        part[2 * i] = out.marched[i];
        part[2 * i + 1] = out.skipped[i];
      }
      detail::AllreduceHistograms(comm_, &out.hist, &part, 2, &out.stats.reduce_bytes);
      out.stats.reduce_ms = MsSince(t_reduce);
      for (auto& h : out.hist) hist->push_back(std::move(h));
      counters->insert(counters->end(), part.begin(), part.end());
      total.segments += out.stats.segments;
      total.state_messages += out.stats.state_messages;
      total.state_bytes += out.stats.state_bytes;
      total.reduce_bytes += out.stats.reduce_bytes;
      total.rounds += out.stats.rounds;
      total.march_ms += out.stats.march_ms;
      total.exchange_ms += out.stats.exchange_ms;
      total.reduce_ms += out.stats.reduce_ms;
    }
    last_ = total;
    return Status::Ok();
  }

  // MI of the reduced histograms, computed the same way on every rank.
  static std::vector<ViewResult> Results(const std::vector<detail::SparseHistogram>& hist,
                                         const std::vector<uint64_t>& counters, const ViewConfig& config,
                                         std::span<const Pose> poses, double batch_ms) {
    const int l = config.metric.colour_levels;
    const int colour_bins = l * l * l;
    std::vector<uint64_t> dense(static_cast<size_t>(config.metric.value_bins) * colour_bins, 0);
    std::vector<ViewResult> results(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
      for (size_t c = 0; c < hist[i].cells.size(); ++c) dense[hist[i].cells[c]] = hist[i].counts[c];
      ViewResult& r = results[i];
      r.pose = CanonicalPose(poses[i]);
      r.mi = ComputeMi(dense.data(), config.metric.value_bins, colour_bins, config.metric,
                       &hist[i].cells);
      r.samples_marched = counters[2 * i];
      r.samples_skipped = counters[2 * i + 1];
      r.elapsed_ms = batch_ms / static_cast<double>(poses.size());
      for (uint32_t cell : hist[i].cells) dense[cell] = 0;
    }
    return results;
  }

  MpiEngineOptions options_;
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, size_ = 1;
  uint64_t calls_ = 0;
  ExchangeStats last_;
  std::vector<kernels::Rgba> tf_;
  std::shared_ptr<const std::vector<uint8_t>> skip_;
};

}  // namespace

Status AgreeStatus(MPI_Comm comm, const Status& local) { return detail::AgreeStatus(comm, local); }

StatusOr<std::unique_ptr<MpiEngine>> CreateMpiEngine(MPI_Comm comm, const MpiEngineOptions& options) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) return FailedPrecondition("CreateMpiEngine: MPI_Init has not been called");
  auto engine = std::make_unique<MpiEngineImpl>(comm, options);
  Status local;
  if (!options.decomposition.empty() && static_cast<int>(options.decomposition.size()) != engine->size()) {
    local = InvalidArgument("decomposition has " + std::to_string(options.decomposition.size()) +
                            " boxes for " + std::to_string(engine->size()) + " ranks");
  }
  VOPT_RETURN_IF_ERROR(detail::AgreeStatus(engine->comm(), local));
  return std::unique_ptr<MpiEngine>(std::move(engine));
}

}  // namespace vopt::engine::mpi
