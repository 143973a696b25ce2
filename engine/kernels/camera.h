// docs/spec.md §2: the pinhole camera, one ray per pixel, and docs/spec.md §3's slab test.
#pragma once

#include "hd.h"

namespace vopt::kernels {

// The per-view camera, computed on the host in double (MakeCameraFrame in
// engine/src/camera_frame.cc) and rounded once to float, so both engines
// start every ray from the same bits.
struct CameraFrame {
  Vec3 eye;
  Vec3 fwd;
  Vec3 right;
  Vec3 up;
  float tan_half_fov;  // a = tan(fov_y / 2)
  float aspect;        // W / H
  int width;
  int height;
};

struct Ray {
  Vec3 origin;
  Vec3 dir;             // unit length
  float offset = 0.5f;  // u of docs/spec.md §3: samples at t0 + (k + u) Delta
};

// Pixel (i, j): column i from the left, row j from the top.
VOPT_HD Ray PixelRay(const CameraFrame& c, int i, int j) {
  const float u = (2.0f * (static_cast<float>(i) + 0.5f) / static_cast<float>(c.width) - 1.0f) *
                  c.tan_half_fov * c.aspect;
  const float w = (1.0f - 2.0f * (static_cast<float>(j) + 0.5f) / static_cast<float>(c.height)) *
                  c.tan_half_fov;
  const Vec3 d = c.fwd + u * c.right + w * c.up;
  return {c.eye, Normalize(d)};
}

// Intersects the ray with the box [lo, hi]; returns false when it misses.
// t0 is clamped at 0 (a camera inside the box starts at the eye).
VOPT_HD bool IntersectBox(const Ray& r, Vec3 lo, Vec3 hi, float* t0, float* t1) {
  float tn = 0.0f;
  float tf = 3.402823466e38f;
  const float o[3] = {r.origin.x, r.origin.y, r.origin.z};
  const float d[3] = {r.dir.x, r.dir.y, r.dir.z};
  const float l[3] = {lo.x, lo.y, lo.z};
  const float h[3] = {hi.x, hi.y, hi.z};
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0f) {
      if (o[a] < l[a] || o[a] > h[a]) return false;
      continue;
    }
    const float inv = 1.0f / d[a];
    float ta = (l[a] - o[a]) * inv;
    float tb = (h[a] - o[a]) * inv;
    if (ta > tb) {
      const float s = ta;
      ta = tb;
      tb = s;
    }
    tn = MaxF(tn, ta);
    tf = MinF(tf, tb);
  }
  if (!(tn < tf)) return false;
  *t0 = tn;
  *t1 = tf;
  return true;
}

}  // namespace vopt::kernels
