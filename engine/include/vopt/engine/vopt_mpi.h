/* The in situ call for C and Fortran-style callers: vopt_mpi_best_view.
 * Collective over comm; every rank passes its own brick, the same grid and
 * the same config. Not thread-safe: one thread per rank calls it. */
#ifndef VOPT_ENGINE_VOPT_MPI_H_
#define VOPT_ENGINE_VOPT_MPI_H_

#include <mpi.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Nodes [x0, x0 + nx) x [y0, y0 + ny) x [z0, z0 + nz) of the global grid. */
typedef struct {
  int x0, y0, z0;
  int nx, ny, nz;
} vopt_mpi_box;

typedef struct {
  int nx, ny, nz;   /* global nodes, each >= 2 */
  float sx, sy, sz; /* spacing, > 0 */
} vopt_mpi_grid;

typedef struct {
  int width, height;      /* image */
  int value_bins;         /* Bx */
  int colour_levels;      /* L */
  double step_factor;
  int count_all;          /* 0: count = VISIBLE, 1: ALL */
  int colour_sample;      /* 0: colour = COMPOSITE, 1: SAMPLE */
  double ert;             /* 0: off */
  int nan_empty;          /* 0: NaN refused, 1: NaN nodes are empty */
  int coarse_views;       /* the optimiser's scan, starts and budget */
  int plane_views;
  int starts;
  int max_evals;
  /* The transfer function: tf_point_count control points of 5 doubles
   * (x, r, g, b, a), or 0 for the built-in default. */
  const double* tf_points;
  int tf_point_count;
} vopt_mpi_config;

typedef struct {
  double theta, phi;  /* canonical, radians */
  double mi_bits;
  int evaluations;
} vopt_mpi_pose;

/* docs/spec.md's defaults. */
vopt_mpi_config vopt_mpi_default_config(void);

/* Returns 0 and fills *out on every rank, or the gRPC-numbered status code
 * with the message (naming the rank and the field) in error[0, error_size). */
int vopt_mpi_best_view(MPI_Comm comm, const float* data, vopt_mpi_box brick, vopt_mpi_grid grid,
                       const vopt_mpi_config* config, vopt_mpi_pose* out, char* error,
                       size_t error_size);

/* The same with every search option by name over config's (docs/interface.md
 * "Optimiser options": the option table's names and domains): `search` is
 * NAME=VALUE pairs separated by commas or spaces, e.g. "evals_per_start=12,
 * polish_evals=5"; NULL or "" for none. A new option needs no new field
 * here. An unknown name or a value outside its domain is INVALID_ARGUMENT
 * (3) on every rank, the message naming the pair. */
int vopt_mpi_best_view_with(MPI_Comm comm, const float* data, vopt_mpi_box brick, vopt_mpi_grid grid,
                            const vopt_mpi_config* config, const char* search, vopt_mpi_pose* out, char* error,
                            size_t error_size);

#ifdef __cplusplus
}
#endif

#endif  /* VOPT_ENGINE_VOPT_MPI_H_ */
