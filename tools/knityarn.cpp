// knityarn: the procedural yarn of Chapter 5.4 from the command line.
//   knityarn generate YARN.json -o FIBERS.bcc|.obj [--length MM] [--raw]
//   knityarn sample --seed S -n N -o DIR        (Appendix 5.B parameter sets)
//   knityarn check YARN.json                    (errors and Table 5.B.1 warnings)
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "cli_main.h"
#include "core/error.h"
#include "core/output_paths.h"
#include "core/random.h"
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
      fs::create_directories(dir);
      for (int i = 0; i < count; ++i) {
        YarnParams p = sampleYarnParams(deriveSeed(seed, uint64_t(i)));
        char name[32];
        std::snprintf(name, sizeof name, "yarn_%04d.json", i);
        saveYarnFile(fs::path(dir) / name, p);
      }
      std::fprintf(stderr, "wrote %d parameter sets to %s\n", count, dir.c_str());
    } else if (*chk) {
      std::vector<std::string> warnings;
      loadYarnFile(yarnPath, &warnings);
      for (const auto& w : warnings) std::printf("warning: %s\n", w.c_str());
      std::printf("%s: valid%s\n", yarnPath.c_str(), warnings.empty() ? ", inside Table 5.B.1" : "");
    }
    return 0;
  });
}
