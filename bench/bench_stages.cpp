// Times each stage of `knitrender scenes/default.json`: yarn fibers for one row, their
// deformation along the row's centerline, the whole patch build (fibers + voxelization), and
// path tracing at 1 spp. Run: build/bench/bench_stages (see docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include "core/random.h"
#include "render/integrator.h"
#include "scene/fiber_object.h"
#include "stitch/centerline.h"
#include "yarn/generator.h"

using namespace knit;

namespace {
const Scene& defaultScene() {
  static Scene s = loadScene(std::string(KNIT_SCENES_DIR) + "/default.json");
  return s;
}
const Centerline& firstRow() {
  static Centerline c(rowCenterline(defaultScene().object.pattern(), defaultScene().object.loopShape(), 0));
  return c;
}
void peakMemory(benchmark::State& state) {
  rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  state.counters["peak_rss_MiB"] = double(ru.ru_maxrss) / 1024.0;
}
}  // namespace

static void BM_YarnRow(benchmark::State& state) {
  const YarnParams& y = defaultScene().object.yarn;
  size_t vertices = 0;
  for (auto _ : state) {
    FiberSet f = generateYarn(y, firstRow().length(), 1);
    vertices = 0;
    for (const auto& fib : f) vertices += fib.points.size();
    benchmark::DoNotOptimize(f.data());
  }
  state.counters["fiber_vertices"] = double(vertices);
  state.counters["vertices_per_s"] = benchmark::Counter(double(vertices), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_YarnRow)->Unit(benchmark::kMillisecond);

static void BM_DeformRow(benchmark::State& state) {
  FiberSet f = generateYarn(defaultScene().object.yarn, firstRow().length(), 1);
  for (auto _ : state) {
    FiberSet g = deformAlong(f, firstRow());
    benchmark::DoNotOptimize(g.data());
  }
}
BENCHMARK(BM_DeformRow)->Unit(benchmark::kMillisecond);

static void BM_BuildPatch(benchmark::State& state) {
  BuildStats st;
  size_t voxels = 0, bytes = 0;
  for (auto _ : state) {
    FiberVolume v = buildFiberVolume(defaultScene(), {}, &st);
    voxels = v.activeVoxelCount();
    bytes = v.memoryBytes();
  }
  state.counters["voxels"] = double(voxels);
  state.counters["grid_MiB"] = double(bytes) / 1048576.0;
  state.counters["voxel_mm"] = st.voxelSizeMm;
  state.counters["yarn_s"] = st.secondsYarn;
  state.counters["deform_s"] = st.secondsDeform;
  state.counters["voxelize_s"] = st.secondsVoxelize;
  peakMemory(state);
}
BENCHMARK(BM_BuildPatch)->Unit(benchmark::kMillisecond)->Iterations(1);

static void BM_Render1spp(benchmark::State& state) {
  static FiberVolume v = buildFiberVolume(defaultScene());
  RenderOptions o;
  o.spp = 1;
  o.threads = int(state.range(0));
  RenderStats rs;
  for (auto _ : state) {
    Film f = renderScene(defaultScene().renderSpec(), v, o, &rs);
    benchmark::DoNotOptimize(f.pixels.data());
  }
  state.counters["samples_per_s"] = benchmark::Counter(double(rs.paths), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["events_per_path"] = double(rs.scatterEvents) / double(rs.paths);
  peakMemory(state);
}
BENCHMARK(BM_Render1spp)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
