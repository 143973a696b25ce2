// The in situ call (vopt/engine/mpi_best_view.h and its C form,
// vopt/engine/vopt_mpi.h).
#include <cstring>

#include "vopt/engine/metric.h"
#include "vopt/engine/mpi_best_view.h"
#include "vopt/engine/optimiser_table.h"
#include "vopt/engine/vopt_mpi.h"

namespace vopt::engine::mpi {

StatusOr<BestViewResult> BestView(MPI_Comm comm, const Brick& brick, const ViewConfig& config,
                                  const OptimiserOptions& options, NanPolicy nan_policy) {
  VOPT_ASSIGN_OR_RETURN(std::unique_ptr<MpiEngine> engine, CreateMpiEngine(comm));
  VOPT_ASSIGN_OR_RETURN(std::shared_ptr<const ResidentVolume> volume, engine->UploadBrick(brick, nan_policy));
  VOPT_RETURN_IF_ERROR(ValidateOptimiserOptions(options));
  auto evaluate = [&](std::span<const Pose> poses) { return engine->EvaluateViews(*volume, config, poses); };
  const ViewConfig scan_config = ScanConfig(config, options);
  BatchEvaluator scan_evaluate = nullptr;
  if (options.scan_width > 0) {
    scan_evaluate = [&](std::span<const Pose> poses) { return engine->EvaluateViews(*volume, scan_config, poses); };
  }
  return FindBestView(evaluate, options, scan_evaluate);
}

}  // namespace vopt::engine::mpi

using namespace vopt::engine;

extern "C" vopt_mpi_config vopt_mpi_default_config(void) {
  const ViewConfig c;
  const OptimiserOptions o;
  vopt_mpi_config r;
  r.width = c.camera.width;
  r.height = c.camera.height;
  r.value_bins = c.metric.value_bins;
  r.colour_levels = c.metric.colour_levels;
  r.step_factor = c.metric.step_factor;
  r.count_all = 0;
  r.colour_sample = 0;
  r.ert = c.metric.ert;
  r.nan_empty = 0;
  r.coarse_views = o.coarse_views;
  r.plane_views = o.plane_views;
  r.starts = o.starts;
  r.max_evals = o.max_evals;
  r.tf_points = nullptr;
  r.tf_point_count = 0;
  return r;
}

extern "C" int vopt_mpi_best_view(MPI_Comm comm, const float* data, vopt_mpi_box box, vopt_mpi_grid grid,
                                  const vopt_mpi_config* config, vopt_mpi_pose* out, char* error,
                                  size_t error_size) {
  return vopt_mpi_best_view_with(comm, data, box, grid, config, nullptr, out, error, error_size);
}

extern "C" int vopt_mpi_best_view_with(MPI_Comm comm, const float* data, vopt_mpi_box box, vopt_mpi_grid grid,
                                       const vopt_mpi_config* config, const char* search, vopt_mpi_pose* out,
                                       char* error, size_t error_size) {
  auto fail = [&](const Status& s) {
    if (error != nullptr && error_size > 0) {
      const std::string m = s.ToString();
      const size_t n = std::min(error_size - 1, m.size());
      memcpy(error, m.data(), n);
      error[n] = '\0';
    }
    return static_cast<int>(s.code());
  };
  const vopt_mpi_config c = config != nullptr ? *config : vopt_mpi_default_config();
  TransferFunctionSpec spec = DefaultTransferFunctionSpec();
  if (c.tf_point_count > 0) {
    spec.points.clear();
    for (int i = 0; i < c.tf_point_count; ++i) {
      const double* p = c.tf_points + 5 * i;
      spec.points.push_back({p[0], {p[1], p[2], p[3], p[4]}});
    }
  }
  // Every rank builds the table (the same on each); an error is every rank's.
  StatusOr<TransferFunction> tf = BuildTransferFunction(spec);
  if (!tf.ok()) return fail(tf.status());
  ViewConfig view;
  view.tf = *tf;
  view.camera.width = c.width;
  view.camera.height = c.height;
  view.metric.value_bins = c.value_bins;
  view.metric.colour_levels = c.colour_levels;
  view.metric.step_factor = c.step_factor;
  view.metric.count = c.count_all ? CountMode::kAll : CountMode::kVisible;
  view.metric.colour = c.colour_sample ? ColourMode::kSample : ColourMode::kComposite;
  view.metric.ert = c.ert;
  view.metric.nan_policy = c.nan_empty ? NanPolicy::kEmpty : NanPolicy::kReject;
  OptimiserOptions options;
  options.coarse_views = c.coarse_views;
  options.plane_views = c.plane_views;
  options.starts = c.starts;
  options.max_evals = c.max_evals;
  if (search != nullptr) {
    OptimiserOverrides given;
    if (Status st = ParseOptimiserText(search, &given, "search"); !st.ok()) return fail(st);
    options = ApplyOverrides(options, given);
  }
  const mpi::Brick brick{{grid.nx, grid.ny, grid.nz, grid.sx, grid.sy, grid.sz},
                         {box.x0, box.y0, box.z0, box.nx, box.ny, box.nz},
                         {data, static_cast<size_t>(box.nx) * box.ny * box.nz}};
  StatusOr<BestViewResult> r = mpi::BestView(comm, brick, view, options, view.metric.nan_policy);
  if (!r.ok()) return fail(r.status());
  out->theta = r->pose.theta;
  out->phi = r->pose.phi;
  out->mi_bits = r->best.mi.mi_bits;
  out->evaluations = r->evaluations;
  return 0;
}
