// Stress (issue 5), the slow case: a single view with more than 2^32 counted
// samples on the CPU engine (~4.4e9 samples; about two minutes on two shared
// cores). Labelled "slow": `ctest -LE slow` leaves it out.
#include <gtest/gtest.h>

#include <cstdint>
#include <cmath>
#include <cstdlib>

#include "kernels/march.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/metric.h"

namespace vopt {
namespace {

using namespace engine;

// A view with more than 2^32 counted samples (docs/spec.md §4: 64-bit counts). A
// 3x3x3 constant volume, count = ALL with a TF of zero opacity (every sample
// counts, none composites: the cheapest sample there is), the smallest step
// (0.001) and a 1536^2 image from the bounding sphere (the box fills the
// image), so ~4.5e9 samples. N must equal the independent count: the sum over pixels
// of SampleCount along each pixel's ray (kernels' PixelRay / IntersectBox,
// i.e. the same rays, counted without the histogram), and exceed 2^32.
TEST(Stress, MoreThanTwoToThe32Samples) {
  auto e = std::move(CreateEngine(EngineKind::kCpu)).value();
  Volume vol;
  vol.nx = vol.ny = vol.nz = 3;
  vol.data.assign(27, 1.0f);
  auto up = e->Upload(vol, NanPolicy::kReject).value();
  ViewConfig c;
  const char* env = std::getenv("VOPT_STRESS_2POW32_SIZE");  // for timing it
  c.camera.width = c.camera.height = env ? std::atoi(env) : 1536;
  c.camera.distance = 1.0;
  c.camera.fov_y_deg = 40.0;
  c.metric.step_factor = 0.001;
  c.metric.count = CountMode::kAll;
  c.metric.empty_space_skipping = false;
  c.metric.value_bins = 2;
  c.metric.colour_levels = 2;
  TransferFunctionSpec tf;
  tf.points = {{0.0, {0.5, 0.5, 0.5, 0.0}}, {1.0, {0.5, 0.5, 0.5, 0.0}}};
  c.tf = BuildTransferFunction(tf).value();
  const Pose pose{0.3, 0.2};
  const auto r = e->EvaluateViews(*up, c, std::span(&pose, 1)).value();
  const auto frame = MakeCameraFrame(*up, c.camera, CanonicalPose(pose));
  const auto params = MakeMarchParams(*up, c);
  uint64_t expected = 0;
  for (int j = 0; j < c.camera.height; ++j) {
    for (int i = 0; i < c.camera.width; ++i) {
      const kernels::Ray ray = kernels::PixelSampleRay(frame, params, i, j);  // with the pixel's offset
      float t0, t1;
      if (!kernels::IntersectBox(ray, kernels::Vec3{0, 0, 0}, params.box_hi, &t0, &t1)) continue;
      expected += static_cast<uint64_t>(kernels::SampleCount(t0, t1, params.step, ray.offset));
    }
  }
  ASSERT_TRUE(std::isfinite(r[0].mi.mi_bits));
  if (!env) EXPECT_GT(expected, uint64_t{1} << 32);
  EXPECT_EQ(r[0].mi.samples, expected);
  EXPECT_EQ(r[0].samples_marched + r[0].samples_skipped, expected);
  EXPECT_EQ(r[0].mi.mi_bits, 0.0);  // one value bin, one (black) colour: H(X) = H(Y) = 0
  EXPECT_EQ(r[0].mi.occupied_cells, 1u);
}

}  // namespace
}  // namespace vopt
