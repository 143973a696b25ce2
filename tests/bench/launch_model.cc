// A model of one march launch on the GPU, run on the CPU: which block shape
// and tile order end a launch of few views soonest (a Nelder-Mead round is
// one or two views). No GPU needed; its predictions are checked against
// gpu_bench's small-batch lines (docs/gpu.md).
//
//   launch_model [--volume synth|ironprot] [--size N] [--image N] [--batch-ms MS] [--search]
//
// --search also predicts the default best-view search: the CPU engine runs
// it (the exact path gives the GPU the same views, bit for bit), and each of
// its batches is one modelled launch plus 0.12 ms per batch for the rest of
// the round (run 3: 40.3 ms wall less 36.5 ms kernel over 32 rounds).
//
// Per ray, the marched samples of kernels::MarchRay (+4 for the ray's
// setup) on the benchmark's synthetic N^3 volume; a warp costs its longest
// ray (synth: the benchmark's synthetic field; ironprot: ironprot upsampled
// to N^3, as gpu_bench's ironprot-upN). Each of 132 SMs holds 1024 threads of blocks; a block keeps its slot
// until its last warp ends; blocks are handed out in grid order to the
// first free slot. The live warps of an SM share its issue rate P equally,
// and one warp goes no faster than P / 8. P is calibrated so that a batch of
// 8 views at 256-thread blocks in row order takes --batch-ms per view (run
// 3: 0.298 ms for synth256 at 512^2).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_volumes.h"
#include "kernels/march.h"
#include "test_util.h"
#include "vopt/engine/engine.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/optimiser.h"
#include "vopt/engine/view_sets.h"

namespace {

using namespace vopt::engine;
namespace vk = vopt::kernels;

constexpr int kSms = 132;
constexpr int kThreadsPerSm = 1024;

// Marched samples per pixel of one view (the exact path's march).
std::vector<double> RayWork(const ResidentVolume& resident, const Volume& host, const ViewConfig& c, Pose pose) {
  vk::MarchParams p = MakeMarchParams(resident, c);
  std::vector<vk::Rgba> tf;
  for (const auto& e : c.tf.table) tf.push_back({e[0], e[1], e[2], e[3]});
  p.tf = tf.data();
  const auto skip = BrickSkipTable(resident, c);
  p.brick_skip = skip ? skip->data() : nullptr;
  const vk::CameraFrame f = MakeCameraFrame(resident, c.camera, CanonicalPose(pose));
  vk::TrilinearSampler sampler;
  sampler.volume = {host.data.data(), host.nx, host.ny, host.nz};
  const int w = c.camera.width, h = c.camera.height;
  std::vector<double> work(static_cast<size_t>(w) * h);
  vopt::bench::ParallelFor(h, [&](int j) {
    for (int i = 0; i < w; ++i) {
      vk::NullSink sink;
      work[static_cast<size_t>(j) * w + i] = vk::MarchRay(p, sampler, vk::PixelRay(f, i, j), sink).marched + 4.0;
    }
  });
  return work;
}

struct Block {
  std::vector<double> warps;  // each warp's cost: its longest ray
};

// One view's blocks in launch order, as MarchKernel maps them to pixels.
std::vector<Block> ViewBlocks(const std::vector<double>& work, int w, int h, int threads, bool centre) {
  const int tw = TileWidth(threads), th = threads / tw;
  const int tx = (w + tw - 1) / tw, ty = (h + th - 1) / th;
  std::vector<int> order(static_cast<size_t>(tx) * ty);
  for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  if (centre) order = CentreFirstTileOrder(tx, ty, tw, th);
  std::vector<Block> blocks;
  for (int t : order) {
    Block b;
    for (int warp = 0; warp < threads / 32; ++warp) {
      double m = 0.0;
      for (int lane = 0; lane < 32; ++lane) {
        const int i = (t % tx) * tw + (warp % (tw / 8)) * 8 + (lane & 7);
        const int j = (t / tx) * th + (warp / (tw / 8)) * 4 + (lane >> 3);
        if (i < w && j < h) m = std::max(m, work[static_cast<size_t>(j) * w + i]);
      }
      b.warps.push_back(m);
    }
    blocks.push_back(std::move(b));
  }
  return blocks;
}

// Launch time (ms) of `blocks` with issue rate p_sm per SM (cost units / ms).
double SimulateLaunch(const std::vector<Block>& blocks, int threads, double p_sm) {
  const int slots = kThreadsPerSm / threads;
  std::vector<std::vector<std::vector<double>>> sm(kSms);  // resident blocks' warps left
  size_t next = 0;
  for (int s = 0; s < slots; ++s) {
    for (int m = 0; m < kSms && next < blocks.size(); ++m) sm[m].push_back(blocks[next++].warps);
  }
  double t = 0.0;
  std::vector<double> rate(kSms);
  while (true) {
    double dt = 1e300;
    for (int m = 0; m < kSms; ++m) {
      int live = 0;
      for (const auto& b : sm[m]) live += static_cast<int>(std::count_if(b.begin(), b.end(), [](double x) { return x > 0; }));
      rate[m] = live ? std::min(p_sm / 8.0, p_sm / live) : 0.0;
      for (const auto& b : sm[m]) {
        for (double x : b) {
          if (x > 0) dt = std::min(dt, x / rate[m]);
        }
      }
    }
    if (dt == 1e300) return t;
    t += dt;
    for (int m = 0; m < kSms; ++m) {
      for (size_t k = 0; k < sm[m].size();) {
        bool done = true;
        for (double& x : sm[m][k]) {
          if (x > 0) {
            x -= dt * rate[m];
            if (x < 1e-9) x = 0.0;
          }
          done = done && x <= 0;
        }
        if (!done) {
          ++k;
        } else if (next < blocks.size()) {
          sm[m][k++] = blocks[next++].warps;
        } else {
          sm[m].erase(sm[m].begin() + static_cast<long>(k));
        }
      }
    }
  }
}

// A batch's blocks in launch order: view by view in row order; tile rank by
// tile rank across the views in centre order (as MarchKernel maps them).
std::vector<Block> Batch(const std::vector<std::vector<double>>& views, size_t n, int w, int h, int threads,
                         bool centre) {
  std::vector<std::vector<Block>> per_view;
  for (size_t v = 0; v < n; ++v) per_view.push_back(ViewBlocks(views[v], w, h, threads, centre));
  std::vector<Block> all;
  if (!centre) {
    for (auto& b : per_view) all.insert(all.end(), b.begin(), b.end());
  } else {
    for (size_t rank = 0; rank < per_view[0].size(); ++rank) {
      for (size_t v = 0; v < n; ++v) all.push_back(per_view[v][rank]);
    }
  }
  return all;
}

}  // namespace

int main(int argc, char** argv) {
  int size = 256, image = 512;
  double batch_ms = 0.298;
  bool search = false;
  std::string volume = "synth";
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--search") == 0) search = true;
    if (i + 1 >= argc) continue;
    if (std::strcmp(argv[i], "--size") == 0) size = std::atoi(argv[++i]);
    else if (std::strcmp(argv[i], "--image") == 0) image = std::atoi(argv[++i]);
    else if (std::strcmp(argv[i], "--batch-ms") == 0) batch_ms = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--volume") == 0) volume = argv[++i];
  }
  Volume host;
  if (volume == "ironprot") {
    auto src = ReadVolume(vopt::testing::DataPath("ironprot.nrrd"));
    if (!src.ok()) {
      std::fprintf(stderr, "launch_model: %s\n", src.status().ToString().c_str());
      return 1;
    }
    host = vopt::bench::Upsample(src.value(), size);
  } else if (volume == "synth") {
    host = vopt::bench::Synthetic(size);
  } else {
    std::fprintf(stderr, "launch_model: --volume %s invalid: expected synth or ironprot\n", volume.c_str());
    return 2;
  }
  auto engine = CreateEngine(EngineKind::kCpu).value();
  auto resident = engine->Upload(host, NanPolicy::kReject).value();
  ViewConfig c;
  auto spec = ReadTransferFunction(vopt::testing::DataPath("tf_rainbow.json"));
  c.tf = BuildTransferFunction(spec.ok() ? spec.value() : DefaultTransferFunctionSpec()).value();
  c.camera.width = c.camera.height = image;
  const auto poses = FibonacciViews(8);
  std::vector<std::vector<double>> views;
  for (const Pose& p : poses) views.push_back(RayWork(*resident, host, c, p));

  // Calibrate P on the 8-view batch (256 threads, row order).
  const auto calib = Batch(views, 8, image, image, 256, false);
  double p_sm = 0.0;
  for (const auto& b : calib) {
    for (double x : b.warps) p_sm += x;
  }
  p_sm /= kSms * batch_ms * 8;
  for (int it = 0; it < 5; ++it) p_sm *= SimulateLaunch(calib, 256, p_sm) / (batch_ms * 8);
  std::printf("%s%d at %d², P calibrated to %.3f ms per view in a batch of 8 (256 threads, row order)\n",
              volume == "synth" ? "synth" : "ironprot-up", size, image, batch_ms);
  std::printf("| block | order | 1 view ms | 2 views ms | 4 views ms |\n|---|---|---|---|---|\n");
  for (int threads : {256, 64, 32}) {
    for (bool centre : {false, true}) {
      double ms[3];
      int k = 0;
      for (size_t n : {1, 2, 4}) {
        double total = 0.0;  // over 8 / n disjoint batches of the 8 views
        for (size_t first = 0; first + n <= 8; first += n) {
          std::vector<std::vector<double>> some(views.begin() + first, views.begin() + first + n);
          total += SimulateLaunch(Batch(some, n, image, image, threads, centre), threads, p_sm);
        }
        ms[k++] = total / (8 / n);
      }
      std::printf("| %d | %s | %.3f | %.3f | %.3f |\n", threads, centre ? "centre" : "row", ms[0], ms[1], ms[2]);
    }
  }
  if (!search) return 0;

  // The default search, plain and speculative, batch by batch.
  std::printf("\n| block | order | search | batches | views | predicted ms |\n|---|---|---|---|---|---|\n");
  for (bool speculate : {false, true}) {
    std::vector<std::vector<Pose>> batches;
    BatchEvaluator eval = [&](std::span<const Pose> ps) {
      batches.emplace_back(ps.begin(), ps.end());
      return engine->EvaluateViews(*resident, c, ps);
    };
    OptimiserOptions o;
    o.speculate = speculate;
    const auto best = FindBestView(eval, o);
    if (!best.ok()) {
      std::fprintf(stderr, "search: %s\n", best.status().ToString().c_str());
      return 1;
    }
    std::vector<std::vector<std::vector<double>>> work;
    size_t views_total = 0;
    for (const auto& b : batches) {
      work.emplace_back();
      for (const Pose& p : b) work.back().push_back(RayWork(*resident, host, c, p));
      views_total += b.size();
    }
    for (int threads : {256, 64, 32}) {
      for (bool centre : {false, true}) {
        double ms = 0.0;
        for (const auto& w : work) ms += SimulateLaunch(Batch(w, w.size(), image, image, threads, centre), threads, p_sm) + 0.12;
        std::printf("| %d | %s | %s | %zu | %zu | %.1f |\n", threads, centre ? "centre" : "row",
                    speculate ? "speculate" : "plain", batches.size(), views_total, ms);
      }
    }
  }
  return 0;
}
