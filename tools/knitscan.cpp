// knitscan: the knitting instructions of a knit-purl fabric from one photo (Trunz et al. 2019).
//   knitscan PHOTO --templates knit:X,Y,W,H purl:X,Y,W,H [--method bbsg|bbs|ncc|sad]
//            [--grid ilp|greedy] [-o DIR]
// Templates are rectangles (photo pixels) over one typical stitch of each type; they can also
// come from a JSON file: {"templates": [{"type": "knit", "rect": [x, y, w, h]}, ...]}.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "analysis/auto_templates.h"
#include "analysis/photo_io.h"
#include "analysis/scan_output.h"
#include "analysis/templates_io.h"
#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/budget.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/output_paths.h"
#include "core/text_file.h"
#include "progress_bar.h"

namespace fs = std::filesystem;
using namespace knit;


int main(int argc, char** argv) {
  CLI::App app{"knitscan: knitting instructions (chart, written, knitout) from one photo of knit-purl fabric"};
  std::string photo, templatesFile, method = "bbsg", gridMaps = "ncc", readTypes = "stitches", grid = "ilp", outDir = "knitscan-out";
  std::vector<std::string> templates;
  double scale = 1.0, gap = 1e-3, timeLimit = 30;
  int threads = 0;
  float blur = 3.f, lambdaG = 100.f;
  bool noAlign = false, debug = false, quiet = false;
  app.add_option("photo", photo, "photo of the fabric (PNG, JPEG, TIFF, ...)")->required();
  app.add_option("--templates", templates, "one rectangle per stitch type (or more: a type's map is the maximum over its templates): TYPE:X,Y,W,H in photo pixels; or auto: one knit and one purl template proposed from the photo")->expected(1, 16);
  app.add_option("--templates-file", templatesFile, "templates as JSON: {\"templates\": [{\"type\": \"knit\", \"rect\": [x,y,w,h]}]}");
  app.add_option("--method", method, "likelihood maps: bbsg (default), bbs, ncc or sad")
      ->check(CLI::IsMember({"bbsg", "bbs", "ncc", "sad"}));
  app.add_option("--grid-maps", gridMaps, "the maps the grid is placed on (strips, counts, centres): ncc (default) or another method's, or same (--method's own); the types and pixel labels are --method's")
      ->check(CLI::IsMember({"same", "bbsg", "bbs", "ncc", "sad"}));
  app.add_option("--read-types", readTypes,
                 "stitches (default): each cell's type read again by a discriminant fitted to the photo's own stitches, started from the maps; maps: from the likelihood maps alone (Sec. 4.4)")
      ->check(CLI::IsMember({"stitches", "maps"}));
  app.add_option("--grid", grid, "stitch grid: ilp (default, GLPK) or greedy")->check(CLI::IsMember({"ilp", "greedy"}));
  app.add_option("-o,--output", outDir, "output directory (default knitscan-out)");
  app.add_option("--scale", scale, "resize the photo by this factor first")->check(numberIn(0.05, 4.0));
  app.add_option("--ilp-gap", gap, "GLPK relative MIP gap (default 1e-3)")->check(numberIn(0.0, 1.0));
  app.add_option("--ilp-time-limit", timeLimit, "GLPK time limit per ILP in seconds (default 30)")->check(numberIn(0.1, 3600.0));
  app.add_option("--threads", threads, "matching threads (default: all cores)")->transform(integerIn(1, 1024));
  app.add_option("--blur", blur, "Gaussian smoothing in pixels before BBS features (default 3)")->check(numberIn(0.0, 10.0));
  app.add_option("--lambda-g", lambdaG, "gradient weight of BBSg, Eq. 4 (default 100)")->check(numberIn(0.0, 1e6));
  app.add_flag("--no-align", noAlign, "skip the rotation of Sec. 4.1");
  app.add_flag("--debug", debug, "on failure, still write the likelihood maps and the partial grid");
  app.add_flag("-q,--quiet", quiet, "no progress output");
  addMemoryBudgetOption(app);
  if (auto rc = parseCommandLine(app, argc, argv)) return *rc;

  ProgressBar::installInterruptHandler();
  ProgressBar bar(quiet);
  return runReportingErrors("knitscan", [&] {
    std::vector<TemplateSpec> specs;
    const bool autoTemplates = templates.size() == 1 && templates[0] == "auto";
    if (autoTemplates && !templatesFile.empty())
      throw InputError("--templates", "auto", "either --templates auto or --templates-file, not both");
    if (!autoTemplates)
      for (const auto& t : templates) specs.push_back(parseTemplateOption(t));
    if (!templatesFile.empty())
      for (auto& t : loadTemplatesFile(templatesFile)) specs.push_back(t);
    ProposedTemplates proposed;
    cv::Mat img;
    if (autoTemplates) {
      // The proposal's stitches are at most a third of the photo a side; the budget is checked
      // again with the templates proposed, before the scan.
      img = readPhoto(photo, scanBytesPerPixel({}, scale), "scanning");
      proposed = proposeTemplates(img);
      if (!proposed.ok()) {
        std::fprintf(stderr, "knitscan: %s: --templates auto: %s\n", photo.c_str(), proposed.failure.c_str());
        return 3;
      }
      specs = proposed.templates;
      checkMemory(photo, "--templates auto", double(img.cols) * img.rows * scanBytesPerPixel(specs, scale), "scanning the photo");
      if (!quiet)
        std::fprintf(stderr, "knitscan: templates proposed: knit:%d,%d,%d,%d purl:%d,%d,%d,%d (stitch %.1f x %.1f px; %d and %d windows of each look)\n",
                     specs[0].rect.x, specs[0].rect.y, specs[0].rect.width, specs[0].rect.height, specs[1].rect.x, specs[1].rect.y,
                     specs[1].rect.width, specs[1].rect.height, proposed.stitch.width, proposed.stitch.height, proposed.windows[0],
                     proposed.windows[1]);
    }
    if (specs.empty()) throw InputError(photo, "--templates", "one template per stitch type (--templates, --templates-file or --templates auto)");
    // The chart, the instructions and knitout know knit and purl; another type is refused
    // before any work instead of scanned into a report without a pattern.
    for (const auto& t : specs)
      if (t.type != "knit" && t.type != "purl")
        throw InputError(templatesFile.empty() ? std::string("--templates") : templatesFile, t.type,
                         "a stitch type knit or purl (the pattern forms know no other)");
    // Its size is checked against the memory budget before it is decoded.
    if (img.empty()) img = readPhoto(photo, scanBytesPerPixel(specs, scale), "scanning");
    // The fixed names written into DIR must not be the photo or the templates file.
    std::vector<std::string> types;
    for (const auto& t : specs)
      if (std::find(types.begin(), types.end(), t.type) == types.end()) types.push_back(t.type);
    std::vector<RolePath> outputs;
    for (const auto& f : scanOutputFiles(outDir, types)) outputs.push_back({"-o", f});
    checkOutputs({{"the photo", photo}, {"the templates file", templatesFile}}, outputs);
    // DIR (an existing folder or a new one) must take the temporary folder its files are
    // written into: they appear in DIR together at the end, and an interrupt leaves nothing.
    checkOutputFolderWritable({"-o", outDir}, true);

    ScanOptions o;
    o.match.method = matchMethodFromName(method);
    o.readFromStitches = readTypes == "stitches";
    if (gridMaps == "same")
      o.gridMethod.reset();
    else
      o.gridMethod = matchMethodFromName(gridMaps);
    o.match.threads = threads;
    o.match.blurSigma = blur;
    o.match.lambdaG = lambdaG;
    o.greedyGrid = grid == "greedy";
    o.align = !noAlign;
    o.scale = scale;
    o.grid.mipGap = gap;
    o.grid.timeLimitS = timeLimit;
    o.progress = [&](const std::string& stage, double f) { return bar.update(stage, f); };
    const ScanResult r = autoTemplates ? scanWithProposedTemplates(img, photo, proposed, o) : scanPhoto(img, photo, specs, o);
    bar.finish();
    if (!quiet && r.templatePhase && r.templatePhase->shifted)
      std::fprintf(stderr, "knitscan: templates moved half a stitch across (the cells' two-look residual %.3f there against %.3f): knit:%d,%d,%d,%d purl:%d,%d,%d,%d\n",
                   0.5 * (r.templatePhase->residual[1] + r.templatePhase->residual[3]),
                   0.5 * (r.templatePhase->residual[0] + r.templatePhase->residual[2]), proposed.templates[0].rect.x,
                   proposed.templates[0].rect.y, proposed.templates[0].rect.width, proposed.templates[0].rect.height,
                   proposed.templates[1].rect.x, proposed.templates[1].rect.y, proposed.templates[1].rect.width,
                   proposed.templates[1].rect.height);
    for (const auto& w : r.warnings) std::fprintf(stderr, "knitscan: warning: %s\n", w.c_str());
    {
      AtomicDir out(outDir);
      writeScanOutputs(out.tempPath(), photo, r, o, debug);
      if (ProgressBar::interrupted()) throw Cancelled{};
      out.commit();
    }
    if (!r.ok()) {
      std::fprintf(stderr, "knitscan: %s: %s%s\n", photo.c_str(), r.failure.c_str(),
                   debug ? " (maps and report written for inspection)" : " (rerun with --debug for the maps)");
      return 3;
    }
    if (!quiet) {
      double total = 0;
      for (const auto& [name, s] : r.stageSeconds) total += s;
      char angle[96];
      if (r.alignment.uncertaintyDeg >= 0)
        std::snprintf(angle, sizeof angle, "%.2f +- %.2f deg (%s)", r.alignment.angleDeg, r.alignment.uncertaintyDeg,
                      alignmentMethodName(r.alignment.method));
      else
        std::snprintf(angle, sizeof angle, "%.2f deg (%s)", r.alignment.angleDeg, alignmentMethodName(r.alignment.method));
      std::fprintf(stderr, "knitscan: rotated %s, grid %d x %d stitches (%s), repeat %d x %d (starting at row %d, col %d), %zu cells corrected, %.2f s; %s/\n",
                   angle, r.grid.cols, r.grid.rows, gridStrategyName(r.gridStrategy), r.repeat.cols, r.repeat.rows, r.repeat.startRow + 1,
                   r.repeat.startCol + 1, r.repeat.correctedCells.size(), total, outDir.c_str());
    }
    return 0;
  }, [&] { bar.finish(); });
}
