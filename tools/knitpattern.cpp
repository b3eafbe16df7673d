// knitpattern: knit-purl patterns between their forms.
//   knitpattern convert IN OUT            (IN: pattern JSON, chart text or written instructions;
//                                          OUT by extension: .json .txt instructions.txt .svg .k)
//   knitpattern named NAME [--size C R] [--round] -o OUT
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "cli_main.h"
#include "core/error.h"
#include "core/output_paths.h"
#include "stitch/pattern_io.h"

namespace fs = std::filesystem;
using namespace knit;

int main(int argc, char** argv) {
  CLI::App app{"knitpattern: convert knit-purl patterns between JSON, chart text, written instructions, SVG charts and knitout"};
  app.require_subcommand(1);
  std::string in, out, name;
  std::vector<int> size;
  bool round = false;
  auto* conv = app.add_subcommand("convert", "read a pattern file and write it in the form OUT's extension names");
  conv->add_option("input", in, "pattern JSON, chart text or written instructions")->required();
  conv->add_option("output", out, "OUT.json, OUT.txt (chart), OUT.instructions.txt, OUT.svg or OUT.k (knitout)")->required();
  auto* named = app.add_subcommand("named", "write a named pattern tiled to a size");
  named->add_option("name", name, "stockinette, reverse_stockinette, garter, rib1x1, rib2x2, seed, moss, basketweave, checkerboard, diamond")
      ->required();
  named->add_option("--size", size, "columns and rows (default: one repeat)")->expected(2)->transform(integerIn(1, kMaxPatternSide));
  named->add_flag("--round", round, "worked in the round");
  named->add_option("-o,--output", out, "output file, as for convert")->required();
  addMemoryBudgetOption(*conv);
  addMemoryBudgetOption(*named);
  if (auto rc = parseCommandLine(app, argc, argv)) return *rc;
  return runReportingErrors("knitpattern", [&] {
    if (*conv) checkOutputs({{"the input pattern", in}}, {{"output", out}});
    checkOutputWritable({"output", out});
    Pattern p;
    std::string title;
    if (*conv) {
      if (!fs::exists(in)) throw InputError(in, "", "the pattern file does not exist");
      p = loadPattern(in);
      title = fs::path(in).stem().string();
    } else {
      try {
        p = namedPattern(name);
      } catch (const std::invalid_argument& e) {
        throw InputError(name, "", e.what());
      }
      if (!size.empty()) {
        if (double(size[0]) * size[1] > double(kMaxPatternCells))
          throw InputError(out, "--size", "expected at most " + std::to_string(kMaxPatternCells) + " stitches in all, got " +
                                              std::to_string(size[0]) + " x " + std::to_string(size[1]));
        p = p.tiled(size[1], size[0]);
      }
      p.inTheRound = round;
      title = name;
    }
    // The output's text is built in memory: bytes per stitch of each form (measured on 100 x 100
    // charts: SVG 117, knitout 26, JSON and chart text 1.1), doubled for its copy on write.
    const std::string ext = fs::path(out).extension().string();
    const double perCell = ext == ".svg" ? 120 : ext == ".k" ? 30 : 8;
    checkMemory(out, "output", 2 * perCell * double(p.cols) * double(p.rows),
                "a chart of " + std::to_string(p.cols) + " x " + std::to_string(p.rows) + " stitches as " + ext);
    savePattern(out, p, title);
    std::fprintf(stderr, "%s: %d sts x %d rows (repeat %d x %d, %s)\n", out.c_str(), p.cols, p.rows, p.repeatWidth(),
                 p.repeatHeight(), p.inTheRound ? "in the round" : "flat");
    return 0;
  });
}
