// knitrender SCENE.json [-o OUT.exr] [--png OUT.png] [--spp N] [--threads N] [--seed S] [--save-vdb GRIDS.vdb]
//            [--variance VAR.exr] [--export-mitsuba DIR] [--curves] [--quiet]
// knitrender --btf SPEC.json [-o BTF.npy|BTF.exr] [--png SHEET.png] [--variance VAR.npy] [--spp N] [--threads N] [--seed S]
// Renders a knitted patch end to end: pattern -> loops -> fibers -> voxels -> path tracing,
// writing a float EXR (with spp, seed, time and scene hash) and a tone-mapped PNG beside it.
// With --btf, captures the BTF of the material a spec names (scene/btf.h, docs/btf-format.md):
// the array, BTF.npy.json beside it that describes it, and a contact sheet PNG; finished views are
// kept in BTF.npy.parts/ so that an interrupted capture resumes.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <optional>

#include "core/atomic_file.h"
#include "cli_main.h"
#include "core/error.h"
#include "core/output_paths.h"
#include "progress_bar.h"
#include "core/budget.h"
#include "neural/neural_btf.h"
#include "scene/btf.h"
#include "scene/btf_surface.h"
#include "render/image_io.h"
#include "render/integrator.h"
#include "scene/mitsuba_export.h"
#include "scene/fiber_object.h"
#include "scene/scene.h"

namespace fs = std::filesystem;
using namespace knit;

int main(int argc, char** argv) {
  CLI::App app{"knitrender: physically based rendering of a knitted patch from a scene file"};
  std::string scenePath, outPath, pngPath, vdbPath;
  int spp = 0, threads = 0;
  uint64_t seed = 0;
  bool quiet = false;
  std::string btfPath;
  app.add_option("scene", scenePath, "scene file (JSON, see docs/scene-format.md)");
  app.add_option("--btf", btfPath, "capture the BTF of the material this spec names instead (docs/btf-format.md); -o takes .npy or .exr");
  app.add_option("-o,--output", outPath, "output EXR (default: the scene's name with .exr, in the current directory)");
  app.add_option("--png", pngPath, "tone-mapped PNG (default: the output path with .png)");
  app.add_option("--spp", spp, "samples per pixel (overrides integrator.spp)")->transform(integerIn(1, 1 << 20));
  app.add_option("--threads", threads, "render threads (default and at most: the hardware threads)")->transform(integerIn(1, 1024));
  CLI::Option* seedOption = app.add_option("--seed", seed, "random seed (overrides integrator.seed)")
                                ->transform(integerIn<uint64_t>(0, UINT64_MAX));
  app.add_option("--save-vdb", vdbPath, "also write the voxel grids (density, orientation) as OpenVDB");
  std::string varPath, mitsubaDir;
  app.add_option("--export-mitsuba", mitsubaDir, "also write the medium as Mitsuba 3 volumes and scene.json into DIR (bench/peer_compare.py)");
  app.add_option("--variance", varPath, "also write each pixel's variance of the mean as EXR (for regression references)");
  bool curvesFlag = false;
  app.add_flag("--curves", curvesFlag, "render the fibers as explicit Embree curves (the reference representation) instead of voxels");
  bool noShadowRoulette = false;
  app.add_flag("--no-shadow-roulette", noShadowRoulette,
               "trace every light sample's shadow ray (no Russian roulette on small contributions; docs/PERFORMANCE.md)");
  app.add_flag("-q,--quiet", quiet, "no progress output");
  addMemoryBudgetOption(app);
  if (auto rc = parseCommandLine(app, argc, argv)) return *rc;

  ProgressBar::installInterruptHandler();
  ProgressBar bar(quiet);
  if (scenePath.empty() == btfPath.empty()) {
    std::fprintf(stderr, "knitrender: expected a scene file or --btf SPEC.json (one of them)\n");
    return 2;
  }
  if (!btfPath.empty())
    return runReportingErrors("knitrender", [&] {
      if (curvesFlag || !vdbPath.empty() || !mitsubaDir.empty())
        throw InputError(btfPath, "--btf", "a capture writes the BTF arrays only; drop --curves, --save-vdb and --export-mitsuba");
      if (outPath.empty()) outPath = fs::path(btfPath).stem().string() + ".npy";
      if (pngPath.empty()) pngPath = fs::path(outPath).replace_extension(".png").string();
      const std::string jsonPath = outPath + ".json";
      const std::string partsPath = outPath + ".parts";
      std::vector<RolePath> outputs = {{"-o", outPath}, {"--png", pngPath}, {"the description beside -o", jsonPath},
                                       {"the finished views beside -o", partsPath}, {"--variance", varPath}};
      std::vector<RolePath> inputs = {{"the capture spec", btfPath}};
      checkOutputs(inputs, outputs);
      checkOutputExtension({"-o", outPath}, {".npy", ".exr"});
      checkOutputExtension({"--variance", varPath}, {".npy"});
      checkOutputExtension({"--png", pngPath}, {".png"});
      BtfSpec spec = loadBtfSpec(btfPath);
      for (const auto& f : spec.files) inputs.push_back({"a file the capture reads", f});
      checkOutputs(inputs, outputs);
      for (const auto& w : spec.scene.warnings) std::fprintf(stderr, "knitrender: warning: %s\n", w.c_str());
      if (seedOption->count()) spec.seed = seed;
      if (spp > 0) spec.spp = spp;
      spec.hash = btfSpecHash(spec);
      const BtfLayout layout = btfLayout(spec);
      Scene scene = btfScene(spec, layout);
      for (const auto& note : fitMemoryBudget(scene, false, false)) std::fprintf(stderr, "knitrender: warning: %s\n", note.c_str());
      checkMemory(btfPath, "/texels", btfBytes(spec, layout), "the captured values and their variance");
      for (const auto& o : outputs)
        if (o.path != partsPath) checkOutputWritable(o);
      checkOutputFolderFillable({"the finished views beside -o", partsPath});

      auto progress = [&](const std::string& stage, double f) { return bar.update(stage, f); };
      BuildStats ps;
      const FiberVolume volume = buildFiberVolume(scene, progress, &ps);
      bar.finish();
      BtfCaptureOptions co;
      co.threads = threads;
      co.progress = progress;
      co.partsDir = partsPath;
      BtfCaptureStats cs;
      Btf btf;
      try {
        btf = captureBtf(spec, layout, scene, volume, co, &cs);
      } catch (const Cancelled&) {
        bar.finish();
        std::fprintf(stderr, "knitrender: the finished views are kept in %s; the same command resumes the capture\n", partsPath.c_str());
        throw;
      }
      bar.finish();
      char hash[17];
      std::snprintf(hash, sizeof hash, "%016llx", (unsigned long long)spec.hash);
      AtomicFile out(outPath), png(pngPath), desc(jsonPath);
      std::unique_ptr<AtomicFile> var;
      if (!varPath.empty()) {
        var = std::make_unique<AtomicFile>(varPath);
        var->write([&](const fs::path& temp) { writeBtfNpy(temp, btf, true); });
      }
      if (fs::path(outPath).extension() == ".exr" || fs::path(outPath).extension() == ".EXR")
        out.write([&](const fs::path& temp) {
          writeBtfExr(temp, btf, {{"knit:btf_spec", fs::path(btfPath).filename().string()}, {"knit:spec_hash", hash},
                                  {"knit:btf_layout", "tile (view v, light l) at tile row v, tile column l"},
                                  {"knit:texels", std::to_string(btf.nx) + "x" + std::to_string(btf.ny)},
                                  {"Software", "knitrender --btf"}});
        });
      else
        out.write([&](const fs::path& temp) { writeBtfNpy(temp, btf); });
      png.write([&](const fs::path& temp) { writeBtfPreview(temp, btf, spec); });
      desc.write([&](const fs::path& temp) {
        std::ofstream os(temp);
        os << btfDescription(spec, layout, scene, btf, cs, ps.voxelSizeMm);
        if (!os.flush()) throw std::runtime_error("write failed");
      });
      if (ProgressBar::interrupted()) throw Cancelled{};
      out.commit();
      if (var) var->commit();
      png.commit();
      desc.commit();
      std::error_code ec;
      fs::remove_all(partsPath, ec);
      if (!quiet)
        std::fprintf(stderr,
                     "%s: %d views x %d lights of %dx%d texels (%.3f x %.3f mm) of a %dx%d-stitch tile, cut from %dx%d "
                     "stitches at %.3f mm voxels; %d views rendered in %.1f s, %d resumed\nwrote %s, %s and %s\n",
                     btfPath.c_str(), btf.views, btf.lights, btf.nx, btf.ny, layout.texelX, layout.texelY, layout.tileCols,
                     layout.tileRows, scene.object.cols, scene.object.rows, ps.voxelSizeMm, btf.views - cs.viewsResumed,
                     cs.seconds, cs.viewsResumed, outPath.c_str(), jsonPath.c_str(), pngPath.c_str());
      return 0;
    }, [&] { bar.finish(); });
  return runReportingErrors("knitrender", [&] {
    if (outPath.empty()) outPath = fs::path(scenePath).stem().string() + ".exr";
    if (pngPath.empty()) pngPath = fs::path(outPath).replace_extension(".png").string();
    // No output may be an input or another output, or a file of another kind than its name
    // says; checked before anything is read or written.
    std::vector<RolePath> outputs = {{"-o", outPath}, {"--png", pngPath}, {"--variance", varPath}, {"--save-vdb", vdbPath}};
    if (!mitsubaDir.empty()) {
      outputs.push_back({"--export-mitsuba", mitsubaDir});
      for (const auto& f : mitsubaExportFiles(mitsubaDir)) outputs.push_back({"--export-mitsuba", f});
    }
    std::vector<RolePath> inputs = {{"the input scene", scenePath}};
    checkOutputs(inputs, outputs);
    checkOutputExtension({"-o", outPath}, {".exr"});
    checkOutputExtension({"--png", pngPath}, {".png"});
    checkOutputExtension({"--variance", varPath}, {".exr"});
    checkOutputExtension({"--save-vdb", vdbPath}, {".vdb"});

    Scene scene = loadScene(scenePath);
    for (const auto& f : scene.files) inputs.push_back({"a file the scene reads", f});
    checkOutputs(inputs, outputs);
    for (const auto& w : scene.warnings) std::fprintf(stderr, "knitrender: warning: %s\n", w.c_str());
    if (seedOption->count()) scene.integrator.seed = seed;
    if (spp > 0) scene.integrator.spp = spp;
    if (curvesFlag && (!vdbPath.empty() || !mitsubaDir.empty()))
      throw InputError(scenePath, "--curves", "explicit curves have no voxel grids to save or export; drop --save-vdb and --export-mitsuba");
    if (!mitsubaDir.empty())
      if (const std::string why = mitsubaExportRefusal(scene); !why.empty()) throw InputError(scenePath, "--export-mitsuba", why);
    // A patch with a neural BTF is drawn as its surface or as a volume by its level of detail
    // (scene/btf_surface.h).
    // btf_surface objects are drawn beside it. Each model's decoder runs on one ONNX Runtime
    // thread per render thread.
    std::shared_ptr<const NeuralBtf> btfModel;
    std::optional<LevelOfDetail> lod;
    std::vector<BtfSurface> surfaceList;
    surfaceList.reserve(scene.surfaces.size() + 1);
    for (const BtfSurfaceSpec& b : scene.surfaces) {
      if (curvesFlag || !mitsubaDir.empty())
        throw InputError(scenePath, b.pointer, "--curves and --export-mitsuba draw the fiber object alone; drop the btf_surface or the option");
      surfaceList.push_back(btfSurfaceFor(b, std::make_shared<const NeuralBtf>(b.model, 1)));
    }
    bool surface = false;  // the knit patch is drawn as its BTF surface
    if (!scene.object.btf.model.empty()) {
      btfModel = std::make_shared<const NeuralBtf>(scene.object.btf.model, 1);
      lod = chooseLevelOfDetail(scene, btfModel->texelX(), btfModel->texelY());
      if (lod->surface) {
        if (curvesFlag || !vdbPath.empty() || !mitsubaDir.empty())
          throw InputError(scenePath, scene.object.pointer + "/btf/lod",
                           "the patch is drawn as its BTF surface, which has no fibers or voxels for --curves, --save-vdb or "
                           "--export-mitsuba; set \"lod\": \"volume\"");
        surfaceList.push_back(btfSurfaceFor(scene, btfModel));
        surface = true;
      }
    }
    std::vector<const BtfSurface*> surfaces;
    for (const BtfSurface& b : surfaceList) surfaces.push_back(&b);
    // The film, the fibers and the medium are estimated against the memory budget before any
    // of them is built; "auto" voxels are coarsened to fit. A BTF surface holds the film alone.
    if (surface) {
      const double pixels = double(scene.camera.width) * scene.camera.height;
      checkMemory(scenePath, "/camera/resolution", pixels * (12.0 * (varPath.empty() ? 1 : 2) + 20.0), "the film");
    } else {
      for (const auto& note : fitMemoryBudget(scene, curvesFlag, !varPath.empty()))
        std::fprintf(stderr, "knitrender: warning: %s\n", note.c_str());
    }
    // Every output can be created where it is to go (its folder exists and takes new files,
    // the name fits, no link loops), so that a long render is never lost to its path.
    for (const auto& o : std::vector<RolePath>{{"-o", outPath}, {"--png", pngPath}, {"--variance", varPath}, {"--save-vdb", vdbPath}})
      checkOutputWritable(o);
    checkOutputFolderWritable({"--export-mitsuba", mitsubaDir}, true);

    auto progress = [&](const std::string& stage, double f) { return bar.update(stage, f); };
    auto t0 = std::chrono::steady_clock::now();
    BuildStats ps;
    std::optional<FiberVolume> volume;
    std::optional<FiberCurves> curves;
    if (curvesFlag)
      curves.emplace(buildFiberCurves(scene, progress, &ps));
    else if (!surface)
      volume.emplace(buildFiberVolume(scene, progress, &ps));
    double buildSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bar.finish();

    // The export goes into a temporary folder beside DIR, which becomes DIR with the other
    // outputs at the end; an interrupted or failed render removes it.
    std::unique_ptr<AtomicDir> mitsuba;
    if (!mitsubaDir.empty()) {
      mitsuba = std::make_unique<AtomicDir>(mitsubaDir);
      try {
        exportMitsuba(scene, *volume, mitsuba->tempPath());
      } catch (const std::invalid_argument& e) {
        throw InputError(scenePath, "--export-mitsuba", e.what());
      }
    }

    RenderOptions ro;
    ro.threads = threads;
    ro.progress = progress;
    ro.shadowRoulette = !noShadowRoulette;
    RenderStats rs;
    Film varianceFilm;
    if (!varPath.empty()) ro.variance = &varianceFilm;
    Film film = surface ? renderSurfaces(scene.renderSpec(), surfaces, ro, &rs)
                : curves  ? renderCurves(scene.renderSpec(), *curves, ro, &rs)
                          : renderScene(scene.renderSpec(), *volume, ro, &rs, surfaces);
    bar.finish();

    char hash[17];
    std::snprintf(hash, sizeof hash, "%016llx", (unsigned long long)scene.hash);
    std::map<std::string, std::string> meta = {
        {"knit:scene", fs::path(scenePath).filename().string()},
        {"knit:scene_hash", hash},
        {"knit:spp", std::to_string(scene.integrator.spp)},
        {"knit:seed", std::to_string(scene.integrator.seed)},
        {"knit:render_time_s", std::to_string(rs.seconds)},
        {"knit:voxel_size_mm", curves ? std::string("curves") : surface ? std::string("BTF surface") : std::to_string(ps.voxelSizeMm)},
        {"knit:nonfinite_samples", std::to_string(rs.nonFinite)},
        {"knit:shadow_reference", std::to_string(rs.shadowReference)},
        {"Software", "knitrender"},
    };
    // Write everything to temporaries first, then rename, so no half file is ever visible.
    if (lod) meta["knit:lod"] = describeLevelOfDetail(*lod);
    AtomicFile exr(outPath), png(pngPath);
    exr.write([&](const fs::path& temp) { writeExr(temp, film, meta); });
    // The PNG carries what identifies the image but not the time, so equal renders give equal bytes.
    std::map<std::string, std::string> pngMeta = meta;
    pngMeta.erase("knit:render_time_s");
    png.write([&](const fs::path& temp) { writePng(temp, film, scene.film.exposureEv, pngMeta); });
    std::unique_ptr<AtomicFile> vdb;
    if (!vdbPath.empty()) {
      vdb = std::make_unique<AtomicFile>(vdbPath);
      vdb->write([&](const fs::path& temp) {
        volume->save(temp, {{"scene", fs::path(scenePath).filename().string()}, {"scene_hash", hash}});
      });
    }
    std::unique_ptr<AtomicFile> var;
    if (!varPath.empty()) {
      var = std::make_unique<AtomicFile>(varPath);
      var->write([&](const fs::path& temp) { writeExr(temp, varianceFilm, meta); });
    }
    if (ProgressBar::interrupted()) throw Cancelled{};
    exr.commit();
    if (var) var->commit();
    png.commit();
    if (vdb) vdb->commit();
    if (mitsuba) mitsuba->commit();

    if (!quiet && lod) std::fprintf(stderr, "%s: %s\n", scenePath.c_str(), describeLevelOfDetail(*lod).c_str());
    if (!quiet && surface) {
      std::fprintf(stderr, "%s: %dx%d stitches (%s) as the BTF surface of %s (%d latent dimensions, %dx%d texels), render %.2f s "
                   "(%.2f Msamples/s)\nwrote %s and %s\n",
                   scenePath.c_str(), scene.object.cols, scene.object.rows, scene.object.patternName.c_str(),
                   scene.object.btf.model.string().c_str(), btfModel->latent(), btfModel->nx(), btfModel->ny(), rs.seconds,
                   rs.paths / rs.seconds * 1e-6, outPath.c_str(), pngPath.c_str());
    } else if (!quiet && curves) {
      std::fprintf(stderr,
                   "%s: %dx%d stitches (%s), %zu fibers (%zu flyaways) as %zu curve segments (%.1f MiB), build %.2f s, "
                   "render %.2f s (%.2f Msamples/s)\nwrote %s and %s\n",
                   scenePath.c_str(), ps.cols, ps.rows, scene.object.patternName.c_str(), ps.fibers, ps.flyaways, curves->segments(),
                   curves->memoryBytes() / 1048576.0, buildSeconds, rs.seconds, rs.paths / rs.seconds * 1e-6, outPath.c_str(),
                   pngPath.c_str());
    } else if (!quiet) {
      // The tracking's cost: grid lookups per path, and the share of them that is a real
      // collision (the rest are null collisions under the majorant).
      std::fprintf(stderr,
                   "%s: %dx%d stitches (%s), %zu fibers (%zu flyaways), voxel %.3f mm, %zu voxels (%.1f MiB), build %.2f s, "
                   "render %.2f s (%.2f Msamples/s, %.1f medium lookups a sample, %.0f%% of them real collisions, majorant "
                   "cells of %d voxels, shadow-ray roulette below %.3g)\nwrote %s and %s\n",
                   scenePath.c_str(), ps.cols, ps.rows, scene.object.patternName.c_str(), ps.fibers, ps.flyaways, ps.voxelSizeMm,
                   volume->activeVoxelCount(), volume->memoryBytes() / 1048576.0, buildSeconds, rs.seconds,
                   rs.paths / rs.seconds * 1e-6, double(rs.mediumLookups) / double(std::max<uint64_t>(1, rs.paths)),
                   100 * rs.realCollisionShare, majorantBlock(*volume, 0), rs.shadowReference, outPath.c_str(), pngPath.c_str());
    }
    if (!quiet && rs.nonFinite > 0)
      std::fprintf(stderr, "%s: %llu of %llu samples were not finite and were left out of their pixels' means (knit:nonfinite_samples)\n",
                   scenePath.c_str(), (unsigned long long)rs.nonFinite, (unsigned long long)rs.paths);
    if (!quiet && ps.relaxed) {
      {
        const double r = ps.relax.contactRadius, envelope = scene.object.yarn.yarnRadius();
        auto closest = [&](const ContactReport& c) {
          return c.overlappingPairs ? std::to_string(c.minDistance / r).substr(0, 4) + " radii" : std::string("none within 2 radii");
        };
        char squashed[160] = "";
        if (r < envelope - 1e-9)
          std::snprintf(squashed, sizeof squashed, ", yarn squashed to a radius of %.3f mm at contacts (%.3f mm round)", r, envelope);
        std::fprintf(stderr,
                     "relaxed yarn contacts in %.2f s (%d rounds): closest non-adjacent yarn %s -> %s "
                     "(worst overlap %.3f mm), yarn length %+.1f%%%s\n",
                     ps.relax.seconds, ps.relax.rounds, closest(ps.relax.before).c_str(), closest(ps.relax.after).c_str(),
                     ps.relax.after.worstOverlap, 100 * ps.relax.lengthChange, squashed);
      }
    }
    return 0;
  }, [&] { bar.finish(); });
}
