// The majorant grid's cell size against the render's efficiency: for each --cells (side of a
// majorant cell, in voxels; and each --shadow-roulette setting) the scene's medium rendered
// at --spp, with the roulette's reference, the tentative collisions per path, the DDA's steps
// per path, the share of the collisions that are real (mean sigma_t / majorant), the time,
// the mean over pixels and channels of the variance of the pixel's mean, and the efficiency
// 1 / (time x variance) relative to the first size (work-normalized variance, as pbrt-v4's
// and Mitsuba's tracking papers compare estimators: equal error costs time in that ratio).
// Run: bench/majorant-grid.sh (see docs/PERFORMANCE.md).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <vector>

#include "scene/fiber_object.h"
#include "render/integrator.h"

using namespace knit;

int main(int argc, char** argv) {
  CLI::App app{"majorant_grid: majorant cell size against lookups, time and variance"};
  std::string scenePath;
  int spp = 8, threads = 2;
  std::vector<int> cells{8, 4, 2};
  std::vector<int> roulette{1};
  app.add_option("scene", scenePath, "scene file")->required();
  app.add_option("--spp", spp, "samples per pixel")->check(CLI::Range(2, 1 << 16));
  app.add_option("--threads", threads, "render threads")->check(CLI::Range(1, 256));
  app.add_option("--cells", cells, "majorant cell sides, voxels")->delimiter(',')->check(CLI::Range(1, 64));
  app.add_option("--shadow-roulette", roulette, "shadow-ray roulette off (0) or on (1), each in turn per cell side")
      ->delimiter(',')
      ->check(CLI::Range(0, 1));
  CLI11_PARSE(app, argc, argv);
  try {
    const Scene scene = loadScene(scenePath);
    BuildStats bs;
    const auto t0 = std::chrono::steady_clock::now();
    const FiberVolume volume = buildFiberVolume(scene, {}, &bs);
    std::fprintf(stderr, "%s: %zu voxels of %.4g mm, built in %.1f s\n", scenePath.c_str(), volume.activeVoxelCount(),
                 bs.voxelSizeMm, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::printf("cells,shadow_roulette,reference,lookups_per_path,steps_per_path,real_share,seconds,mean_variance,efficiency_vs_first\n");
    double first = 0;
    for (int c : cells)
    for (int r : roulette) {
      RenderOptions o;
      o.shadowRoulette = r != 0;
      o.spp = spp;
      o.threads = threads;
      o.blockVoxels = c;
      Film var;
      o.variance = &var;
      RenderStats rs;
      renderScene(scene.renderSpec(), volume, o, &rs);
      double v = 0;
      for (const Rgb& p : var.pixels) v += p.cast<double>().sum();
      v /= 3.0 * double(var.pixels.size());
      const double eff = 1 / (rs.seconds * v);
      if (first == 0) first = eff;
      std::printf("%d,%d,%.4g,%.1f,%.1f,%.4f,%.2f,%.4g,%.3f\n", c, r, rs.shadowReference, double(rs.mediumLookups) / double(rs.paths),
                  double(rs.majorantSteps) / double(rs.paths),
                  rs.realCollisionShare,
                  rs.seconds, v, eff / first);
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "majorant_grid: %s\n", e.what());
    return 1;
  }
  return 0;
}
