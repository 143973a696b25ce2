/* The C API from C: create a scene, push a few timesteps of a moving blob
 * asynchronously, and read back the steering pose.
 *
 *   c_api_example [ADDRESS]     (default $VOPT_SERVER)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "vopt/client/c_api.h"

int main(int argc, char** argv) {
  const char* address = argc > 1 ? argv[1] : NULL;
  vopt_client* c = vopt_connect(address, NULL);
  if (!c) {
    fprintf(stderr, "c_api_example: %s\n", vopt_last_error(NULL));
    return 1;
  }
  vopt_scene_options o;
  vopt_scene_options_init(&o);
  o.width = o.height = 32;
  o.max_evals = 12; /* Nelder-Mead, after the 8-view scan: 20 in all */
  o.coarse_views = 8;
  o.starts = 1;
  o.auto_best_view = 0;
  int rc = vopt_create_scene(c, "c-example", &o, 1);
  if (rc) {
    fprintf(stderr, "c_api_example: create: %s\n", vopt_last_error(c));
    return 1;
  }
  const int n = 16;
  float* field = malloc(sizeof(float) * n * n * n);
  vopt_async* a = vopt_async_open(c, "c-example", 2, VOPT_BLOCK);
  for (int step = 0; step < 3; ++step) {
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const double x = (i - 4.0 - 2.0 * step) / n, y = (j - 8.0) / n, z = (k - 8.0) / n;
          field[i + n * (j + n * k)] = (float)exp(-30.0 * (x * x + 2.0 * y * y + z * z));
        }
    /* node (0,0,0) at world (-8, -8, 100): camera terms come back there */
    rc = vopt_async_push_origin(a, step, field, VOPT_F32, n, n, n, 1.0, 1.0, 1.0, -8.0, -8.0, 100.0);
    if (rc) {
      fprintf(stderr, "c_api_example: push: %s\n", vopt_last_error(c));
      return 1;
    }
  }
  rc = vopt_async_flush(a);
  int64_t pushed = 0, dropped = 0, failed = 0;
  vopt_async_counts(a, &pushed, &dropped, &failed);
  vopt_async_close(a);
  if (rc || failed) {
    fprintf(stderr, "c_api_example: async push failed: %s\n", vopt_last_error(c));
    return 1;
  }
  double theta = 0, phi = 0, mi = 0;
  vopt_camera cam;
  vopt_confidence sure;
  rc = vopt_best_view_confidence(c, "c-example", &theta, &phi, &mi, &cam, &sure);
  if (rc) {
    fprintf(stderr, "c_api_example: best view: %s\n", vopt_last_error(c));
    return 1;
  }
  /* How sure the answer is (docs/spec.md §6): a noise floor, and the lead
   * over the best view a basin away where the search evaluated one. */
  if (!(sure.noise_bits >= 0.0) || (sure.has_margin != 0 && sure.has_margin != 1)) {
    fprintf(stderr, "c_api_example: unexpected confidence (noise %g, has_margin %d)\n", sure.noise_bits,
            sure.has_margin);
    return 1;
  }
  if (sure.has_margin) {
    printf("noise %.6f bits, margin %.6f bits\n", sure.noise_bits, sure.margin_bits);
  } else {
    printf("noise %.6f bits, no margin\n", sure.noise_bits);
  }
  double mi0 = 0;
  rc = vopt_evaluate(c, "c-example", 0.0, 0.0, &mi0);
  if (rc) {
    fprintf(stderr, "c_api_example: evaluate: %s\n", vopt_last_error(c));
    return 1;
  }
  printf("pushed %lld timesteps; best view theta %.4f phi %.4f MI %.4f bits (front view %.4f)\n",
         (long long)pushed, theta, phi, mi, mi0);
  printf("camera: eye (%.4f, %.4f, %.4f) focal point (%.4f, %.4f, %.4f) view-up (%.4f, %.4f, %.4f) "
         "view angle %.1f deg\n",
         cam.eye[0], cam.eye[1], cam.eye[2], cam.focal_point[0], cam.focal_point[1], cam.focal_point[2],
         cam.view_up[0], cam.view_up[1], cam.view_up[2], cam.view_angle_deg);
  /* The box of 16^3 nodes at spacing 1 is 15 wide: its centre, the focal
   * point, is the origin + 7.5 on every axis. */
  if (fabs(cam.focal_point[0] + 0.5) > 1e-9 || fabs(cam.focal_point[1] + 0.5) > 1e-9 ||
      fabs(cam.focal_point[2] - 107.5) > 1e-9 || cam.view_angle_deg != 30.0) {
    fprintf(stderr, "c_api_example: unexpected camera terms\n");
    return 1;
  }
  rc = vopt_push(c, "no-such-scene", 0, field, VOPT_F32, n, n, n, 1, 1, 1);
  if (rc != 5) {
    fprintf(stderr, "c_api_example: expected NOT_FOUND (5) for an unknown scene, got %d\n", rc);
    return 1;
  }
  vopt_delete_scene(c, "c-example");
  free(field);
  vopt_close(c);
  return 0;
}
