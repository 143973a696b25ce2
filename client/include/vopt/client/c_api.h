/* A plain C API over the vopt client library, for C and Fortran
 * simulations (Fortran: bind(C) interfaces over these functions; every
 * argument is a pointer, an int, an int64_t, a double or a NUL-terminated
 * string).
 *
 * Every function returning int returns 0 on success, else the gRPC status
 * code of the failure; vopt_last_error() then gives the message.
 */
#ifndef VOPT_CLIENT_C_API_H_
#define VOPT_CLIENT_C_API_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct vopt_client vopt_client;
typedef struct vopt_async vopt_async;

/* Element types of a pushed timestep. */
enum {
  VOPT_U8 = 1,
  VOPT_U16 = 2,
  VOPT_I16 = 3,
  VOPT_I32 = 4,
  VOPT_F32 = 5,
  VOPT_F64 = 6
};

/* Async push policies. */
enum { VOPT_BLOCK = 0, VOPT_DROP_OLDEST = 1 };

/* vopt_scene_options.binning (docs/spec.md §4): one histogram cell per
 * counted sample, or integer weights over the 2 x 8 cells around it. */
enum { VOPT_BINNING_NEAREST = 0, VOPT_BINNING_LINEAR = 1 };
/* vopt_scene_options.sample_offset (docs/spec.md §3): samples at the step's
 * centre, or at each pixel's R2 low-discrepancy offset. */
enum { VOPT_SAMPLE_OFFSET_CENTRE = 0, VOPT_SAMPLE_OFFSET_R2 = 1 };

/* A subset of the scene configuration; vopt_scene_options_init fills in
 * docs/spec.md's defaults. */
typedef struct vopt_scene_options {
  int width, height;        /* image, default 256 x 256 */
  double distance;          /* in bounding radii, default 4 */
  double fov_y_deg;         /* default 30 */
  int value_bins;           /* default 512 */
  int colour_levels;        /* default 8 */
  double step_factor;       /* default 0.5 */
  int nan_empty;            /* 1: NaN marks empty space (NaN policy EMPTY) */
  int fixed_range;          /* 1: use range_lo..range_hi for every timestep */
  double range_lo, range_hi;
  /* The search: -1 (the defaults) leaves the field to the server engine's
     default search (docs/accuracy: it differs between the CPU and CUDA
     engines). */
  int max_evals;            /* Nelder-Mead budget after the coarse scan */
  int coarse_views;         /* coarse scan views, always made in full (0: none) */
  int starts;               /* Nelder-Mead starts from the scan's basins */
  /* When the server searches after a push: 1 (default) while a watcher is
     connected, 2 after every push, 0 never. */
  int auto_best_view;
  /* Appended after the fields above, which keep their offsets (a program
     built against an older c_api.h, whose struct lacks these, must be
     rebuilt). The MI estimator is the spec's AUTO: Miller-Madow under
     nearest binning, plug-in under linear. */
  int binning;              /* VOPT_BINNING_LINEAR (init's default) or VOPT_BINNING_NEAREST */
  int sample_offset;        /* VOPT_SAMPLE_OFFSET_R2 (init's default) or VOPT_SAMPLE_OFFSET_CENTRE */
} vopt_scene_options;

void vopt_scene_options_init(vopt_scene_options* o);
/* vopt_create_scene refuses an unknown binning or sample_offset with
 * INVALID_ARGUMENT (3), vopt_last_error naming the field and the values. */

/* docs/spec.md §2's camera terms of a pose for other tools (VTK, ParaView),
 * in world coordinates (origin + index x spacing): position, focal point
 * (the box centre), unit view-up and the vertical view angle in degrees. */
typedef struct vopt_camera {
  double eye[3];
  double focal_point[3];
  double view_up[3];
  double view_angle_deg;
} vopt_camera;

/* address NULL or "": $VOPT_SERVER, else 127.0.0.1:50051; token NULL or "":
 * $VOPT_TOKEN. Returns NULL on failure (message in vopt_last_error(NULL)). */
vopt_client* vopt_connect(const char* address, const char* token);
/* The same over TLS: ca_file is the server's root certificate (PEM file;
 * NULL or "": plaintext, as vopt_connect); cert_file and key_file (PEM
 * files, both or neither; they need ca_file) are this client's certificate
 * and key for a server started with --tls-client-ca (mutual TLS). A bad
 * combination or an unreadable file: NULL, and vopt_last_error(NULL) names
 * the argument or the file. A server that refuses the certificate refuses
 * the first call (UNAVAILABLE, 14), not the connect. */
vopt_client* vopt_connect_tls(const char* address, const char* token, const char* ca_file,
                              const char* cert_file, const char* key_file);
void vopt_close(vopt_client* c);

/* The message of the last failure on this client (or of vopt_connect when c
 * is NULL); valid until the next call on c. */
const char* vopt_last_error(const vopt_client* c);

/* Creates the scene; ALREADY_EXISTS (6) when it exists and exist_ok is 0,
 * success when exist_ok is 1. */
int vopt_create_scene(vopt_client* c, const char* scene, const vopt_scene_options* o, int exist_ok);
/* The same with every search option by name (docs/interface.md, "Search
 * options": the option table's names and domains): `search` is NAME=VALUE
 * pairs separated by commas or spaces, e.g. "coarse_views=64, starts=4,
 * objective=minimize", applied over o's fields; NULL or "" for none. A
 * new option needs no new field here. An unknown name or a value outside
 * its domain is INVALID_ARGUMENT (3), vopt_last_error naming the pair. */
int vopt_create_scene_with(vopt_client* c, const char* scene, const vopt_scene_options* o, const char* search,
                           int exist_ok);
int vopt_delete_scene(vopt_client* c, const char* scene);

/* Pushes nx*ny*nz elements of dtype (x fastest) and waits until it landed. */
int vopt_push(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx,
              int ny, int nz, double sx, double sy, double sz);
/* The same with node (0,0,0) at world position (ox, oy, oz), finite
 * (vopt_push puts it at 0, 0, 0). */
int vopt_push_origin(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx,
                     int ny, int nz, double sx, double sy, double sz, double ox, double oy, double oz);
/* Steps never go backwards per scene: a step lower than the scene's latest
 * is FAILED_PRECONDITION (9), vopt_last_error naming both. This push (as
 * vopt_push_origin) replaces the scene's timestep with such a step instead,
 * e.g. a rerun from an earlier step. */
int vopt_push_replace(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx,
                      int ny, int nz, double sx, double sy, double sz, double ox, double oy, double oz);

/* One brick (nx*ny*nz elements, the brick's; each >= 1) of a timestep, at
 * offset (x0, y0, z0) of the global grid gnx*gny*gnz, to the rank of an MPI
 * service (vopt-server --mpi) that holds it; spacing and origin are the
 * global grid's. Waits until every rank's brick of the step landed, or the
 * brick is refused (docs/service.md "MPI service"). */
int vopt_push_brick(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx, int ny,
                    int nz, int x0, int y0, int z0, int gnx, int gny, int gnz, double sx, double sy, double sz,
                    double ox, double oy, double oz);

/* How sure a best-view answer is (docs/spec.md §6 "How sure an answer is"),
 * of the search that produced it. Fields may be appended at the end. */
typedef struct vopt_confidence {
  double noise_bits;   /* the largest MI change under four 0.1-degree moves of the answer:
                          views whose MIs differ by less are a tie at this image */
  double margin_bits;  /* the answer's lead over the best view evaluated at least a basin
                          separation away (positive: the answer is better); 0 when has_margin is 0 */
  int has_margin;      /* 1: margin_bits is set; 0: no view was evaluated that far away */
} vopt_confidence;

/* Best view of the current timestep (warm-started). Any output may be NULL. */
int vopt_best_view(vopt_client* c, const char* scene, double* theta, double* phi, double* mi_bits);
/* The same with the best pose's camera terms (camera may be NULL). */
int vopt_best_view_camera(vopt_client* c, const char* scene, double* theta, double* phi, double* mi_bits,
                          vopt_camera* camera);

/* The same with how sure the answer is (camera and confidence may be NULL). */
int vopt_best_view_confidence(vopt_client* c, const char* scene, double* theta, double* phi, double* mi_bits,
                              vopt_camera* camera, vopt_confidence* confidence);

/* One of the best distinct views (vopt_best_view_top). */
typedef struct vopt_view {
  double theta, phi, mi_bits;
  vopt_camera camera;
} vopt_view;

/* Best-N: a best-view search with the name=value optimiser options
 * `search` over the scene's (NULL or "": none; e.g. "top=4,
 * min_separation_deg=30"; docs/spec.md §6 "Best-N views"). Writes at most
 * `capacity` of its best distinct views into views, best first (the first
 * is the search's own answer), and how many it has into *count (may exceed
 * capacity; count may be NULL). A capacity below 0, or above 0 with views
 * NULL, is INVALID_ARGUMENT (3) naming it. */
int vopt_best_view_top(vopt_client* c, const char* scene, const char* search, vopt_view* views, int capacity,
                       int* count);

/* The metric of one pose. */
int vopt_evaluate(vopt_client* c, const char* scene, double theta, double phi, double* mi_bits);
/* The same with the pose's camera terms (camera may be NULL). */
int vopt_evaluate_camera(vopt_client* c, const char* scene, double theta, double phi, double* mi_bits,
                         vopt_camera* camera);

/* The latest steering pose the server computed after a push (no search
 * here): NOT_FOUND (5) when there is none yet. */
int vopt_latest_pose(vopt_client* c, const char* scene, int64_t* step, double* theta, double* phi,
                     double* mi_bits);
/* The same with the steering pose's camera terms (camera may be NULL). */
int vopt_latest_pose_camera(vopt_client* c, const char* scene, int64_t* step, double* theta, double* phi,
                            double* mi_bits, vopt_camera* camera);
/* The same with how sure its search's answer is (camera and confidence may
 * be NULL; noise 0 and no margin for a pose kept without a search). */
int vopt_latest_pose_confidence(vopt_client* c, const char* scene, int64_t* step, double* theta, double* phi,
                                double* mi_bits, vopt_camera* camera, vopt_confidence* confidence);

/* Renders a pose to a PNG file. */
int vopt_render_png(vopt_client* c, const char* scene, double theta, double phi, int width,
                    int height, const char* path);

/* Asynchronous pushes: a bounded queue drained by a thread of its own.
 * vopt_async_push copies the data and returns at once (VOPT_DROP_OLDEST) or
 * when there is room (VOPT_BLOCK). vopt_async_close flushes. */
vopt_async* vopt_async_open(vopt_client* c, const char* scene, int capacity, int policy);
int vopt_async_push(vopt_async* a, int64_t step, const void* data, int dtype, int nx, int ny,
                    int nz, double sx, double sy, double sz);
int vopt_async_push_origin(vopt_async* a, int64_t step, const void* data, int dtype, int nx, int ny,
                           int nz, double sx, double sy, double sz, double ox, double oy, double oz);
int vopt_async_flush(vopt_async* a); /* 0, or the code of the last failed push */
void vopt_async_counts(const vopt_async* a, int64_t* pushed, int64_t* dropped, int64_t* failed);
void vopt_async_close(vopt_async* a);

#ifdef __cplusplus
}
#endif

#endif /* VOPT_CLIENT_C_API_H_ */
