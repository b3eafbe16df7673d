// knitbench: knitscan's evaluation on photos with known charts (Trunz et al. 2019, Sec. 5).
//   knitbench generate -o DIR [--preset full|eval|ci] [--count N] [--seed S] [--manifest | --only I]
//       renders N photos of random or named knit-purl charts with their ground truth
//   knitbench evaluate DIR [--configs bbsg,bbs,...] [--check-eg BOUND]
//       scans every photo with each method/setting: results.csv, summary.md, and the
//       speed-against-accuracy chart (speed_accuracy.csv/.png)
//   knitbench sweep -o DIR [--bases N] [--seed S] [--perturbations noise,blur,...]
//       perturbs a few base renders step by step and charts each method's e_G against it
//   knitbench chart DIR
//       redraws the charts of an evaluate or sweep directory from its CSV files
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "analysis/auto_templates.h"
#include "analysis/photo_io.h"
#include "analysis/scan.h"
#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/output_paths.h"
#include "core/random.h"
#include "core/text_file.h"
#include "evaluation/chart.h"
#include "evaluation/scan_case.h"
#include "render/image_io.h"
#include "farm/manifest.h"
#include "progress_bar.h"

namespace fs = std::filesystem;
using namespace knit;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// A method or setting compared in the evaluation.
struct Config {
  std::string name, description;
  std::function<void(ScanOptions&)> set;
  bool contextTemplates = false;  ///< a second template per type (contextTemplate)
  bool autoTemplates = false;     ///< templates proposed from the photo (proposeTemplates), not the truth's
  bool phaseCheck = true;         ///< with autoTemplates: their phase across checked on the grid (checkTemplatePhase)
};

const std::vector<Config>& configs() {
  static const std::vector<Config> all = {
      {"bbsg", "BBSg likelihoods for the types and pixel labels, the ILP grid on NCC's maps (the default)", [](ScanOptions&) {}},
      {"bbsg-own-grid", "BBSg likelihoods, the ILP grid on BBSg's own maps (Sec. 4.4 as written)",
       [](ScanOptions& o) { o.gridMethod.reset(); }},
      {"bbs", "BBS (Dekel et al.) likelihoods, ILP grid on its own maps, types from the maps", [](ScanOptions& o) { o.match.method = MatchMethod::BBS; o.gridMethod.reset(); o.readFromStitches = false; }},
      {"ncc", "normalized cross-correlation, ILP grid, types from the maps", [](ScanOptions& o) { o.match.method = MatchMethod::NCC; o.gridMethod.reset(); o.readFromStitches = false; }},
      {"sad", "sum of absolute differences, ILP grid on its own maps, types from the maps", [](ScanOptions& o) { o.match.method = MatchMethod::SAD; o.gridMethod.reset(); o.readFromStitches = false; }},
      {"bbsg-profile-align", "BBSg, aligned by the photo's projection profiles alone, not the templates' lattice", [](ScanOptions& o) { o.latticeAlignment = false; }},
      {"bbsg-no-anchor", "BBSg without the second grid solve through the templates", [](ScanOptions& o) { o.anchorTemplates = false; }},
      {"bbsg-unweighted-repeat", "BBSg with every cell weighing the same in the repeat's vote and distance (Sec. 4.5 as written)",
       [](ScanOptions& o) { o.weightedRepeat = false; }},
      {"bbsg-chosen-count", "BBSg with the chosen counts alone (no runner-up count beside a fallback's grid)",
       [](ScanOptions& o) { o.compareCounts = false; }},
      {"bbsg-no-regularize", "BBSg, the ILP's centres as they are (Sec. 4.4.1), not moved onto the lattice", [](ScanOptions& o) { o.regularizeGrid = false; }},
      {"bbsg-map-read", "BBSg, each stitch's type from the maps alone (Sec. 4.4), not read again from the photo's own stitches",
       [](ScanOptions& o) { o.readFromStitches = false; }},
      {"bbsg-pixel-read", "BBSg, each stitch type read at its centre's pixel of the label map (Sec. 4.5), not over a window", [](ScanOptions& o) { o.readWindow = 0; }},
      {"bbsg-mean-strip", "BBSg, stitch counts ranked by their mean over the template strips, not by the best strip", [](ScanOptions& o) { o.meanStripCount = true; }},
      {"bbsg-paper-count", "BBSg, the strips' best count as in the paper (not checked against the lattice, no edge stitches added)", [](ScanOptions& o) { o.refineCounts = false; }},
      {"bbsg-no-edge-lines", "BBSg, no row or column added where the grid stops short of an edge (extendGridEdges)",
       [](ScanOptions& o) { o.extendEdges = false; }},
      {"bbsg-hard-rows", "BBSg, no elastic last solve: a grid must meet every row of Eq. 7-8", [](ScanOptions& o) { o.elasticGrid = false; }},
      {"ncc-window-read", "NCC, types read over +-0.2 stitch (as BBSg), not at the centre's pixel", [](ScanOptions& o) { o.match.method = MatchMethod::NCC; o.gridMethod.reset(); o.readWindow = 0.2; o.readFromStitches = false; }},
      {"sad-window-read", "SAD, types read over +-0.2 stitch (as BBSg), not at the centre's pixel", [](ScanOptions& o) { o.match.method = MatchMethod::SAD; o.gridMethod.reset(); o.readWindow = 0.2; o.readFromStitches = false; }},
      {"bbs-pixel-read", "BBS, types read at the centre's pixel", [](ScanOptions& o) { o.match.method = MatchMethod::BBS; o.gridMethod.reset(); o.readWindow = 0; o.readFromStitches = false; }},
      {"bbsg-context", "BBSg with a second template per type: a stitch of it among the other type", [](ScanOptions&) {}, true},
      {"bbsg-auto-templates", "BBSg with templates proposed from the photo alone (knitscan --templates auto)", [](ScanOptions&) {}, false, true},
      {"bbsg-auto-templates-no-phase", "bbsg-auto-templates without the check of their phase across on the grid (checkTemplatePhase)",
       [](ScanOptions&) {}, false, true, false},
      {"bbsg-auto-templates-own-grid", "bbsg-auto-templates with the grid on BBSg's own maps", [](ScanOptions& o) { o.gridMethod.reset(); }, false, true},
      {"bbsg-greedy", "BBSg likelihoods, greedy grid (Sec. 5 baseline)", [](ScanOptions& o) { o.greedyGrid = true; }},
      {"bbsg-k5", "BBSg with 5x5 patches", [](ScanOptions& o) { o.match.patchSize = 5; }},
      {"bbsg-full-map", "BBSg, ILP on the full-size map (no 0.5 downsizing)", [](ScanOptions& o) { o.grid.downsize = 1.0; }},
      {"bbsg-gap5", "BBSg, ILP stopped at a 5% MIP gap", [](ScanOptions& o) { o.grid.mipGap = 0.05; }},
      {"bbsg-u0.2", "BBSg, stitch-size uncertainty floored at 0.2 (default 0.4), retried at 0.4", [](ScanOptions& o) { o.grid.minUncertainty = 0.2; o.grid.maxUncertainty = 0.4; }},
      {"bbsg-u0.3", "BBSg, stitch-size uncertainty floored at 0.3, retried at 0.4", [](ScanOptions& o) { o.grid.minUncertainty = 0.3; o.grid.maxUncertainty = 0.4; }},
      {"bbsg-u0.3-no-widen", "BBSg, stitch-size uncertainty floored at 0.3, no retry", [](ScanOptions& o) { o.grid.minUncertainty = 0.3; o.grid.maxUncertainty = 0.4; o.widenUncertainty = false; }},
      {"bbsg-scale0.75", "BBSg on the photo scaled by 0.75", [](ScanOptions& o) { o.scale = 0.75; }},
      {"bbsg-scale0.5", "BBSg on the photo scaled by 0.5", [](ScanOptions& o) { o.scale = 0.5; }},
  };
  return all;
}

const Config& configByName(const std::string& n) {
  for (const auto& c : configs())
    if (c.name == n) return c;
  std::string list;
  for (const auto& c : configs()) list += (list.empty() ? "" : ", ") + c.name;
  throw InputError("--configs", n, "one of " + list);
}

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

struct Run {
  ScanMetrics m;
  std::string alignMethod = "none", gridStrategy = "none";
  double alignSigmaDeg = -1;
  int anglesTried = 0;
  double seconds = 0;
  std::map<std::string, double> stages;
};

Run scanCase(const cv::Mat& photo, const std::string& name, const CaseTruth& truth, const Config& cfg, double ilpTimeLimit) {
  ScanOptions o;
  o.grid.timeLimitS = ilpTimeLimit;
  cfg.set(o);
  std::vector<TemplateSpec> templates = {{"knit", truth.knitTemplate}, {"purl", truth.purlTemplate}};
  if (cfg.contextTemplates)
    for (Stitch type : {Stitch::Knit, Stitch::Purl})
      templates.push_back({type == Stitch::Knit ? "knit" : "purl", contextTemplate(truth, type)});
  Run run;
  const auto t0 = Clock::now();
  ScanResult res;
  try {
    if (cfg.autoTemplates) {
      ProposedTemplates p = proposeTemplates(photo);
      if (!p.ok()) throw InputError(name, "--templates auto", p.failure);
      AutoTemplateOptions a;
      if (!cfg.phaseCheck) a.phaseGain = std::numeric_limits<double>::infinity();
      res = scanWithProposedTemplates(photo, name, p, o, a);
    } else {
      res = scanPhoto(photo, name, templates, o);
    }
  } catch (const InputError& e) {
    // A template that the scale makes too small: the scan is refused, which counts as lost.
    res.failure = e.what();
  }
  run.seconds = since(t0);
  for (const auto& [stage, s] : res.stageSeconds) run.stages[stage] += s;
  run.m = evaluateScan(res, truth, o.scale);
  run.alignMethod = alignmentMethodName(res.alignment.method);
  run.alignSigmaDeg = res.alignment.uncertaintyDeg;
  run.anglesTried = int(res.anglesTried.size());
  run.gridStrategy = gridStrategyName(res.gridStrategy);
  return run;
}

std::string csvEscape(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '"') c = ';';
  return s;
}

void drawSpeedAccuracy(const fs::path& dir);
std::string drawSweep(const fs::path& dir);

/// e_G with a lost grid counted as all wrong, for charts and bounds.
double eGAllOf(const ScanMetrics& m) { return m.grid.sizeOk ? m.grid.eG : 1.0; }

// ---------------------------------------------------------------------------------------
std::string caseName(int i) {
  char name[32];
  std::snprintf(name, sizeof name, "case_%03d", i);
  return name;
}

/// --manifest: each case's scene.json and a farm job list (src/farm) whose job i runs
/// `knitbench generate --only i`, so that knitfarm renders the set on a pool or Slurm.
int writeGenerateManifest(const std::string& outDir, const BenchPreset& preset, const std::string& presetName, int count,
                          uint64_t seed, int spp, bool quiet) {
  fs::create_directories(outDir);
  std::vector<farm::Job> jobs;
  for (int i = 0; i < count; ++i) {
    const std::string name = caseName(i);
    ScanCase c = drawCase(preset, seed, i);
    fs::create_directories(fs::path(outDir) / name);
    writeFileAtomically(fs::path(outDir) / name / "scene.json", c.sceneJson);
    farm::Job job;
    job.id = name;
    job.command = {"knitbench", "generate", "-o", ".", "--preset", presetName, "--count", std::to_string(count),
                   "--seed", std::to_string(seed), "--only", std::to_string(i)};
    if (spp > 0) job.command.insert(job.command.end(), {"--spp", std::to_string(spp)});
    job.inputs = {name + "/scene.json"};
    job.outputs = {name + "/photo.png", name + "/truth_overlay.png", name + "/mask.png", name + "/truth.json"};
    job.hashedOutputs = {name + "/truth.json"};  // renamed last (writeTruth)
    job.sceneHash = farm::hashHex(c.scene.hash);
    job.params = {{"/case", i}, {"/pattern", c.patternName}};
    job.samples = double(spp > 0 ? spp : c.scene.integrator.spp) * c.scene.camera.width * c.scene.camera.height;
    jobs.push_back(std::move(job));
  }
  farm::writeManifest(outDir, jobs);
  if (!quiet)
    std::fprintf(stderr, "knitbench: %d case scenes and %s in %s (render them with knitfarm run %s)\n", count,
                 farm::kManifestName, outDir.c_str(), outDir.c_str());
  return 0;
}

int generate(const std::string& outDir, const std::string& presetName, int count, uint64_t seed, int spp, bool quiet, bool exportMitsubaScenes,
             int only, bool manifest) {
  if (presetName != "ci" && presetName != "full" && presetName != "eval") throw InputError("--preset", presetName, "full, eval or ci");
  const BenchPreset preset = presetName == "ci" ? BenchPreset::ci() : presetName == "eval" ? BenchPreset::evaluation() : BenchPreset::full();
  if (only >= count) throw InputError("--only", std::to_string(only), "expected a case index below --count " + std::to_string(count));
  if (manifest) return writeGenerateManifest(outDir, preset, presetName, count, seed, spp, quiet);
  // Finished cases stay (the set resumes); a folder this run made and left empty goes, so a
  // refused or interrupted first run leaves nothing.
  const bool created = !fs::exists(outDir);
  fs::create_directories(outDir);
  struct RemoveIfEmpty {
    fs::path dir;
    bool armed;
    ~RemoveIfEmpty() {
      std::error_code ec;
      if (armed && fs::is_empty(dir, ec)) fs::remove(dir, ec);
    }
  } cleanup{outDir, created};
  ProgressBar bar(quiet);
  const auto start = Clock::now();
  const int first = only >= 0 ? only : 0, last = only >= 0 ? only + 1 : count, selected = last - first;
  for (int i = first; i < last; ++i) {
    const fs::path dir = fs::path(outDir) / caseName(i);
    ScanCase c = drawCase(preset, seed, i);
    if (spp > 0) c.scene.integrator.spp = spp;
    // Another renderer's image of the case's scene, where the folder holds one.
    const fs::path linear = dir / "linear.exr";
    const bool external = !exportMitsubaScenes && fs::exists(linear);
    auto progress = [&](const std::string& stage, double f) {
      // One stage for the whole set, so that the ETA is the set's (each case is build + render).
      const double part = stage == "render" ? 0.5 + 0.5 * std::clamp(f, 0.0, 1.0) : 0.5 * std::clamp(f, 0.0, 1.0);
      return bar.update("generate " + std::to_string(selected) + " cases", (i - first + part) / selected);
    };
    if (exportMitsubaScenes) {
      if (fs::exists(linear) || fs::exists(dir / "mitsuba" / "scene.json")) continue;
      fs::create_directories(dir);
      writeFileAtomically(dir / "scene.json", c.sceneJson);
      exportCaseToMitsuba(c, dir / "mitsuba", progress);
      continue;
    }
    // A case already generated from the same scene is kept (unless another renderer's image
    // came after its photo).
    const bool newerRender = external && fs::exists(dir / "photo.png") && fs::last_write_time(linear) > fs::last_write_time(dir / "photo.png");
    if (fs::exists(dir / "truth.json") && fs::exists(dir / "photo.png") && !newerRender) {
      std::ifstream in(dir / "scene.json");
      std::stringstream old;
      old << in.rdbuf();
      bool readable = true;
      try {
        readTruth(dir);
      } catch (const InputError&) {
        readable = false;
      }
      if (old.str() == c.sceneJson && spp <= 0 && readable) continue;
    }
    fs::create_directories(dir);
    try {
      writeFileAtomically(dir / "scene.json", c.sceneJson);
      CaseTruth truth = computeTruth(c.scene, c.repeat);
      cv::Mat img;
      if (external) {
        img = readExternalRender(c, linear);
        const std::string by = readImageAttribute(linear, "knit:renderer");
        truth.renderer = by.empty() ? "external (linear.exr)" : by;
      } else {
        img = filmToMat(renderCase(c, progress));
      }
      applySensor(img, c.sensor, truth);
      const cv::Mat photo = toneMap(img);
      AtomicFile png(dir / "photo.png"), overlay(dir / "truth_overlay.png");
      if (!cv::imwrite(png.tempPath().string(), photo) || !cv::imwrite(overlay.tempPath().string(), truthOverlay(photo, truth)))
        throw std::runtime_error(dir.string() + ": cannot write the photo");
      overlay.commit();
      png.commit();
      writeTruth(dir, truth, &c);  // last: a case with a truth.json is complete
    } catch (...) {
      // A case made from another renderer's image keeps that image (and its scene).
      if (external) {
        for (const char* f : {"photo.png", "truth_overlay.png", "mask.png", "truth.json"}) fs::remove(dir / f);
      } else {
        fs::remove_all(dir);
      }
      throw;
    }
  }
  bar.finish();
  if (!quiet) std::fprintf(stderr, "knitbench: %d cases in %s (%.0f s)\n", selected, outDir.c_str(), since(start));
  return 0;
}

// ---------------------------------------------------------------------------------------
struct Summary {
  int images = 0, sizeOk = 0, repeatOk = 0, withPattern = 0, rowsMis = 0, colsMis = 0;
  double ePx = 0, eG = 0, eP = 0, eGAll = 0, seconds = 0, worstAngle = 0;
  int ePxCount = 0, alignedWithin1 = 0;
  int offAcross = 0, offUp = 0;  ///< grids found with most points half a stitch off across / up
  std::map<std::string, double> stages;
  void add(const Run& r) {
    ++images;
    seconds += r.seconds;
    for (const auto& [k, v] : r.stages) stages[k] += v;
    if (!std::isnan(r.m.ePx)) ePx += r.m.ePx, ++ePxCount;
    eGAll += eGAllOf(r.m);
    alignedWithin1 += r.m.angleErrorDeg <= 1.0;
    worstAngle = std::max(worstAngle, r.m.angleErrorDeg);
    rowsMis += r.m.grid.rowsMiscounted;
    colsMis += r.m.grid.colsMiscounted;
    repeatOk += r.m.repeatOk;
    if (r.m.grid.found) offAcross += r.m.grid.offAcross > 0.5, offUp += r.m.grid.offUp > 0.5;
    if (r.m.grid.sizeOk) {
      ++sizeOk;
      eG += r.m.grid.eG;
      if (r.m.grid.wrongCorrected >= 0) eP += r.m.grid.eP, ++withPattern;
    }
  }
  double meanEG() const { return sizeOk ? eG / sizeOk : NAN; }
  double meanEP() const { return withPattern ? eP / withPattern : NAN; }
};

std::string num(double v, int digits = 3) {
  if (std::isnan(v)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

int evaluate(const std::string& dirName, const std::string& configList, double ilpTimeLimit, double checkEG, bool quiet) {
  std::vector<const Config*> cfgs;
  for (const auto& n : splitList(configList)) cfgs.push_back(&configByName(n));
  if (cfgs.empty()) throw InputError("--configs", configList, "at least one configuration");
  const fs::path dir = dirName;
  std::vector<fs::path> cases;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_directory() && fs::exists(e.path() / "truth.json")) cases.push_back(e.path());
  std::sort(cases.begin(), cases.end());
  if (cases.empty()) throw InputError(dirName, "", "a directory of cases written by knitbench generate (case_*/truth.json)");

  ProgressBar bar(quiet);
  std::ostringstream csv;
  csv << "case,renderer,config,grid_found,grid_ok,rows_miscounted,cols_miscounted,grid,true_cols,true_rows,cells,unmatched,missing,off_across,off_up,e_px,e_g,e_p,repeat_ok,repeat,angle_error_deg,align_method,align_sigma_deg,angles_tried,grid_strategy,seconds,align_s,match_s,strips_s,grid_s,repeat_s,failure\n";
  std::vector<Summary> sums(cfgs.size());
  const size_t total = cases.size() * cfgs.size();
  size_t done = 0;
  for (const auto& cdir : cases) {
    const CaseTruth truth = readTruth(cdir);
    const std::string photoFile = (cdir / "photo.png").string();
    const cv::Mat photo = readPhoto(photoFile, 0, "scanning");
    for (size_t k = 0; k < cfgs.size(); ++k) {
      if (!bar.update("evaluate", double(done) / total)) throw Cancelled{};
      const Run r = scanCase(photo, photoFile, truth, *cfgs[k], ilpTimeLimit);
      sums[k].add(r);
      auto st = [&](const char* s) { auto it = r.stages.find(s); return it == r.stages.end() ? 0.0 : it->second; };
      csv << cdir.filename().string() << ',' << csvEscape(truth.renderer) << ',' << cfgs[k]->name << ',' << r.m.grid.found << ',' << r.m.grid.sizeOk << ','
          << r.m.grid.rowsMiscounted << ',' << r.m.grid.colsMiscounted << ',' << r.m.gridCols << 'x' << r.m.gridRows << ','
          << r.m.grid.colsTruthMin << '-' << r.m.grid.colsTruthMax << ',' << r.m.grid.rowsTruthMin << '-' << r.m.grid.rowsTruthMax << ','
          << r.m.grid.cells << ',' << r.m.grid.unmatched << ','
          << r.m.grid.missing << ',' << num(r.m.grid.found ? r.m.grid.offAcross : NAN, 3) << ','
          << num(r.m.grid.found ? r.m.grid.offUp : NAN, 3) << ',' << num(r.m.ePx, 4) << ','
          << num(r.m.grid.found ? r.m.grid.eG : NAN, 4) << ',' << num(r.m.grid.wrongCorrected >= 0 ? r.m.grid.eP : NAN, 4) << ','
          << r.m.repeatOk << ',' << r.m.repeatCols << 'x' << r.m.repeatRows << ',' << num(r.m.angleErrorDeg, 2) << ','
          << r.alignMethod << ',' << num(r.alignSigmaDeg >= 0 ? r.alignSigmaDeg : NAN, 3) << ',' << r.anglesTried << ',' << r.gridStrategy
          << ',' << num(r.seconds, 3) << ',' << num(st("align"), 3)
          << ',' << num(st("match"), 3) << ',' << num(st("grid size"), 3) << ',' << num(st("grid"), 3) << ',' << num(st("repeat"), 3) << ','
          << csvEscape(r.m.failure) << '\n';
      ++done;
    }
  }
  bar.finish();
  writeFileAtomically(dir / "results.csv", csv.str());

  std::ostringstream md, sa;
  md << "| configuration | e_Px | e_G | e_P | grid lost | rows miscounted | columns miscounted | repeat right | e_G, lost = 1 | half a stitch off across / up | aligned within 1° | largest angle error | s per image |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  sa << "config,seconds_per_image,e_g_lost_as_1,e_g_found,grid_lost_share,images\n";
  for (size_t k = 0; k < cfgs.size(); ++k) {
    const Summary& s = sums[k];
    const double n = s.images;
    md << "| " << cfgs[k]->name << " | " << num(s.ePxCount ? s.ePx / s.ePxCount : NAN) << " | " << num(s.meanEG()) << " | "
       << num(s.meanEP()) << " | " << num(100.0 * (n - s.sizeOk) / n, 0) << " % | " << num(100.0 * s.rowsMis / n, 0) << " % | "
       << num(100.0 * s.colsMis / n, 0) << " % | " << num(100.0 * s.repeatOk / n, 0) << " % | " << num(s.eGAll / n) << " | "
       << num(100.0 * s.offAcross / n, 0) << " % / " << num(100.0 * s.offUp / n, 0) << " % | " << num(100.0 * s.alignedWithin1 / n, 0) << " % | " << num(s.worstAngle, 2) << "° | " << num(s.seconds / n, 2) << " |\n";
    sa << cfgs[k]->name << ',' << num(s.seconds / n, 3) << ',' << num(s.eGAll / n, 4) << ',' << num(s.meanEG(), 4) << ','
       << num((n - s.sizeOk) / n, 3) << ',' << s.images << '\n';
  }
  md << "\n" << cases.size() << " images; e_G and e_P over the images whose grid is right (as Table 2 of the paper), "
     << "e_P where a repeat was found; half a stitch off: grids most of whose points lie over a quarter of a stitch from the "
     << "nearest true centre that way; ILP time limit " << num(ilpTimeLimit, 0) << " s.\n";
  writeFileAtomically(dir / "summary.md", md.str());
  writeFileAtomically(dir / "speed_accuracy.csv", sa.str());
  drawSpeedAccuracy(dir);
  std::printf("%s", md.str().c_str());
  if (checkEG >= 0) {
    const double eg = sums[0].eGAll / sums[0].images;
    if (eg > checkEG) {
      std::fprintf(stderr, "knitbench: %s: mean e_G %.4f (lost grid = 1) exceeds the bound %.4f\n", cfgs[0]->name.c_str(), eg, checkEG);
      return 1;
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------
/// A perturbation of the sweep: its levels, ordered from mild to severe.
struct Perturbation {
  std::string name, unit;
  std::vector<double> levels;
};

const std::vector<Perturbation>& perturbations() {
  static const std::vector<Perturbation> all = {
      {"noise", "noise sigma (linear units at 1)", {0, 0.02, 0.05, 0.1, 0.2, 0.4}},
      {"blur", "Gaussian blur sigma (px)", {0, 1, 2, 3, 4, 6}},
      {"rotation", "in-plane rotation (deg)", {0, 5, 10, 15, 20, 30}},
      {"template_size", "template width (px)", {60, 45, 30, 25, 20, 15}},
      {"underexposure", "exposure (EV)", {0, -1, -2, -3, -4}},
      {"overexposure", "exposure (EV)", {0, 1, 2, 3, 4}},
      {"occlusion", "share of stitches occluded", {0, 0.05, 0.1, 0.2, 0.3, 0.4}},
      {"irregularity", "stitch jitter (stitch sizes; row jitter half of it)", {0, 0.04, 0.08, 0.12, 0.16, 0.2}},
  };
  return all;
}

/// Rows of a CSV file written by knitbench (no quoted fields).
std::vector<std::map<std::string, std::string>> readCsv(const fs::path& file) {
  std::istringstream in(readTextFile(file, "CSV file written by knitbench"));
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    if (header.empty()) {
      header = f;
      continue;
    }
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < header.size(); ++i) row[header[i]] = i < f.size() ? f[i] : "";
    rows.push_back(row);
  }
  return rows;
}

double csvNum(const std::map<std::string, std::string>& row, const std::string& key) {
  const auto it = row.find(key);
  if (it == row.end() || it->second.empty() || it->second == "–") return NAN;
  return std::strtod(it->second.c_str(), nullptr);
}

/// speed_accuracy.png from speed_accuracy.csv: one point per configuration.
void drawSpeedAccuracy(const fs::path& dir) {
  std::vector<ChartSeries> series;
  double yMax = 0;
  std::string images = "?";
  for (const auto& row : readCsv(dir / "speed_accuracy.csv")) {
    ChartSeries s;
    s.name = row.at("config");
    s.lines = false;
    s.points.emplace_back(csvNum(row, "seconds_per_image"), csvNum(row, "e_g_lost_as_1"));
    s.pointLabels.push_back(s.name);
    yMax = std::max(yMax, s.points.back().y);
    if (row.count("images")) images = row.at("images");
    series.push_back(s);
  }
  if (series.size() < 2) return;
  ChartSpec spec;
  spec.title = "knitscan: time against e_G on " + images + " photos (dashed: the 0.02 target)";
  spec.xLabel = "seconds per image (log scale)";
  spec.yLabel = "mean e_G, a lost grid counted as 1";
  spec.logX = true;
  spec.yMax = std::min(1.0, std::max(0.1, std::ceil(yMax * 5 + 0.25) / 5));
  spec.hLines = {0.02};
  writeChart(dir / "speed_accuracy.png", spec, series);
}

/// sweep_<perturbation>.png and breakdown.md from sweep.csv; returns the breakdown table.
std::string drawSweep(const fs::path& dir) {
  const auto rows = readCsv(dir / "sweep.csv");
  std::vector<std::string> order, methods;
  std::map<std::string, std::map<std::string, std::map<double, std::vector<double>>>> acc;  // p -> method -> level -> e_G per photo
  std::set<std::string> basesSeen;
  for (const auto& r : rows) {
    const std::string& p = r.at("perturbation");
    const std::string& m = r.at("method");
    if (std::find(order.begin(), order.end(), p) == order.end()) order.push_back(p);
    if (std::find(methods.begin(), methods.end(), m) == methods.end()) methods.push_back(m);
    basesSeen.insert(r.at("base"));
    const double eg = r.at("grid_ok") == "1" ? csvNum(r, "e_g") : 1.0;
    acc[p][m][csvNum(r, "level")].push_back(std::isnan(eg) ? 1.0 : eg);
  }
  std::ostringstream md;
  md << "| perturbation |";
  for (const auto& m : methods) md << ' ' << m << " |";
  md << "\n| --- |";
  for (size_t i = 0; i < methods.size(); ++i) md << " --- |";
  md << "\n";
  for (const auto& p : order) {
    const Perturbation* pert = nullptr;
    for (const auto& q : perturbations())
      if (q.name == p) pert = &q;
    if (!pert) continue;
    md << "| " << p << " (" << pert->unit << ") |";
    std::vector<ChartSeries> series;
    for (const auto& m : methods) {
      ChartSeries s;
      s.name = m;
      std::vector<std::pair<double, double>> medians;  // level, median e_G
      for (double level : pert->levels) {
        const auto it = acc[p][m].find(level);
        if (it == acc[p][m].end()) continue;
        // The median over the photos: a single photo whose grid is lost does not decide.
        std::vector<double> v = it->second;
        std::sort(v.begin(), v.end());
        const double median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
        s.points.emplace_back(level, median);
        medians.emplace_back(level, median);
      }
      // The breakdown point: the mildest level from which on every level fails (median e_G
      // above 0.1); failing levels before it, after which the method recovers, are listed.
      size_t from = medians.size();
      while (from > 0 && medians[from - 1].second > 0.1) --from;
      std::string breakdown = from == medians.size() ? "none up to " + num(pert->levels.back(), 2)
                              : from == 0            ? "fails unperturbed"
                                                     : num(medians[from].first, 2);
      std::string isolated;
      for (size_t i = 0; i < from; ++i)
        if (medians[i].second > 0.1) isolated += (isolated.empty() ? "" : ", ") + num(medians[i].first, 2);
      if (!isolated.empty()) breakdown += " (fails at " + isolated + ", recovers after)";
      md << ' ' << breakdown << " |";
      series.push_back(s);
    }
    md << "\n";
    ChartSpec spec;
    spec.title = "knitscan: e_G against " + p + " (median of " + std::to_string(basesSeen.size()) + " photos; dashed: 0.1)";
    spec.xLabel = pert->unit;
    spec.yLabel = "e_G, a lost grid counted as 1";
    spec.hLines = {0.1};
    writeChart(dir / ("sweep_" + p + ".png"), spec, series);
  }
  md << "\nBreakdown point: the mildest level from which on the median e_G over the " << basesSeen.size()
     << " photos, a lost grid counted as 1, exceeds 0.1 at every level.\n";
  writeFileAtomically(dir / "breakdown.md", md.str());
  return md.str();
}

/// A base photo of the sweep: its linear render (larger than the frame, so that rotated crops
/// stay inside) and truth.
struct Base {
  ScanCase c;
  cv::Mat linear;
  CaseTruth truth;
};

int sweep(const std::string& outDir, int bases, uint64_t seed, const std::string& perturbList, const std::string& methodList,
          double ilpTimeLimit, bool quiet) {
  std::vector<const Perturbation*> ps;
  for (const auto& n : splitList(perturbList)) {
    const Perturbation* found = nullptr;
    for (const auto& p : perturbations())
      if (p.name == n) found = &p;
    if (!found) {
      std::string list;
      for (const auto& p : perturbations()) list += (list.empty() ? "" : ", ") + p.name;
      throw InputError("--perturbations", n, "one of " + list);
    }
    ps.push_back(found);
  }
  std::vector<const Config*> methods;
  for (const auto& n : splitList(methodList)) methods.push_back(&configByName(n));
  fs::create_directories(outDir);

  // Base cases: upright, sharp, regular, stitch width 40 px; the frame is rendered 1.5x
  // larger each way and the perturbed photos are crops of its centre.
  BenchPreset preset = BenchPreset::full();
  preset.maxRepeat = 6;
  preset.maxRepeats = 3;
  preset.maxSide = 420;
  preset.stitchPxMin = preset.stitchPxMax = 40;
  preset.maxRotationDeg = preset.maxTiltDeg = 0;
  preset.maxStitchJitter = preset.maxRowJitter = 0;
  preset.maxNoise = preset.maxBlurPx = preset.maxExposureEv = 0;
  preset.spp = 8;
  const double enlarge = 1.5;
  // Renders: each base once, plus one per base and non-zero irregularity level.
  size_t irregularRenders = 0;
  for (auto* p : ps)
    if (p->name == "irregularity")
      for (double level : p->levels) irregularRenders += level > 0;

  ProgressBar bar(quiet);
  size_t renders = size_t(bases) * (1 + irregularRenders), rendered = 0;
  size_t scans = 0, scanned = 0;
  for (auto* p : ps) scans += p->levels.size() * methods.size() * bases;
  const double renderWeight = 0.4;  // share of the progress bar for rendering
  auto renderBase = [&](int b, double jitter) {
    Base base;
    base.c = drawCase(preset, seed, b);
    Scene& sc = base.c.scene;
    const cv::Size frame(sc.camera.width, sc.camera.height);
    sc.camera.width = int(std::lround(frame.width * enlarge));
    sc.camera.height = int(std::lround(frame.height * enlarge));
    sc.camera.fovDeg = 2 * std::atan(std::tan(sc.camera.fovDeg * M_PI / 360) * enlarge) * 180 / M_PI;
    sc.object.cols = int(std::ceil(sc.object.cols * enlarge * 1.2)) + 2;
    sc.object.rows = int(std::ceil(sc.object.rows * enlarge * 1.2)) + 2;
    const double mmW = sc.object.cols * sc.object.stitchWidthMm, mmH = sc.object.rows * sc.object.stitchHeightMm;
    const Eigen::Vector3d shift = Eigen::Vector3d(0.5 * mmW, 0.5 * mmH, 0) - sc.camera.target;
    sc.camera.target += shift;
    sc.camera.position += shift;
    sc.object.irregularity.stitchJitter = jitter;
    sc.object.irregularity.rowJitter = 0.5 * jitter;
    Film film = renderCase(base.c, [&](const std::string& stage, double f) {
      const double part = stage == "render" ? 0.5 + 0.5 * std::clamp(f, 0.0, 1.0) : 0.5 * std::clamp(f, 0.0, 1.0);
      return bar.update("sweep", renderWeight * (rendered + part) / renders + (1 - renderWeight) * double(scanned) / scans);
    });
    ++rendered;
    base.linear = filmToMat(film);
    base.truth = computeTruth(sc, base.c.repeat);
    // The frame: the centre crop of the original size.
    base.c.scene.camera.width = frame.width;
    base.c.scene.camera.height = frame.height;
    return base;
  };
  std::vector<Base> plain;
  for (int b = 0; b < bases; ++b) plain.push_back(renderBase(b, 0));

  std::ostringstream csv;
  csv << "perturbation,level,base,method,grid_ok,e_px,e_g,e_p,seconds,failure\n";
  for (auto* p : ps) {
    for (size_t li = 0; li < p->levels.size(); ++li) {
      const double level = p->levels[li];
      for (int b = 0; b < bases; ++b) {
        Base base = p->name == "irregularity" && level > 0 ? renderBase(b, level) : plain[b];
        cv::Mat img = base.linear.clone();
        CaseTruth truth = base.truth;
        truth.mask = base.truth.mask.clone();
        const cv::Size frame(base.c.scene.camera.width, base.c.scene.camera.height);
        const cv::Point2d centre(0.5 * (img.cols - 1), 0.5 * (img.rows - 1));
        double angle = 0, scale = 1;
        if (p->name == "rotation") angle = level;
        if (p->name == "template_size") scale = level / truth.stitchPx.width;
        // Rotate about the render's centre, scale, and cut out the frame.
        cv::Mat A = cv::getRotationMatrix2D(centre, angle, scale);
        const cv::Size out(int(std::lround(frame.width * scale)), int(std::lround(frame.height * scale)));
        A.at<double>(0, 2) += 0.5 * (out.width - 1) - centre.x;
        A.at<double>(1, 2) += 0.5 * (out.height - 1) - centre.y;
        transformCase(img, truth, A, out);
        SensorEffects s;
        s.seed = deriveSeed(seed, 1000 + b);
        if (p->name == "noise") s.noiseSigma = level;
        if (p->name == "blur") s.blurSigmaPx = level;
        if (p->name == "underexposure" || p->name == "overexposure") s.exposureEv = level;
        if (p->name == "occlusion") s.occludedShare = level;
        applySensor(img, s, truth);
        const cv::Mat photo = toneMap(img);
        if (b == 0) {
          char name[96];
          std::snprintf(name, sizeof name, "%s_%g.png", p->name.c_str(), level);
          AtomicFile f(fs::path(outDir) / name);
          if (!cv::imwrite(f.tempPath().string(), photo)) throw std::runtime_error((fs::path(outDir) / name).string() + ": cannot write");
          f.commit();
          // Its templates, in the form knitscan --templates-file reads, to scan it again.
          auto rect = [](const cv::Rect& r) {
            return "[" + std::to_string(r.x) + ", " + std::to_string(r.y) + ", " + std::to_string(r.width) + ", " + std::to_string(r.height) + "]";
          };
          std::snprintf(name, sizeof name, "%s_%g_templates.json", p->name.c_str(), level);
          writeFileAtomically(fs::path(outDir) / name, "{\"templates\": [{\"type\": \"knit\", \"rect\": " + rect(truth.knitTemplate) +
                                                           "}, {\"type\": \"purl\", \"rect\": " + rect(truth.purlTemplate) + "}]}\n");
        }
        for (auto* m : methods) {
          if (!bar.update("sweep", renderWeight * rendered / renders + (1 - renderWeight) * double(scanned) / scans))
            throw Cancelled{};
          const Run r = scanCase(photo, p->name, truth, *m, ilpTimeLimit);
          ++scanned;
          csv << p->name << ',' << level << ',' << b << ',' << m->name << ',' << r.m.grid.sizeOk << ',' << num(r.m.ePx, 4) << ','
              << num(r.m.grid.found ? r.m.grid.eG : NAN, 4) << ',' << num(r.m.grid.wrongCorrected >= 0 ? r.m.grid.eP : NAN, 4)
              << ',' << num(r.seconds, 3) << ',' << csvEscape(r.m.failure) << '\n';
        }
      }
    }
  }
  bar.finish();
  writeFileAtomically(fs::path(outDir) / "sweep.csv", csv.str());
  std::printf("%s", drawSweep(outDir).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knitbench: knitscan's evaluation on rendered photos with known charts"};
  app.require_subcommand(1);
  bool quiet = false;

  auto* gen = app.add_subcommand("generate", "render benchmark photos with their ground truth");
  std::string genOut, preset = "full";
  int count = 40, spp = 0;
  uint64_t seed = 1;
  gen->add_option("-o,--output", genOut, "output directory")->required();
  gen->add_option("--preset", preset,
                  "full (up to 800 px, repeats up to 12x12), eval (full's photos with ribs, welts and checks, and counts "
                  "that are not whole repeats: the judgement set, with a new seed each run) or ci (a few small photos)")
      ->capture_default_str();
  gen->add_option("--count", count, "number of photos")->capture_default_str()->transform(integerIn(1, 100000));
  gen->add_option("--seed", seed, "seed of the set")->capture_default_str()->transform(integerIn<uint64_t>(0, UINT64_MAX));
  gen->add_option("--spp", spp, "samples per pixel (default: the preset's)")->transform(integerIn(1, 1 << 20));
  int only = -1;
  bool manifest = false;
  gen->add_option("--only", only, "generate case I of the set alone (what a farm job runs)")->transform(integerIn(0, 100000 - 1));
  gen->add_flag("--manifest", manifest, "write the case scenes and a knitfarm job list (jobs.jsonl) instead of rendering");
  bool exportMitsubaScenes = false;
  gen->add_flag("--export-mitsuba", exportMitsubaScenes,
                "write each case's scene and its medium for Mitsuba 3 (CASE/mitsuba/, SGGX) instead of rendering; "
                "bench/mitsuba_photos.py renders them into CASE/linear.exr, which a later generate makes the photo from");

  auto* ev = app.add_subcommand("evaluate", "scan every photo of a set with each configuration and measure it");
  std::string evDir, configList = "bbsg,bbs,ncc,sad,bbsg-greedy";
  double ilpTime = 10, checkEG = -1;
  ev->add_option("DIR", evDir, "directory written by knitbench generate")->required();
  std::string configNames;
  for (const Config& c : configs()) configNames += (configNames.empty() ? "" : ", ") + c.name;
  ev->add_option("--configs", configList, "comma-separated configurations (" + configNames + ")")->capture_default_str();
  ev->add_option("--ilp-time-limit", ilpTime, "GLPK time limit per ILP (s)")->capture_default_str()->check(numberIn(0, 3600, true));
  ev->add_option("--check-eg", checkEG, "exit 1 if the first configuration's mean e_G (lost grid = 1) exceeds this")
      ->check(numberIn(0, 1));

  auto* sw = app.add_subcommand("sweep", "chart each method's e_G against one perturbation at a time");
  std::string swOut, perturbList = "noise,blur,rotation,template_size,underexposure,overexposure,occlusion,irregularity",
                     methodList = "bbsg,bbs,ncc,sad";
  int bases = 3;
  uint64_t swSeed = 7;
  sw->add_option("-o,--output", swOut, "output directory")->required();
  sw->add_option("--bases", bases, "base photos per level")->capture_default_str()->transform(integerIn(1, 100));
  sw->add_option("--seed", swSeed, "seed of the base photos")->capture_default_str()->transform(integerIn<uint64_t>(0, UINT64_MAX));
  sw->add_option("--perturbations", perturbList, "comma-separated perturbations")->capture_default_str();
  sw->add_option("--methods", methodList, "comma-separated configurations")->capture_default_str();
  sw->add_option("--ilp-time-limit", ilpTime, "GLPK time limit per ILP (s)")->capture_default_str()->check(numberIn(0, 3600, true));

  auto* ch = app.add_subcommand("chart", "redraw the charts of an evaluate or sweep directory from its CSV files");
  std::string chDir;
  ch->add_option("DIR", chDir, "directory with speed_accuracy.csv or sweep.csv")->required();

  for (auto* sub : {gen, ev, sw, ch}) {
    sub->add_flag("-q,--quiet", quiet, "no progress output");
    addMemoryBudgetOption(*sub);
  }
  if (auto code = parseCommandLine(app, argc, argv)) return *code;
  ProgressBar::installInterruptHandler();
  return runReportingErrors("knitbench", [&]() -> int {
    // An output folder must take new files before any photo is rendered.
    if (*gen) checkOutputFolderFillable({"-o", genOut});
    if (*sw) checkOutputFolderFillable({"-o", swOut});
    if (*gen) return generate(genOut, preset, count, seed, spp, quiet, exportMitsubaScenes, only, manifest);
    if (*ev) return evaluate(evDir, configList, ilpTime, checkEG, quiet);
    if (*ch) {
      const bool sa = fs::exists(fs::path(chDir) / "speed_accuracy.csv"), sweepCsv = fs::exists(fs::path(chDir) / "sweep.csv");
      if (!sa && !sweepCsv) throw InputError(chDir, "", "a directory with speed_accuracy.csv or sweep.csv");
      if (sa) drawSpeedAccuracy(chDir);
      if (sweepCsv) std::printf("%s", drawSweep(chDir).c_str());
      return 0;
    }
    return sweep(swOut, bases, swSeed, perturbList, methodList, ilpTime, quiet);
  });
}
