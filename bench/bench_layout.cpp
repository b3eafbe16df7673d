// Layout of large patches: the stitch mesh and every row's loop centerline with its
// rotation-minimizing frames, for 25x25 up to 100x100 stitches (memory should grow linearly
// with the stitch count). Run: build/bench/bench_layout (see docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>

#include "stitch/centerline.h"
#include "stitch/loops.h"
#include "stitch/stitch_mesh.h"

using namespace knit;

static void BM_PatchLayout(benchmark::State& state) {
  const int n = int(state.range(0));
  const Pattern p = namedPattern("seed").tiled(n, n);
  const LoopShape s = loopShapeFor(3.6, 2.9, 0.68);
  size_t bytes = 0;
  for (auto _ : state) {
    StitchMesh mesh = buildStitchMesh(p, 3.6, 2.9);
    std::vector<Centerline> rows;
    rows.reserve(n);
    for (int r = 0; r < n; ++r) rows.emplace_back(rowCenterline(p, s, r));
    bytes = mesh.faces.size() * sizeof(StitchFace) + mesh.edges.size() * sizeof(StitchEdge) +
            mesh.vertices.size() * sizeof(Eigen::Vector3d);
    for (const auto& c : rows) bytes += c.points().size() * (3 * sizeof(Eigen::Vector3d) + sizeof(double));
    benchmark::DoNotOptimize(rows.data());
  }
  state.counters["stitches"] = double(n) * n;
  state.counters["layout_MiB"] = double(bytes) / 1048576.0;
  state.counters["bytes_per_stitch"] = double(bytes) / (double(n) * n);
}
BENCHMARK(BM_PatchLayout)->Arg(25)->Arg(50)->Arg(100)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
