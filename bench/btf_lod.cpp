// The BTF surface against the volume it stands for, at several distances: a knit patch and the
// neural BTF of its material (scene/btf_surface.h) are rendered with the same framing at film
// widths --widths (a film half as wide is the patch seen from twice as far: a pixel's footprint
// doubles). At each width the reference is the volume at the capture's voxel size (--voxel-mm,
// the BTF's texel by default, as `knitrender --btf` builds it) and --ref-spp. Compared with it,
// over the pixels that see the patch: that volume at --spp (its own noise at that spp), the
// volume knitrender builds without a BTF (auto voxels: one per pixel) at --spp, and the surface
// at --spp. For each: the RMSE relative to the reference's mean there (linear RGB; the
// reference's own variance subtracted from the squared differences), the mean's
// relative difference, and the seconds it takes (a volume's build and render; the surface's
// render, the model loaded once). Writes btf_lod.csv, btf_lod_error.png and btf_lod_time.png
// into --out.
// Run: bench/btf-lod.sh (see docs/PERFORMANCE.md "BTF surface against the volume").
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "evaluation/chart.h"
#include "neural/neural_btf.h"
#include "scene/btf_surface.h"
#include "scene/fiber_object.h"
#include "render/image_io.h"
#include "render/integrator.h"

using namespace knit;
namespace fs = std::filesystem;

namespace {
double seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// Pixels whose centre's camera ray meets the patch's rectangle on z = 0.
std::vector<char> patchMask(const Scene& s) {
  const CameraSpec& c = s.camera;
  const Eigen::Vector3d fwd = (c.target - c.position).normalized(), right = fwd.cross(c.up).normalized(), up = right.cross(fwd);
  const double tanHalf = std::tan(c.fovDeg * M_PI / 360.0), aspect = double(c.width) / c.height;
  const double W = s.object.cols * s.object.stitchWidthMm, H = s.object.rows * s.object.stitchHeightMm;
  std::vector<char> mask(size_t(c.width) * c.height, 0);
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      const double px = (2 * (x + 0.5) / c.width - 1) * tanHalf * aspect, py = (1 - 2 * (y + 0.5) / c.height) * tanHalf;
      const Eigen::Vector3d d = (fwd + px * right + py * up).normalized();
      const double t = -c.position.z() / d.z();
      const Eigen::Vector3d p = c.position + t * d;
      mask[size_t(y) * c.width + x] = t > 0 && p.x() >= 0 && p.x() <= W && p.y() >= 0 && p.y() <= H;
    }
  return mask;
}

struct Compare {
  double rel = 0, meanRel = 0;
};
/// The RMSE of a against the reference, less the reference's own noise (its per-pixel
/// variance of the mean, subtracted from the mean squared difference), relative to its mean.
Compare compare(const Film& a, const Film& ref, const Film& refVar, const std::vector<char>& mask) {
  double s = 0, ma = 0, mr = 0;
  size_t n = 0;
  for (size_t i = 0; i < ref.pixels.size(); ++i)
    if (mask[i]) {
      s += (a.pixels[i] - ref.pixels[i]).cast<double>().square().sum() - refVar.pixels[i].cast<double>().sum();
      ma += a.pixels[i].cast<double>().sum();
      mr += ref.pixels[i].cast<double>().sum();
      ++n;
    }
  Compare c;
  if (n == 0 || mr <= 0) return c;
  c.rel = std::sqrt(std::max(0.0, s / (3.0 * n))) / (mr / (3.0 * n));
  c.meanRel = ma / mr - 1;
  return c;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"btf_lod: the BTF surface against the volume at several distances"};
  std::string scenePath, modelDir, outDir = "out/btf_lod";
  int refSpp = 128, spp = 16, threads = 0;
  double voxelMm = 0;
  std::vector<int> widths{256, 128, 64, 32, 16, 8};
  app.add_option("--scene", scenePath, "the material's scene (its knit_patch and lights)")->required();
  app.add_option("--model", modelDir, "the neural BTF's model folder (training/latent: model_k*/)")->required();
  app.add_option("--ref-spp", refSpp, "samples per pixel of the volume reference")->check(CLI::Range(1, 1 << 16));
  app.add_option("--spp", spp, "samples per pixel of the compared renders")->check(CLI::Range(1, 1 << 16));
  app.add_option("--widths", widths, "film widths (pixels), the framing kept")->delimiter(',')->check(CLI::Range(2, 4096));
  app.add_option("--voxel-mm", voxelMm, "voxel size of the reference (default: the BTF's smaller texel side)");
  app.add_option("--threads", threads, "render threads (default: all cores)");
  app.add_option("-o,--out", outDir, "output directory");
  CLI11_PARSE(app, argc, argv);

  try {
    fs::create_directories(outDir);
    const Scene base = loadScene(scenePath);
    auto model = std::make_shared<const NeuralBtf>(modelDir, 1);
    const BtfSurface surface = btfSurfaceFor(base, model);
    if (voxelMm <= 0) voxelMm = std::min(surface.texelX, surface.texelY);
    RenderOptions ro;
    ro.threads = threads;
    std::ostringstream csv;
    csv << "width,footprint_mm,footprint_texels,footprint_repeats,patch_pixels,auto_voxel_mm,volume_build_s,volume_render_s,"
           "auto_build_s,auto_render_s,surface_s,speedup_vs_auto,volume_rel_rmse,auto_rel_rmse,auto_mean_rel,surface_rel_rmse,"
           "surface_mean_rel,reference_s\n";
    char vname[96];
    std::snprintf(vname, sizeof vname, "volume %.3f mm", voxelMm);
    ChartSeries eVol{vname, {}, {}, true}, eAuto{"volume auto", {}, {}, true}, eSurf{"BTF surface", {}, {}, true};
    ChartSeries tVol{vname, {}, {}, true}, tAuto{"volume auto", {}, {}, true}, tSurf{"BTF surface", {}, {}, true};
    double eMax = 0, tMax = 0;
    std::fprintf(stderr, "%6s %8s %7s %7s %8s %8s %8s %7s %8s %8s %8s %8s\n", "width", "foot mm", "texels", "repeats", "volume s",
                 "auto s", "surf s", "speedup", "vol err", "auto err", "surf err", "surf mean");
    for (int w : widths) {
      Scene s = base;
      s.camera.height = std::max(1, int(std::lround(double(w) * base.camera.height / base.camera.width)));
      s.camera.width = w;
      const LevelOfDetail lod = chooseLevelOfDetail(s, surface.texelX, surface.texelY);
      const std::vector<char> mask = patchMask(s);
      size_t patchPixels = 0;
      for (char m : mask) patchPixels += m;
      // The reference and the compared volume render from the same medium, with other seeds.
      s.object.voxelSizeMm = voxelMm;
      auto t0 = std::chrono::steady_clock::now();
      const FiberVolume vol = buildFiberVolume(s);
      const double build = seconds(t0);
      RenderStats rs;
      ro.spp = refSpp;
      s.integrator.seed = base.integrator.seed + 1000;
      Film refVar;
      ro.variance = &refVar;
      const Film ref = renderScene(s.renderSpec(), vol, ro, &rs);
      ro.variance = nullptr;
      const double refSeconds = rs.seconds;
      ro.spp = spp;
      s.integrator.seed = base.integrator.seed;
      const Film volImg = renderScene(s.renderSpec(), vol, ro, &rs);
      const double volRender = rs.seconds;
      s.object.voxelSizeMm = 0;
      BuildStats autoStats;
      t0 = std::chrono::steady_clock::now();
      const FiberVolume autoVol = buildFiberVolume(s, {}, &autoStats);
      const double autoBuild = seconds(t0);
      const Film autoImg = renderScene(s.renderSpec(), autoVol, ro, &rs);
      const double autoRender = rs.seconds;
      const Film surfImg = renderSurfaces(s.renderSpec(), {&surface}, ro, &rs);
      const double surfSeconds = rs.seconds;
      const Compare cv = compare(volImg, ref, refVar, mask), ca = compare(autoImg, ref, refVar, mask), cs = compare(surfImg, ref, refVar, mask);
      const double speedup = (autoBuild + autoRender) / surfSeconds;
      for (const auto& [name, film] : {std::pair<const char*, const Film*>{"reference", &ref}, {"volume", &volImg},
                                       {"volume_auto", &autoImg}, {"surface", &surfImg}})
        writePng(fs::path(outDir) / (std::string(name) + "_" + std::to_string(w) + ".png"), *film, s.film.exposureEv, {});
      char line[500];
      std::snprintf(line, sizeof line, "%d,%.4f,%.3f,%.4f,%zu,%.4f,%.3f,%.3f,%.3f,%.3f,%.4f,%.2f,%.4f,%.4f,%.4f,%.4f,%.4f,%.2f\n", w,
                    lod.footprintMm, lod.footprintMm / lod.texelMm, lod.footprintMm / lod.repeatMm, patchPixels, autoStats.voxelSizeMm,
                    build, volRender, autoBuild, autoRender, surfSeconds, speedup, cv.rel, ca.rel, ca.meanRel, cs.rel, cs.meanRel,
                    refSeconds);
      csv << line;
      std::fprintf(stderr, "%6d %8.4f %7.2f %7.3f %8.2f %8.2f %8.3f %7.1f %8.4f %8.4f %8.4f %+8.4f\n", w, lod.footprintMm,
                   lod.footprintMm / lod.texelMm, lod.footprintMm / lod.repeatMm, build + volRender, autoBuild + autoRender, surfSeconds,
                   speedup, cv.rel, ca.rel, cs.rel, cs.meanRel);
      const double x = lod.footprintMm / lod.texelMm;
      eVol.points.emplace_back(x, cv.rel);
      eAuto.points.emplace_back(x, ca.rel);
      eSurf.points.emplace_back(x, cs.rel);
      tVol.points.emplace_back(x, build + volRender);
      tAuto.points.emplace_back(x, autoBuild + autoRender);
      tSurf.points.emplace_back(x, surfSeconds);
      char label[32];
      std::snprintf(label, sizeof label, "%.0fx", speedup);
      tSurf.pointLabels.push_back(label);
      eMax = std::max({eMax, cv.rel, ca.rel, cs.rel});
      tMax = std::max({tMax, build + volRender, autoBuild + autoRender});
    }
    std::ofstream(fs::path(outDir) / "btf_lod.csv") << csv.str();
    ChartSpec es;
    es.title = "Error at " + std::to_string(spp) + " spp against the volume at " + std::to_string(refSpp) + " spp";
    es.xLabel = "pixel footprint at the patch's nearest point (BTF texels)";
    es.yLabel = "RMSE / mean of the reference";
    es.logX = true;
    es.yMin = 0;
    es.yMax = 1.15 * eMax;
    writeChart(fs::path(outDir) / "btf_lod_error.png", es, {eVol, eAuto, eSurf});
    ChartSpec ts = es;
    ts.title = "Seconds per image at " + std::to_string(spp) + " spp (labels: speed-up on the auto volume)";
    ts.yLabel = "seconds";
    ts.yMax = 1.15 * tMax;
    writeChart(fs::path(outDir) / "btf_lod_time.png", ts, {tVol, tAuto, tSurf});
    std::fprintf(stderr, "wrote %s/btf_lod.csv, btf_lod_error.png and btf_lod_time.png\n", outDir.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "btf_lod: %s\n", e.what());
    return 1;
  }
  return 0;
}
