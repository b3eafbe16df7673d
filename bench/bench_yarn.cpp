// The yarn generator at the size of the seed's dataset yarns: 5 plies x 200 fibers over the
// 24 mm a 2000x600 photo shows, 300 flyaways (the seed's Blender generator: 6-12 s per yarn).
// Run: build/bench/bench_yarn (see docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>

#include "yarn/flyaways.h"
#include "yarn/generator.h"

using namespace knit;

static void BM_DatasetYarn(benchmark::State& state) {
  YarnParams p;
  p.plyCount = 5;
  p.fibersPerPly = 200;
  p.flyaways.count = 300;
  p.flyaways.referenceLengthMm = 24;
  size_t vertices = 0;
  FlyawayStats st;
  for (auto _ : state) {
    FiberSet f = generateYarn(p, 24.0, 1, &st);
    vertices = 0;
    for (const auto& fib : f) vertices += fib.points.size();
    benchmark::DoNotOptimize(f.data());
  }
  state.counters["vertices"] = double(vertices);
  state.counters["flyaways"] = double(st.loops + st.hairs);
  state.counters["vertices_per_s"] = benchmark::Counter(double(vertices), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_DatasetYarn)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
