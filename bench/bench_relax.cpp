// Relaxation of yarn contacts on large patches (stitch/relax.h): layout plus relaxation of
// seed, stockinette and diamond patches of 25x25 up to 100x100 stitches at the default
// scene's gauge (3.6 x 2.9 mm stitches, 0.68 mm yarn radius), each run once. Counters: the
// closest non-adjacent yarn before and after (in yarn radii), the segment pairs still closer
// than two radii, the change of yarn length, the rounds on the patch and whether it started
// from a relaxed tile of its repeat. Run: build/bench/bench_relax (see docs/PERFORMANCE.md);
// --benchmark_filter=seed for the quick ones; rounds_diamond for the round limit's trade.
#include <benchmark/benchmark.h>

#include <string>

#include "stitch/relax.h"
#include "stitch/stitch_mesh.h"

using namespace knit;

static void BM_PatchRelax(benchmark::State& state, const std::string& name) {
  const int n = int(state.range(0)), maxRounds = state.range(1) > 0 ? int(state.range(1)) : RelaxOptions().maxRounds;
  const double r = 0.68;
  const Pattern p = namedPattern(name).tiled(n, n);
  const LoopShape s = loopShapeFor(3.6, 2.9, r);
  RelaxOptions o;
  o.yarnRadius = r;
  o.maxRounds = maxRounds;
  RelaxStats st;
  for (auto _ : state) {
    StitchMesh mesh = buildStitchMesh(p, 3.6, 2.9);
    RelaxedPatch rp = relaxPatch(p, s, o);
    Polylines rows = rp.rows();
    benchmark::DoNotOptimize(rows.data());
    benchmark::DoNotOptimize(mesh.faces.data());
    st = rp.stats;
  }
  state.counters["stitches"] = double(n) * n;
  state.counters["closest_before_r"] = st.before.minDistance / r;
  state.counters["closest_after_r"] = st.after.overlappingPairs ? st.after.minDistance / r : 2.0;
  state.counters["pairs_below_2r"] = double(st.after.overlappingPairs);
  state.counters["length_change_pct"] = 100 * st.lengthChange;
  state.counters["rounds"] = st.rounds;
  state.counters["tiled"] = st.tiled;
}
// Args: stitches each way, and the round limit (0: the default).
BENCHMARK_CAPTURE(BM_PatchRelax, seed, std::string("seed"))->Args({25, 0})->Args({50, 0})->Args({100, 0})->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_PatchRelax, diamond, std::string("diamond"))->Args({25, 0})->Args({50, 0})->Args({100, 0})->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK_CAPTURE(BM_PatchRelax, stockinette, std::string("stockinette"))->Args({25, 0})->Args({50, 0})->Args({100, 0})->Iterations(1)->Unit(benchmark::kSecond);
// The round limit's trade: a 12x12 diamond with 30 (the default) and 50 rounds.
BENCHMARK_CAPTURE(BM_PatchRelax, rounds_diamond, std::string("diamond"))->Args({12, 30})->Args({12, 50})->Iterations(1)->Unit(benchmark::kSecond);

BENCHMARK_MAIN();
