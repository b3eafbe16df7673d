// knitscan: the knitting instructions of a knit-purl fabric from one photo (Trunz et al. 2019).
//   knitscan PHOTO --templates knit:X,Y,W,H purl:X,Y,W,H [--method bbsg|bbs|ncc|sad]
//            [--grid ilp|greedy] [-o DIR]
// Templates are rectangles (photo pixels) over one typical stitch of each type; they can also
// come from a JSON file: {"templates": [{"type": "knit", "rect": [x, y, w, h]}, ...]}.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "analysis/scan_output.h"
#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/output_paths.h"
#include "core/text_file.h"
#include "progress_bar.h"

namespace fs = std::filesystem;
using namespace knit;

namespace {

// Template rectangles in photo pixels: coordinates and sizes up to a billion pixels, so that
// x + w (and what the scan computes from them) stays inside an int.
constexpr long long kMaxTemplateCoordinate = 1000000000;
const char* const kRectNames[4] = {"x", "y", "w", "h"};

/// The range of rectangle value k (x, y, w, h): sizes are not negative.
std::string rectRange(int k) { return k < 2 ? "[-1000000000, 1000000000]" : "[0, 1000000000]"; }
bool inRectRange(int k, long long v) { return v >= (k < 2 ? -kMaxTemplateCoordinate : 0) && v <= kMaxTemplateCoordinate; }

TemplateSpec parseTemplate(const std::string& s) {
  static const std::regex re(R"(^([A-Za-z_]+):(-?\d+),(-?\d+),(\d+),(\d+)$)");
  std::smatch m;
  if (!std::regex_match(s, m, re)) throw InputError("--templates", s, "TYPE:X,Y,W,H (e.g. knit:120,80,40,40)");
  int v[4];
  for (int k = 0; k < 4; ++k) {
    const std::string digits = m[k + 2];
    long long x = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), x);
    if (ec != std::errc() || end != digits.data() + digits.size() || !inRectRange(k, x))
      throw InputError("--templates", s, std::string("expected ") + kRectNames[k] + " in " + rectRange(k) + " photo pixels, got " + digits);
    v[k] = int(x);
  }
  return {m[1], cv::Rect(v[0], v[1], v[2], v[3])};
}

std::vector<TemplateSpec> readTemplateFile(const std::string& file) {
  const nlohmann::json j = parseJson(readTextFile(file, "templates file"), file);
  if (!j.is_object() || !j.contains("templates") || !j["templates"].is_array())
    throw InputError(file, "/templates", "an array of {\"type\": name, \"rect\": [x, y, w, h]}");
  std::vector<TemplateSpec> out;
  for (size_t i = 0; i < j["templates"].size(); ++i) {
    const auto& t = j["templates"][i];
    const std::string where = "/templates/" + std::to_string(i);
    if (!t.is_object() || !t.contains("type") || !t["type"].is_string())
      throw InputError(file, where + "/type", "a stitch type name such as \"knit\"");
    if (!t.contains("rect") || !t["rect"].is_array() || t["rect"].size() != 4)
      throw InputError(file, where + "/rect", "[x, y, w, h] in photo pixels");
    for (const auto& v : t["rect"])
      if (!v.is_number_integer()) throw InputError(file, where + "/rect", "[x, y, w, h] as integers");
    const auto& r = t["rect"];
    int v[4];
    for (int k = 0; k < 4; ++k) {
      // An unsigned value above the range of long long is out of range too.
      const bool fits = !r[k].is_number_unsigned() || r[k].get<unsigned long long>() <= (unsigned long long)kMaxTemplateCoordinate;
      const long long x = fits ? r[k].get<long long>() : kMaxTemplateCoordinate + 1;
      if (!inRectRange(k, x))
        throw InputError(file, where + "/rect/" + std::to_string(k),
                         std::string("expected ") + kRectNames[k] + " in " + rectRange(k) + " photo pixels, got " + r[k].dump());
      v[k] = int(x);
    }
    out.push_back({t["type"].get<std::string>(), cv::Rect(v[0], v[1], v[2], v[3])});
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knitscan: knitting instructions (chart, written, knitout) from one photo of knit-purl fabric"};
  std::string photo, templatesFile, method = "bbsg", grid = "ilp", outDir = "knitscan-out";
  std::vector<std::string> templates;
  double scale = 1.0, gap = 1e-3, timeLimit = 30;
  int threads = 0;
  float blur = 3.f, lambdaG = 100.f;
  bool noAlign = false, debug = false, quiet = false;
  app.add_option("photo", photo, "photo of the fabric (PNG, JPEG, TIFF, ...)")->required();
  app.add_option("--templates", templates, "one rectangle per stitch type (or more: a type's map is the maximum over its templates): TYPE:X,Y,W,H in photo pixels")->expected(1, 16);
  app.add_option("--templates-file", templatesFile, "templates as JSON: {\"templates\": [{\"type\": \"knit\", \"rect\": [x,y,w,h]}]}");
  app.add_option("--method", method, "likelihood maps: bbsg (default), bbs, ncc or sad")
      ->check(CLI::IsMember({"bbsg", "bbs", "ncc", "sad"}));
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
  if (auto rc = parseCommandLine(app, argc, argv)) return *rc;

  ProgressBar::installInterruptHandler();
  ProgressBar bar(quiet);
  return runReportingErrors("knitscan", [&] {
    std::vector<TemplateSpec> specs;
    for (const auto& t : templates) specs.push_back(parseTemplate(t));
    if (!templatesFile.empty())
      for (auto& t : readTemplateFile(templatesFile)) specs.push_back(t);
    if (specs.empty()) throw InputError(photo, "--templates", "one template per stitch type (--templates or --templates-file)");
    if (!fs::exists(photo)) throw InputError(photo, "", "the photo does not exist");
    const cv::Mat img = cv::imread(photo, cv::IMREAD_COLOR);
    if (img.empty()) throw InputError(photo, "", "a readable image (PNG, JPEG, TIFF, ...); it is unreadable or corrupt");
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
    o.match.threads = threads;
    o.match.blurSigma = blur;
    o.match.lambdaG = lambdaG;
    o.greedyGrid = grid == "greedy";
    o.align = !noAlign;
    o.scale = scale;
    o.grid.mipGap = gap;
    o.grid.timeLimitS = timeLimit;
    o.progress = [&](const std::string& stage, double f) { return bar.update(stage, f); };
    const ScanResult r = scanPhoto(img, photo, specs, o);
    bar.finish();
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
      std::fprintf(stderr, "knitscan: rotated %.2f deg, grid %d x %d stitches, repeat %d x %d (starting at row %d, col %d), %zu cells corrected, %.2f s; %s/\n",
                   r.alignment.angleDeg, r.grid.cols, r.grid.rows, r.repeat.cols, r.repeat.rows, r.repeat.startRow + 1,
                   r.repeat.startCol + 1, r.repeat.correctedCells.size(), total, outDir.c_str());
    }
    return 0;
  }, [&] { bar.finish(); });
}
