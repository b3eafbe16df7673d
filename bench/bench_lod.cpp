// Level of detail: what the automatic voxel size (one voxel per pixel at the patch) and the
// culling of rows outside the view save against a fixed finer voxel size, on the default
// scene and on a close-up of it. Run: build/bench/bench_lod (see docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include "scene/fiber_object.h"
#include "render/integrator.h"

using namespace knit;

namespace {
Scene scene(bool closeUp, double voxelMm) {
  Scene s = loadScene(std::string(KNIT_SCENES_DIR) + "/default.json");
  if (closeUp) {
    // About 3 x 3 stitches of the 12 x 12 patch fill the frame.
    s.camera.position = Eigen::Vector3d(21.6, 14.0, 30.0);
    s.camera.target = Eigen::Vector3d(21.6, 17.4, 0.0);
    s.camera.fovDeg = 20;
  }
  s.object.voxelSizeMm = voxelMm;  // 0 = auto
  return s;
}
}  // namespace

static void BM_Build(benchmark::State& state) {
  const bool closeUp = state.range(0) != 0;
  const double voxel = state.range(1) / 1000.0;
  Scene s = scene(closeUp, voxel);
  BuildStats st;
  size_t voxels = 0, bytes = 0, openPeak = 0;
  double renderSeconds = 0;
  for (auto _ : state) {
    FiberVolume v = buildFiberVolume(s, {}, &st);
    voxels = v.activeVoxelCount();
    bytes = v.memoryBytes();
    openPeak = v.peakOpenBlocks();
    RenderOptions o;
    o.spp = 1;
    o.threads = 2;
    RenderStats rs;
    renderScene(s.renderSpec(), v, o, &rs);
    renderSeconds = rs.seconds;
  }
  state.counters["voxel_mm"] = st.voxelSizeMm;
  state.counters["voxels"] = double(voxels);
  state.counters["grid_MiB"] = double(bytes) / 1048576.0;
  state.counters["rows_built"] = double(st.rows - st.rowsCulled);
  // The voxelizer's accumulation blocks open at once (FiberVolume::finalizeUnreached).
  state.counters["open_blocks_MiB"] = double(openPeak) * FiberVolume::accumulatorBytesPerBlock(false) / 1048576.0;
  state.counters["render_1spp_s"] = renderSeconds;
}
// {close-up?, voxel size in micrometers (0 = auto)}
BENCHMARK(BM_Build)->Args({0, 0})->Args({0, 47})->Args({1, 0})->Args({1, 20})->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
