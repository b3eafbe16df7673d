// Voxel size against error and time, measured against the curve reference: the bench scene
// (an 8x8 stockinette patch, 256x256, fiber microflake medium) rendered with its fibers as
// explicit Embree curves at --ref-spp is the reference; then the curves at --spp (their own
// noise at that spp), and the voxel medium at each --voxel-sizes at --spp. For each: build and
// render seconds, the RMSE to the reference over all pixels and channels (linear RGB), and
// the relative difference of the image means. Writes curve_reference.csv and
// curve_reference.png (RMSE against voxel size, each point labelled with its seconds) into
// --out. Run: bench/curve-reference.sh (see docs/PERFORMANCE.md).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "evaluation/chart.h"
#include "scene/fiber_object.h"
#include "render/image_io.h"
#include "render/integrator.h"

using namespace knit;
namespace fs = std::filesystem;

namespace {
double seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
double mean(const Film& f) {
  double s = 0;
  for (const Rgb& p : f.pixels) s += p.cast<double>().sum();
  return s / (3.0 * f.pixels.size());
}
double rmse(const Film& a, const Film& b) {
  double s = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) s += (a.pixels[i] - b.pixels[i]).cast<double>().square().sum();
  return std::sqrt(s / (3.0 * a.pixels.size()));
}
// RMSE of the 4x4-pixel block means: the structural difference, with a sixteenth of the
// per-pixel noise variance.
double rmseBlocks(const Film& a, const Film& b) {
  double s = 0;
  int n = 0;
  for (int y = 0; y + 4 <= a.height; y += 4)
    for (int x = 0; x + 4 <= a.width; x += 4, ++n) {
      Eigen::Array3d d = Eigen::Array3d::Zero();
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) d += (a.at(x + i, y + j) - b.at(x + i, y + j)).cast<double>();
      s += (d / 16).square().sum();
    }
  return std::sqrt(s / (3.0 * n));
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"curve_reference: voxel size against error (to the curve render) and time"};
  std::string scenePath = std::string(KNIT_BENCH_DIR) + "/curve_scene.json", outDir = "out/curve_reference";
  int refSpp = 256, spp = 32;
  std::vector<double> sizes{0.4, 0.2, 0.1, 0.07, 0.05};
  app.add_option("--scene", scenePath, "scene file");
  app.add_option("--ref-spp", refSpp, "samples per pixel of the curve reference")->check(CLI::Range(1, 1 << 16));
  app.add_option("--spp", spp, "samples per pixel of the compared renders")->check(CLI::Range(1, 1 << 16));
  app.add_option("--voxel-sizes", sizes, "voxel sizes (mm)")->delimiter(',')->check(CLI::Range(0.005, 10.0));
  app.add_option("-o,--out", outDir, "output directory");
  CLI11_PARSE(app, argc, argv);

  try {
    fs::create_directories(outDir);
    Scene scene = loadScene(scenePath);
    RenderOptions ro;
    auto t0 = std::chrono::steady_clock::now();
    FiberCurves curves = buildFiberCurves(scene);
    const double curveBuild = seconds(t0);
    std::fprintf(stderr, "curves: %zu segments, %.1f MiB, built in %.2f s; reference at %d spp...\n", curves.segments(),
                 curves.memoryBytes() / 1048576.0, curveBuild, refSpp);
    ro.spp = refSpp;
    RenderStats rs;
    const Film ref = renderCurves(scene.renderSpec(), curves, ro, &rs);
    writeExr(fs::path(outDir) / "reference_curves.exr", ref, {{"knit:spp", std::to_string(refSpp)}});
    std::fprintf(stderr, "reference: %.1f s, mean %.4f\n", rs.seconds, mean(ref));

    std::ostringstream csv;
    csv << "representation,voxel_mm,active_voxels,memory_mib,build_s,render_s,spp,rmse,rmse_4x4,mean_rel_diff\n";
    char line[256];
    ro.spp = spp;
    scene.integrator.seed += 1;  // independent of the reference's samples
    const Film cur = renderCurves(scene.renderSpec(), curves, ro, &rs);
    std::snprintf(line, sizeof line, "curves,,,%.1f,%.3f,%.3f,%d,%.5f,%.5f,%.5f\n", curves.memoryBytes() / 1048576.0, curveBuild, rs.seconds,
                  spp, rmse(cur, ref), rmseBlocks(cur, ref), mean(cur) / mean(ref) - 1);
    csv << line;
    std::fputs(line, stderr);
    const double curveNoise = rmse(cur, ref), curveNoise4 = rmseBlocks(cur, ref), curveSeconds = curveBuild + rs.seconds;
    ChartSeries voxels{"voxels, per pixel", {}, {}, true}, voxels4{"voxels, 4x4 blocks", {}, {}, true};
    for (double v : sizes) {
      scene.object.voxelSizeMm = v;
      t0 = std::chrono::steady_clock::now();
      BuildStats bs;
      FiberVolume vol = buildFiberVolume(scene, {}, &bs);
      const double build = seconds(t0);
      const Film img = renderScene(scene.renderSpec(), vol, ro, &rs);
      const double e = rmse(img, ref), e4 = rmseBlocks(img, ref);
      std::snprintf(line, sizeof line, "voxels,%.3f,%zu,%.1f,%.3f,%.3f,%d,%.5f,%.5f,%.5f\n", v, vol.activeVoxelCount(),
                    vol.memoryBytes() / 1048576.0, build, rs.seconds, spp, e, e4, mean(img) / mean(ref) - 1);
      voxels4.points.emplace_back(v, e4);
      csv << line;
      std::fputs(line, stderr);
      voxels.points.emplace_back(v, e);
      char label[32];
      std::snprintf(label, sizeof label, "%.1f s", build + rs.seconds);
      voxels.pointLabels.push_back(label);
    }
    std::ofstream(fs::path(outDir) / "curve_reference.csv") << csv.str();
    ChartSpec spec;
    spec.title = "Voxel medium against the curve reference (" + std::to_string(spp) + " spp; labels: build + render time)";
    spec.xLabel = "voxel size (mm)";
    spec.yLabel = "RMSE to the curve reference (linear RGB)";
    spec.logX = true;
    double yMax = curveNoise;
    for (const auto& p : voxels.points) yMax = std::max(yMax, p.y);
    spec.yMin = 0;
    spec.yMax = 1.15 * yMax;
    spec.hLines = {curveNoise, curveNoise4};
    char curveName[64];
    std::snprintf(curveName, sizeof curveName, "curves (%.1f s), dashed", curveSeconds);
    ChartSeries curveSeries{curveName, {{sizes.front(), curveNoise}, {sizes.front(), curveNoise4}}, {}, false};
    writeChart(fs::path(outDir) / "curve_reference.png", spec, {voxels, voxels4, curveSeries});
    std::fprintf(stderr, "wrote %s/curve_reference.csv and .png\n", outDir.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "curve_reference: %s\n", e.what());
    return 1;
  }
  return 0;
}
