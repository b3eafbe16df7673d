// knityarn: the procedural yarn of Chapter 5.4 from the command line.
//   knityarn generate YARN.json -o FIBERS.bcc|.obj [--length MM] [--raw]
//   knityarn sample --seed S -n N -o DIR        (Appendix 5.B parameter sets)
//   knityarn check YARN.json                    (errors and Table 5.B.1 warnings)
//   knityarn dataset -o DIR [--preset full|ci] [--seed S] [--train N --val N --unlabeled N]
//            [--scale F] [--spp N]                (the Sec. 5.4.5 database as a knitfarm job list)
//   knityarn infer PHOTO [--models DIR] -o YARN.json [--render SIDE.png] [--raw NET]
//            [--no-per-parameter] [--mm-per-pixel S] [--outputs NET.json]   (Sec. 5.5-5.6)
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/output_paths.h"
#include "core/random.h"
#include "inference/yarn_dataset.h"
#include "inference/yarn_inference.h"
#include "progress_bar.h"
#include "yarn/flyaways.h"
#include "yarn/generator.h"
#include "yarn/sampler.h"
#include "yarn/yarn_io.h"

namespace fs = std::filesystem;
using namespace knit;

int main(int argc, char** argv) {
  CLI::App app{"knityarn: generate, sample and check procedural yarns (Trunz et al. 2023, Ch. 5.4)"};
  app.require_subcommand(1);

  std::string yarnPath, outPath;
  double length = 24;
  bool raw = false;
  auto* gen = app.add_subcommand("generate", "write the fibers of a yarn parameter file as BCC or OBJ");
  gen->add_option("yarn", yarnPath, "yarn parameter file (JSON, docs/yarn-format.md)")->required();
  gen->add_option("-o,--output", outPath, "fiber file: .bcc (binary curves) or .obj (polylines)")->required();
  gen->add_option("--length", length, "yarn length in mm (default 24, what a 2000x600 yarn photo shows)")
      ->check(numberIn(0, 10000, true));
  gen->add_flag("--raw", raw, "without flyaways");

  uint64_t seed = 1;
  int count = 1;
  std::string dir;
  auto* smp = app.add_subcommand("sample", "write parameter sets drawn by the Appendix 5.B sampler");
  smp->add_option("--seed", seed, "seed of the first set; set i uses a seed derived from it")
      ->transform(integerIn<uint64_t>(0, UINT64_MAX));
  smp->add_option("-n", count, "number of sets")->transform(integerIn(1, 1000000));
  smp->add_option("-o,--output", dir, "directory for yarn_0000.json, ... (created if missing)")->required();

  auto* chk = app.add_subcommand("check", "validate a yarn parameter file");
  chk->add_option("yarn", yarnPath, "yarn parameter file")->required();

  std::string preset = "full";
  YarnDatasetPreset counts;
  counts.train = counts.val = counts.unlabeled = -1;
  counts.scale = 0;
  counts.spp = 0;
  uint64_t dataSeed = 1;
  auto* ds = app.add_subcommand("dataset", "write the synthetic yarn database (Sec. 5.4.5) as scenes, labels and a knitfarm job list");
  ds->add_option("-o,--output", dir, "dataset directory (render it with knitfarm run DIR)")->required();
  ds->add_option("--preset", preset, "full (about an hour on 2 cores) or ci (a few tiny images)");
  ds->add_option("--seed", dataSeed, "seed of the draws")->transform(integerIn<uint64_t>(0, UINT64_MAX));
  ds->add_option("--train", counts.train, "labelled training yarns (voxel renders)")->transform(integerIn(0, 1000000));
  ds->add_option("--val", counts.val, "labelled validation yarns (voxel and curve renders)")->transform(integerIn(0, 1000000));
  ds->add_option("--unlabeled", counts.unlabeled, "unlabelled yarns of the other domain (curve renders)")
      ->transform(integerIn(0, 1000000));
  ds->add_option("--scale", counts.scale, "resolution as a fraction of the seed's 2000x600")->check(numberIn(0.05, 1, true));
  ds->add_option("--spp", counts.spp, "samples per pixel")->transform(integerIn(1, 65536));

  std::string photo, modelsDir = KNIT_DEFAULT_YARN_MODELS, sidePath, outputsPath;
  YarnInferenceOptions inferOpt;
  bool noPerParameter = false, quiet = false;
  int renderSpp = 16, threads = 0;
  std::vector<double> albedo = {0.6, 0.6, 0.6};
  double roughness = 0.25;
  auto* inf = app.add_subcommand("infer", "infer the yarn's parameters from a photo with the exported networks (Sec. 5.5)");
  inf->add_option("photo", photo, "photo of a straight yarn, running horizontally through the middle")->required();
  inf->add_option("--models", modelsDir, "directory of NAME.onnx + NAME.json networks (default: the project's models/yarn)");
  inf->add_option("-o,--output", yarnPath, "inferred yarn parameter file (JSON, docs/yarn-format.md)")->required();
  inf->add_option("--render", sidePath, "also write the photo above a render of the inferred yarn (PNG)");
  inf->add_option("--raw", inferOpt.raw, "network for the raw yarn: reg, reg_latent, reg_ae or reg_latent_ae (default reg)");
  inf->add_flag("--no-per-parameter", noPerParameter, "ignore the per-parameter networks (the raw network's values only)");
  inf->add_option("--mm-per-pixel", inferOpt.photoMmPerPixel, "the photo's scale, if not the networks' (it is resampled)")
      ->check(numberIn(0, 100, true));
  inf->add_option("--outputs", outputsPath, "also write every network's raw outputs (JSON)");
  inf->add_option("--spp", renderSpp, "samples per pixel of --render")->transform(integerIn(1, 65536));
  inf->add_option("--albedo", albedo, "fiber albedo of --render (R G B; reflectance is not inferred)")
      ->expected(3)->check(numberIn(0, 1));
  inf->add_option("--roughness", roughness, "fiber roughness of --render")->check(numberIn(0, 1, true));
  inf->add_option("--threads", threads, "threads (default: all cores)")->transform(integerIn(1, 1024));
  inf->add_flag("-q,--quiet", quiet, "no progress output");

  for (auto* sub : {gen, smp, chk, ds, inf}) addMemoryBudgetOption(*sub);
  if (auto rc = parseCommandLine(app, argc, argv)) return *rc;
  return runReportingErrors("knityarn", [&] {
    if (*gen) {
      checkOutputs({{"the yarn parameter file", yarnPath}}, {{"-o", outPath}});
      std::string ext = fs::path(outPath).extension().string();
      if (ext != ".bcc" && ext != ".obj") throw InputError(outPath, "", "expected an output path ending in .bcc or .obj");
      checkOutputWritable({"-o", outPath});
      std::vector<std::string> warnings;
      YarnParams p = loadYarnFile(yarnPath, &warnings);
      for (const auto& w : warnings) std::fprintf(stderr, "knityarn: warning: %s\n", w.c_str());
      // A 12 mm sample gives the vertices per mm; the fibers (12-byte points) and the file's
      // text (an OBJ vertex line is about 30 bytes) against the memory budget.
      {
        const double sampleMm = std::min(length, 12.0);
        size_t sv = 0;
        for (const auto& f : raw ? generateRawYarn(p, sampleMm, p.seed) : generateYarn(p, sampleMm, p.seed)) sv += f.points.size();
        const double vertices = double(sv) * length / sampleMm;
        char what[96];
        std::snprintf(what, sizeof what, "%.3g fiber vertices", vertices);
        checkMemory(yarnPath, "--length", vertices * (12.0 + (ext == ".obj" ? 32.0 : 12.0)), what);
      }
      auto t0 = std::chrono::steady_clock::now();
      FlyawayStats st;
      FiberSet fibers = raw ? generateRawYarn(p, length, p.seed) : generateYarn(p, length, p.seed, &st);
      double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      size_t vertices = 0;
      for (const auto& f : fibers) vertices += f.points.size();
      if (ext == ".bcc") writeFibersBcc(outPath, fibers);
      else writeFibersObj(outPath, fibers);
      std::fprintf(stderr, "%s: %zu fibers (%d loop and %d hair flyaways), %zu vertices, %.1f ms; wrote %s\n",
                   yarnPath.c_str(), fibers.size(), st.loops, st.hairs, vertices, secs * 1e3, outPath.c_str());
    } else if (*smp) {
      checkOutputFolderFillable({"-o", dir});
      // All sets or none: they are written into a temporary folder that becomes DIR (or moves
      // into it) only when the last one is written.
      AtomicDir out(dir);
      for (int i = 0; i < count; ++i) {
        YarnParams p = sampleYarnParams(deriveSeed(seed, uint64_t(i)));
        char name[32];
        std::snprintf(name, sizeof name, "yarn_%04d.json", i);
        saveYarnFile(out.tempPath() / name, p);
      }
      out.commit();
      std::fprintf(stderr, "wrote %d parameter sets to %s\n", count, dir.c_str());
    } else if (*ds) {
      if (preset != "full" && preset != "ci") throw InputError("--preset", preset, "full or ci");
      YarnDatasetPreset p = preset == "ci" ? YarnDatasetPreset::ci() : YarnDatasetPreset::full();
      if (counts.train >= 0) p.train = counts.train;
      if (counts.val >= 0) p.val = counts.val;
      if (counts.unlabeled >= 0) p.unlabeled = counts.unlabeled;
      if (counts.scale > 0) p.scale = counts.scale;
      if (counts.spp > 0) p.spp = counts.spp;
      if (p.train + p.val + p.unlabeled == 0) throw InputError("--train", "0", "expected at least one yarn in some split");
      checkOutputFolderFillable({"-o", dir});
      const YarnDatasetSummary s = writeYarnDataset(dir, p, dataSeed);
      std::fprintf(stderr, "knityarn: %d train, %d val, %d unlabeled yarns at %dx%d, %d spp: %d render jobs in %s/jobs.jsonl "
                   "(render them with knitfarm run %s)\n", p.train, p.val, p.unlabeled, s.width, s.height, p.spp, s.jobs,
                   dir.c_str(), dir.c_str());
    } else if (*inf) {
      checkOutputs({{"the photo", photo}}, {{"-o", yarnPath}, {"--render", sidePath}, {"--outputs", outputsPath}});
      checkOutputExtension({"-o", yarnPath}, {".json"});
      checkOutputExtension({"--render", sidePath}, {".png"});
      checkOutputExtension({"--outputs", outputsPath}, {".json"});
      for (const auto& o : std::vector<RolePath>{{"-o", yarnPath}, {"--render", sidePath}, {"--outputs", outputsPath}})
        checkOutputWritable(o);
      inferOpt.perParameter = !noPerParameter;
      inferOpt.threads = threads;
      const auto nets = loadYarnNetworks(modelsDir);
      const YarnInference r = inferYarn(photo, nets, inferOpt);
      if (!sidePath.empty()) {
        ProgressBar::installInterruptHandler();
        ProgressBar bar(quiet);
        writeSideBySide(sidePath, r, nets[0], renderSpp, {albedo[0], albedo[1], albedo[2]}, roughness, threads,
                        [&](const std::string& stage, double f) { return bar.update(stage, f); });
        bar.finish();
      }
      if (!outputsPath.empty()) {
        nlohmann::json j = nlohmann::json::object();
        for (const auto& [name, v] : r.outputs) j[name] = v;
        writeFileAtomically(outputsPath, j.dump(2) + "\n");
      }
      saveYarnFile(yarnPath, r.yarn);
      if (!quiet) {
        std::map<std::string, int> bySource;
        for (const auto& [key, src] : r.source) ++bySource[src];
        std::string from;
        for (const auto& [src, n] : bySource) from += (from.empty() ? "" : ", ") + std::to_string(n) + " from " + src;
        std::fprintf(stderr, "knityarn: %s: %d plies, alpha %.3f, alpha_ply %.3f, R_ply %.3f mm (%s) in %.2f s; wrote %s%s%s\n",
                     photo.c_str(), r.yarn.plyCount, r.yarn.fiberPitch, r.yarn.plyPitch, r.yarn.plyTwistRadius, from.c_str(),
                     r.seconds, yarnPath.c_str(), sidePath.empty() ? "" : " and ", sidePath.c_str());
      }
    } else if (*chk) {
      std::vector<std::string> warnings;
      loadYarnFile(yarnPath, &warnings);
      for (const auto& w : warnings) std::printf("warning: %s\n", w.c_str());
      std::printf("%s: valid%s\n", yarnPath.c_str(), warnings.empty() ? ", inside Table 5.B.1" : "");
    }
    return 0;
  });
}
