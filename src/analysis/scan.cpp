#include "analysis/scan.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>

#include "analysis/periodicity.h"
#include "analysis/type_reading.h"
#include "core/error.h"

namespace knit {

namespace {

using Clock = std::chrono::steady_clock;

std::string rectText(const cv::Rect& r) {
  return std::to_string(r.x) + "," + std::to_string(r.y) + "," + std::to_string(r.width) + "," + std::to_string(r.height);
}

/// Mean spacing of the strips' selected centres and the uncertainty u = max |d - mean| / mean
/// (Sec. 4.4.3), clamped to [lo, hi]; also the span (first and last centre, averaged).
void spacing(const std::vector<const StripSolution*>& strips, double lo, double hi, double& mean, double& u, double& first,
             double& last) {
  std::vector<double> d;
  first = last = 0;
  for (const auto* s : strips) {
    for (size_t i = 1; i < s->positions.size(); ++i) d.push_back(s->positions[i] - s->positions[i - 1]);
    first += s->positions.front() / strips.size();
    last += s->positions.back() / strips.size();
  }
  mean = 0;
  for (double v : d) mean += v / d.size();
  double dev = 0;
  for (double v : d) dev = std::max(dev, std::abs(v - mean));
  u = std::clamp(mean > 0 ? dev / mean : hi, lo, hi);
}

/// The lattice's steps along the aligned image's x and y (pixels), where the alignment found
/// the lattice: its basis turned by the alignment's rotation, each step taken along the axis
/// it lies within maxShearDeg of (the lattice's own tolerance, LatticeOptions::maxShearDeg); 0
/// for an axis without one.
cv::Point2d latticePitch(const Alignment& a, double maxShearDeg) {
  cv::Point2d pitch(0, 0);
  if (a.method != AlignmentMethod::Lattice || a.rotation.empty()) return pitch;
  const double tol = std::cos((90 - maxShearDeg) * M_PI / 180);
  for (const cv::Point2d& v : {a.rowStep, a.columnStep}) {
    const double x = a.rotation.at<double>(0, 0) * v.x + a.rotation.at<double>(0, 1) * v.y;
    const double y = a.rotation.at<double>(1, 0) * v.x + a.rotation.at<double>(1, 1) * v.y;
    const double len = std::hypot(x, y);
    if (len <= 0) continue;
    if (std::abs(y) / len < tol) pitch.x = std::abs(x);
    else if (std::abs(x) / len < tol) pitch.y = std::abs(y);
  }
  return pitch;
}

/// The stages' clock and progress. The stage and fraction last reported are what the long
/// steps inside a stage (a rotation tried, a window matched, GLPK's branch and bound) report
/// again when they ask whether to go on, so that an interrupt is honoured within a fraction of
/// a second in every stage.
class Stages {
 public:
  explicit Stages(ProgressFn progress) : progress_(std::move(progress)) {}
  void report(const std::string& stage, double f) {
    name_ = stage, fraction_ = f;
    if (progress_ && !progress_(stage, f)) throw Cancelled{};
  }
  bool keepGoing() const { return !progress_ || progress_(name_, fraction_); }
  /// Records the time since the last stage ended under `name`.
  void end(ScanResult& res, const std::string& name) {
    const auto now = Clock::now();
    res.stageSeconds.emplace_back(name, std::chrono::duration<double>(now - start_).count());
    start_ = now;
  }

 private:
  ProgressFn progress_;
  std::string name_;
  double fraction_ = 0;
  Clock::time_point start_ = Clock::now();
};

/// Everything after the rotation (Sec. 4.2-4.6) for one alignment angle: templates into the
/// aligned image, the refusals of photos without stitch structure, then the typed stages in
/// turn (likelihoodStage, countStage, gridStage), the grid read and the repeat.
void scanAligned(ScanResult& res, const cv::Mat& img, const std::vector<cv::Rect>& rects, const std::vector<TemplateSpec>& specs,
                 const std::string& photoName, const ScanOptions& o, Stages& stages, const std::function<bool()>& keepGoing);

/// How well a grid explains the likelihood maps: the mean merged likelihood at its centres.
double gridScore(const StitchGrid& g) {
  double sum = 0;
  for (float v : g.scores) sum += v;
  return g.scores.empty() ? 0.0 : sum / double(g.scores.size());
}

}  // namespace

const char* gridStrategyName(GridStrategy s) {
  switch (s) {
    case GridStrategy::None: return "none";
    case GridStrategy::Strips: return "strips";
    case GridStrategy::ThroughTemplates: return "through templates";
    case GridStrategy::ElasticRows: return "elastic rows";
    case GridStrategy::RunnerUpCount: return "runner-up count";
    case GridStrategy::RunnerUpThroughTemplates: return "runner-up count through templates";
    case GridStrategy::Greedy: return "greedy";
  }
  return "none";
}

double scanBytesPerPixel(const std::vector<TemplateSpec>& templates, double scale) {
  double area = 0;
  for (const auto& t : templates) area = std::max(area, double(t.rect.width) * double(t.rect.height));
  const double s2 = scale * scale;
  return s2 * (256.0 + 0.035 * area * s2);
}

ScanResult scanPhoto(const cv::Mat& photo, const std::string& photoName, const std::vector<TemplateSpec>& specs,
                     const ScanOptions& o) {
  ScanResult res;
  Stages stages(o.progress);
  auto progress = [&](const std::string& stage, double f) { stages.report(stage, f); };
  const std::function<bool()> keepGoing = [&] { return stages.keepGoing(); };

  // Sec. 4.2: a template per stitch type, inside the photo and large enough. A type may have
  // more than one (a stitch of it among other types looks unlike one among its own); its map
  // is the maximum over them.
  for (const auto& t : specs) {
    const auto at = std::find(res.types.begin(), res.types.end(), t.type);
    res.templateTypes.push_back(int(at - res.types.begin()));
    if (at == res.types.end()) res.types.push_back(t.type);
  }
  if (res.types.size() < 2)
    throw InputError(photoName, "--templates", "templates of at least two stitch types in the photo (e.g. knit and purl), got " +
                                                   std::to_string(res.types.size()));
  cv::Mat img;
  photo.convertTo(img, CV_32FC3, 1.0 / 255);
  if (o.scale != 1.0) cv::resize(img, img, cv::Size(), o.scale, o.scale, o.scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  std::vector<cv::Rect> rects;
  for (const auto& t : specs) {
    if ((t.rect & cv::Rect(0, 0, photo.cols, photo.rows)) != t.rect || t.rect.area() == 0)
      throw InputError(photoName, "template " + t.type,
                       "a rectangle x,y,w,h inside the " + std::to_string(photo.cols) + "x" + std::to_string(photo.rows) +
                           " image, got " + rectText(t.rect));
    const cv::Rect r(int(std::lround(t.rect.x * o.scale)), int(std::lround(t.rect.y * o.scale)),
                     int(std::lround(t.rect.width * o.scale)), int(std::lround(t.rect.height * o.scale)));
    const int side = std::min(r.width, r.height);
    if (side < kMinTemplateSide)
      throw InputError(photoName, "template " + t.type,
                       "at least " + std::to_string(kMinTemplateSide) + " px a side after scaling, got " + std::to_string(r.width) +
                           "x" + std::to_string(r.height));
    if (side < kRecommendedTemplateSide)
      res.warnings.push_back("template " + t.type + " is " + std::to_string(r.width) + "x" + std::to_string(r.height) +
                             " px after scaling; the method needs about 30x30 px for reliable matching (Sec. 5)");
    rects.push_back(r & cv::Rect(0, 0, img.cols, img.rows));
  }

  // Sec. 4.1: align the stitch grid with the image axes. The lattice of the templates'
  // matches decides; without one, the photo's projection profiles. Each angle the evidence
  // leaves open is scanned, and the grid that explains the likelihood maps best is kept.
  progress("align", 0);
  Alignment found;
  found.size = img.size();
  found.rotation = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 0);
  if (o.align) {
    if (o.latticeAlignment) found = estimateLatticeAlignment(img, rects, 30, o.lattice, keepGoing);
    if (found.method == AlignmentMethod::None) {
      cv::Size2d stitch(0, 0);
      for (const auto& r : rects) stitch.width += r.width / double(rects.size()), stitch.height += r.height / double(rects.size());
      found = estimateAlignment(img, 30, stitch, keepGoing);
    }
  }
  std::vector<double> angles{found.angleDeg};
  angles.insert(angles.end(), found.alternativesDeg.begin(), found.alternativesDeg.end());
  angles.insert(angles.end(), o.extraAnglesDeg.begin(), o.extraAnglesDeg.end());
  std::vector<ScanResult> runs;
  for (double angle : angles) {
    runs.push_back(res);
    ScanResult& r = runs.back();
    r.alignment = found;
    r.alignment.angleDeg = angle;
    scanAligned(r, img, rects, specs, photoName, o, stages, keepGoing);
  }
  size_t chosen = 0;
  for (size_t k = 1; k < runs.size(); ++k)
    if (runs[k].ok() && (!runs[chosen].ok() || gridScore(runs[k].grid) > gridScore(runs[chosen].grid))) chosen = k;
  ScanResult best = std::move(runs[chosen]);
  double others = 0;
  for (size_t k = 0; k < runs.size(); ++k) {
    const ScanResult& r = k == chosen ? best : runs[k];
    best.anglesTried.push_back({angles[k], r.ok(), r.ok() ? gridScore(r.grid) : 0.0, k == chosen});
    if (k != chosen)
      for (const auto& st : r.stageSeconds) others += st.second;
  }
  if (runs.size() > 1) best.stageSeconds.emplace_back("other angles", others);
  return best;
}

namespace {

/// The likelihood stage's output that the later stages use (Sec. 4.3).
struct Likelihoods {
  MergedLikelihood grid;                ///< merged over each type's first template: the map the grid is placed on
  std::vector<cv::Rect> gridTemplates;  ///< each type's first template (aligned-image pixels)
  std::vector<cv::Mat> gridMaps;        ///< per type, the maps `grid` merges (each type's first template)
};

/// The count stage's output (Sec. 4.4.2): the downsized map the ILPs run on, where centres can
/// be found in it, the strips, and the (columns, rows) to try in order.
struct CountHypotheses {
  double d = 0.5;  ///< the map's downsizing (GridOptions::downsize)
  cv::Mat small;
  cv::Rect valid;
  cv::Rect validFull;  ///< the same in aligned-image pixels: where every template's window fits
  double avgW = 0, avgH = 0;  ///< the grid templates' mean size (aligned-image pixels)
  std::vector<StripCount> hStrips, vStrips;
  std::vector<std::pair<int, int>> attempts;
  /// The (columns, rows) beside the chosen counts along an axis whose lattice step is known:
  /// the two best counts on the lattice of each axis, less the attempts (gridStage's
  /// strategy 3).
  std::vector<std::pair<int, int>> runnerUps;
};

/// A grid one strategy found (aligned-image pixels).
struct FoundGrid {
  std::vector<cv::Point2f> centers;
  int rows = 0, cols = 0;
  StitchExtent full;
  IlpStats ilp;
  double floor = 0;  ///< the size uncertainty's floor it was found at
};

/// Sec. 4.3, the likelihood stage: the maps per type (the maximum over its templates), merged
/// into the maximum-likelihood and label maps (in res), and the map the grid is placed on.
/// False, with res.failure, where the maps hold no stitch structure.
bool likelihoodStage(ScanResult& res, const ScanOptions& o, Stages& stages, Likelihoods& out) {
  auto progress = [&](const std::string& stage, double f) { stages.report(stage, f); };
  auto endStage = [&](const std::string& name) { stages.end(res, name); };
// Sec. 4.3: likelihood maps per type (the maximum over its templates), merged into the
  // maximum-likelihood and label maps. The grid (Sec. 4.4) is placed on each type's first
  // template alone (its strips, its map, its anchor): the further templates are for reading
  // types, and a stitch seen among the other type matches between stitches as well.
  res.maps.resize(res.types.size());
  std::vector<cv::Mat> firstMaps(res.types.size());
  std::vector<cv::Rect>& gridTemplates = out.gridTemplates;
  std::vector<size_t> firstTemplate(res.types.size());  // each type's first template
  for (size_t i = 0; i < res.templates.size(); ++i) {
    progress("match", double(i) / res.templates.size());
    MatchOptions mo = o.match;
    mo.progress = [&](double f) { return !o.progress || o.progress("match", (i + f) / res.templates.size()); };
    const cv::Mat m = likelihoodMap(res.aligned, res.templates[i], mo);
    cv::Mat& typeMap = res.maps[size_t(res.templateTypes[i])];
    if (typeMap.empty()) {
      typeMap = m;
      firstMaps[size_t(res.templateTypes[i])] = m;
      firstTemplate[size_t(res.templateTypes[i])] = i;
      gridTemplates.push_back(res.templates[i]);
    } else {
      cv::Mat larger;  // a new matrix: the first template's map stays as it was
      cv::max(typeMap, m, larger);
      typeMap = larger;
    }
  }
  res.merged = mergeLikelihoods(res.maps);
  if (o.gridMethod && *o.gridMethod != o.match.method) {
    // The grid's maps by another method, from each type's first template as above.
    MatchOptions mo = o.match;
    mo.method = *o.gridMethod;
    mo.progress = [&](double) { return !o.progress || o.progress("match", 1.0); };
    std::vector<cv::Mat> gridMaps;
    for (size_t i : firstTemplate) gridMaps.push_back(likelihoodMap(res.aligned, res.templates[i], mo));
    out.grid = mergeLikelihoods(gridMaps);
    out.gridMaps = std::move(gridMaps);
  } else {
    out.gridMaps = firstMaps;
    out.grid = gridTemplates.size() == res.templates.size() ? res.merged : mergeLikelihoods(firstMaps);
  }
  progress("match", 1);
  endStage("match");
  // Maps that do not differ between two types, or that are flat, hold no stitch structure.
  for (size_t a = 0; a < res.maps.size(); ++a)
    for (size_t b = a + 1; b < res.maps.size(); ++b)
      if (cv::norm(res.maps[a], res.maps[b], cv::NORM_INF) < 1e-6) {
        res.failure = "the likelihood maps of " + res.types[a] + " and " + res.types[b] +
                      " are the same: their templates cannot tell the stitch types apart";
        return false;
      }
  {
    double lo = 0, hi = 0;
    cv::minMaxLoc(res.merged.score, &lo, &hi);
    if (hi - lo < 1e-6) {
      res.failure = "the likelihood maps are flat: the photo shows no stitch structure matching the templates";
      return false;
    }
  }

  return true;
}

/// Sec. 4.4.2, the count stage: strips through each template on the downsized map, their
/// counts ranked, checked against the lattice (chooseStripCount) and turned into the
/// (columns, rows) to try in order. False, with res.failure, where no count is feasible.
bool countStage(ScanResult& res, const Likelihoods& lik, const ScanOptions& o, const GridOptions& gridOptions, Stages& stages,
                CountHypotheses& out) {
  auto progress = [&](const std::string& stage, double f) { stages.report(stage, f); };
  auto endStage = [&](const std::string& name) { stages.end(res, name); };
// Sec. 4.4.2: columns and rows from strips through each template, on the downsized map.
  const double d = out.d = o.grid.downsize;
  cv::Mat& small = out.small;
  cv::resize(lik.grid.score, small, cv::Size(), d, d, cv::INTER_AREA);
  const std::vector<cv::Rect>& gridTemplates = lik.gridTemplates;
  int maxW = 0, maxH = 0, minW = 1 << 30, minH = 1 << 30;
  double& avgW = out.avgW;
  double& avgH = out.avgH;
  for (const auto& t : gridTemplates) {
    maxW = std::max(maxW, t.width), maxH = std::max(maxH, t.height);
    minW = std::min(minW, t.width), minH = std::min(minH, t.height);
    avgW += double(t.width) / gridTemplates.size(), avgH += double(t.height) / gridTemplates.size();
  }
  // Where every template's window fits: the only place stitch centres can be found.
  const cv::Rect validFull = out.validFull = cv::Rect(maxW / 2, maxH / 2, res.aligned.cols - maxW, res.aligned.rows - maxH);
  const cv::Rect valid = out.valid = cv::Rect(int(std::ceil(validFull.x * d)), int(std::ceil(validFull.y * d)),
                                              int(std::floor(validFull.width * d)), int(std::floor(validFull.height * d)));
  if (valid.width < 2 || valid.height < 2) {
    res.failure = "the templates are nearly as large as the photo; no room for a grid";
    return false;
  }
  std::vector<StripCount>& hStrips = out.hStrips;
  std::vector<StripCount>& vStrips = out.vStrips;
  // Counts from c_min = w / W_max to c_max = 2 w / W_min (Sec. 4.4.2). The lower bound matters:
  // objective / n rewards fewer, better points, so counts below the true one must be ruled out.
  const double u = o.grid.stripTolerance;
  auto stripsAlong = [&](int axis, const GridOptions& g) {
    std::vector<StripCount> strips;
    for (size_t i = 0; i < gridTemplates.size(); ++i) {
      progress("grid size", (axis + double(i) / gridTemplates.size()) / 2);
      const cv::Rect& t = gridTemplates[i];
      if (axis == 0) {
        const double cy = (t.y + 0.5 * t.height) * d, hh = (0.5 + u) * t.height * d;
        strips.push_back(countAlongStrip(small, valid, 0, int(std::floor(cy - hh)), int(std::ceil(cy + hh)), avgW * d,
                                         int(valid.width / (maxW * d)), int(std::ceil(2 * valid.width / (minW * d))) + 1, g));
      } else {
        const double cx = (t.x + 0.5 * t.width) * d, hw = (0.5 + u) * t.width * d;
        strips.push_back(countAlongStrip(small, valid, 1, int(std::floor(cx - hw)), int(std::ceil(cx + hw)), avgH * d,
                                         int(valid.height / (maxH * d)), int(std::ceil(2 * valid.height / (minH * d))) + 1, g));
      }
    }
    return strips;
  };
  hStrips = stripsAlong(0, gridOptions);
  vStrips = stripsAlong(1, gridOptions);
  const StripCount *hWin, *vWin;
  auto colCounts = rankStripCounts(hStrips, o.meanStripCount, hWin), rowCounts = rankStripCounts(vStrips, o.meanStripCount, vWin);
  // The candidates are the strips' local maxima; where along one axis they are too sparse for
  // Eq. 7 at every count on every strip (a stitch type whose map is flat inside its blocks
  // peaks at few places), that axis' strips are solved again over every pixel of their lines,
  // problems of a few hundred variables. Every strip of the axis then has the same candidates,
  // so their objectives stay comparable.
  GridOptions everyPixel = gridOptions;
  everyPixel.reduceCandidates = false;
  if (colCounts.empty() && gridOptions.reduceCandidates) {
    hStrips = stripsAlong(0, everyPixel);
    colCounts = rankStripCounts(hStrips, o.meanStripCount, hWin);
    res.stripsEveryPixel[0] = true;
  }
  if (rowCounts.empty() && gridOptions.reduceCandidates) {
    vStrips = stripsAlong(1, everyPixel);
    rowCounts = rankStripCounts(vStrips, o.meanStripCount, vWin);
    res.stripsEveryPixel[1] = true;
  }
  endStage("grid size");
  if (colCounts.empty() || rowCounts.empty()) {
    res.failure = "no feasible number of stitch columns or rows along the template strips (Sec. 4.4.2)";
    return false;
  }
  res.columnsStrip = *hWin;
  res.rowsStrip = *vWin;
  // The counts from the strips, checked against the lattice's step where the alignment found
  // one, and raised for stitches at the ends of the usable area (chooseStripCount).
  if (o.refineCounts) {
    const cv::Point2d pitch = latticePitch(res.alignment, o.lattice.maxShearDeg);
    colCounts = chooseStripCount(colCounts, hStrips, pitch.x * d, o.meanStripCount, &res.countChoice[0]);
    rowCounts = chooseStripCount(rowCounts, vStrips, pitch.y * d, o.meanStripCount, &res.countChoice[1]);
  }
  const int bestCols = colCounts[0].first, bestRows = rowCounts[0].first;

  // The counts to try: the best, then the runner-up, in order of the strips' scores given up
  // (the sum over both axes of 1 - score / chosen). Only the count that matches the whole
  // area keeps Eq. 7 feasible. Along an axis whose lattice step is known, chooseStripCount has
  // weighed the neighbouring counts against it and against the stitches at the ends, so the
  // runner-up is a count it ruled out or that scored lower on both: the strips' cells and
  // the cells through the templates are tried at the chosen count alone (judgement case 21 of
  // seed 20261222, a 2 x 2 rib: 22 columns, off the lattice, were feasible with the strips'
  // cells where the true 21 were not, and that grid was kept; case 6, a rib k8 p7: 30 columns
  // where the 31st is a stitch), and the runner-ups on the lattice only where both fail.
  auto candidates = [&](const std::vector<std::pair<int, double>>& ranked, const CountChoice& choice) {
    const size_t k = o.refineCounts && choice.latticePitch > 0 ? 1 : 2;
    return std::vector<std::pair<int, double>>(ranked.begin(), ranked.begin() + long(std::min(k, ranked.size())));
  };
  auto ordered = [&](const std::vector<std::pair<int, double>>& cols, const std::vector<std::pair<int, double>>& rows) {
    std::vector<std::pair<std::pair<int, int>, double>> tries;  // ((cols, rows), loss)
    for (const auto& [c, cs] : cols)
      for (const auto& [r, rs] : rows)
        tries.push_back({{c, r}, (c == bestCols ? 0.0 : std::max(0.0, 1 - cs / colCounts[0].second)) +
                                     (r == bestRows ? 0.0 : std::max(0.0, 1 - rs / rowCounts[0].second))});
    std::stable_sort(tries.begin(), tries.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    std::vector<std::pair<int, int>> out;
    for (const auto& t : tries) out.push_back(t.first);
    return out;
  };
  out.attempts = ordered(candidates(colCounts, res.countChoice[0]), candidates(rowCounts, res.countChoice[1]));
  if (o.greedyGrid) out.attempts.resize(1);
  // The runner-ups: the two best counts of each axis, less the attempts above and less the
  // counts off the lattice, whose strips' span the lattice's step contradicts (seed
  // 20261221's case 6, a rib k5 p8, is read at 34 columns through the templates; its
  // runner-up of 33, off the lattice, fits the strips' cells but is a column short).
  if (o.compareCounts && o.refineCounts && !o.greedyGrid) {
    auto two = [](const std::vector<std::pair<int, double>>& ranked, const CountChoice& choice) {
      std::vector<std::pair<int, double>> out;
      for (const auto& rc : ranked) {
        if (out.size() == 2) break;
        if (out.empty() || std::find(choice.offLattice.begin(), choice.offLattice.end(), rc.first) == choice.offLattice.end())
          out.push_back(rc);
      }
      return out;
    };
    for (const auto& a : ordered(two(colCounts, res.countChoice[0]), two(rowCounts, res.countChoice[1])))
      if (std::find(out.attempts.begin(), out.attempts.end(), a) == out.attempts.end()) out.runnerUps.push_back(a);
  }
  return true;
}

/// Sec. 4.4, the grid stage: the named strategies in turn over the counts to try, each ILP
/// attempt recorded in res.gridAttempts. Empty, with res.failure, where none finds a grid.
std::optional<FoundGrid> gridStage(ScanResult& res, const Likelihoods& lik, const CountHypotheses& counts, const ScanOptions& o,
                                   const GridOptions& gridOptions, Stages& stages) {
  auto progress = [&](const std::string& stage, double f) { stages.report(stage, f); };
  auto endStage = [&](const std::string& name) { stages.end(res, name); };
const double d = counts.d, u = o.grid.stripTolerance, avgW = counts.avgW, avgH = counts.avgH;
  const cv::Mat& small = counts.small;
  const cv::Rect& valid = counts.valid;
  const std::vector<StripCount>& hStrips = counts.hStrips;
  const std::vector<StripCount>& vStrips = counts.vStrips;
  const std::vector<std::pair<int, int>>& attempts = counts.attempts;
  const std::vector<cv::Rect>& gridTemplates = lik.gridTemplates;
  const MergedLikelihood& gridMerged = lik.grid;
  progress("grid", 0);
  // When no count is feasible at a floor below widenedFloor (a setting, not the default), a
  // strategy repeats its search once with the size uncertainty floored there (wider P_max,
  // narrower P_min and cells).
  std::vector<GridOptions> floors{gridOptions};
  if (o.widenUncertainty && !o.greedyGrid && o.grid.minUncertainty < o.widenedFloor) {
    GridOptions w = gridOptions;
    w.minUncertainty = o.widenedFloor;
    w.maxUncertainty = std::max(o.widenedFloor + 0.05, w.maxUncertainty);
    floors.push_back(w);
  }
  // A template's centre in aligned-image pixels (pixel centres at integers).
  auto templateCentre = [](const cv::Rect& t) { return cv::Point2d(t.x + 0.5 * t.width - 0.5, t.y + 0.5 * t.height - 0.5); };
  // The templates are stitches the user marked (Sec. 4.2), so a centre lies on each: a grid
  // with every template more than offTemplatesPitch from its nearest centre lies off them.
  auto offTemplates = [&](const std::vector<cv::Point2f>& pts, const StitchExtent& ex) {
    if (pts.empty()) return false;
    for (const auto& t : gridTemplates) {
      const cv::Point2d c = templateCentre(t);
      double best = 1e30;
      for (const auto& q : pts) best = std::min(best, std::max(std::abs(q.x - c.x) / ex.w, std::abs(q.y - c.y) / ex.h));
      if (best <= o.offTemplatesPitch) return false;
    }
    return true;
  };
  // Last tried, for the failure's message.
  int lastCols = attempts.empty() ? 0 : attempts[0].first, lastRows = attempts.empty() ? 0 : attempts[0].second;
  IlpStats lastIlp;
  // One strategy: its floors, and in each the counts in order, until a grid is found.
  auto solveWith = [&](GridStrategy strategy, const std::vector<std::pair<int, int>>& attempts) -> std::optional<FoundGrid> {
    const bool anchor = strategy == GridStrategy::ThroughTemplates || strategy == GridStrategy::ElasticRows ||
                        strategy == GridStrategy::RunnerUpThroughTemplates;
    const bool elastic = strategy == GridStrategy::ElasticRows;
    for (size_t fi = elastic ? floors.size() - 1 : 0; fi < floors.size(); ++fi) {
      GridOptions g = floors[fi];
      if (elastic) g.elasticPenalty = o.elasticPenalty;
      for (size_t ai = 0; ai < attempts.size(); ++ai) {
        const auto [tryCols, tryRows] = attempts[ai];
        if (tryCols < 1 || tryRows < 1) continue;
        if (elastic && ai > 0) break;
        // Sec. 4.4.3: stitch extent and its uncertainty from the strips' solutions at this count.
        std::vector<const StripSolution*> hAgree, vAgree;
        for (const auto& st : hStrips)
          if (const StripSolution* sol = st.find(tryCols)) hAgree.push_back(sol);
        for (const auto& st : vStrips)
          if (const StripSolution* sol = st.find(tryRows)) vAgree.push_back(sol);
        StitchExtent e;
        double x0, x1, y0, y1;
        spacing(hAgree, g.minUncertainty, g.maxUncertainty, e.w, e.uw, x0, x1);
        spacing(vAgree, g.minUncertainty, g.maxUncertainty, e.h, e.uh, y0, y1);
        if (tryCols == 1) e.w = avgW * d, e.uw = u;
        if (tryRows == 1) e.h = avgH * d, e.uh = u;
        // Eq. 8 cells: an r x c regular grid over the span the strips found, each cell a pitch
        // times (1 - u) wide and high around its regular position; through the templates, the
        // cells are shifted by the templates' circular mean phase against them.
        const double px = tryCols > 1 ? (x1 - x0) / (tryCols - 1) : e.w, py = tryRows > 1 ? (y1 - y0) / (tryRows - 1) : e.h;
        if (anchor) {
          auto phase = [&](bool xAxis) {
            double sc = 0, cc = 0;
            for (const auto& t : gridTemplates) {
              // In the downsized map: (full + 0.5) d - 0.5.
              const cv::Point2d c = (templateCentre(t) + cv::Point2d(0.5, 0.5)) * d - cv::Point2d(0.5, 0.5);
              const double v = xAxis ? c.x : c.y;
              const double ang = 2 * M_PI * (v - (xAxis ? x0 : y0)) / (xAxis ? px : py);
              sc += std::sin(ang), cc += std::cos(ang);
            }
            return std::atan2(sc, cc) / (2 * M_PI);
          };
          if (tryCols > 1) x0 += phase(true) * px;
          if (tryRows > 1) y0 += phase(false) * py;
        }
        std::vector<cv::Rect> cells;
        for (int r = 0; r < tryRows; ++r)
          for (int c = 0; c < tryCols; ++c) {
            const double cx = x0 + c * px, cy = y0 + r * py;
            const double hw = 0.5 * px * (1 - e.uw), hh = 0.5 * py * (1 - e.uh);
            const cv::Rect cell = cv::Rect(cv::Point(int(std::floor(cx - hw)), int(std::floor(cy - hh))),
                                           cv::Point(int(std::ceil(cx + hw)) + 1, int(std::ceil(cy + hh)) + 1)) & valid;
            if (cell.area() > 0) cells.push_back(cell);
          }
        FoundGrid f;
        f.cols = lastCols = tryCols, f.rows = lastRows = tryRows;
        f.full = StitchExtent{e.w / d, e.h / d, e.uw, e.uh};
        f.floor = g.minUncertainty;
        GridAttempt rec{strategy, tryCols, tryRows, g.minUncertainty, false, IlpStatus::NotRun, 0};
        // Sec. 4.4.1 (or the greedy baseline of Sec. 5): the stitch centres.
        if (strategy == GridStrategy::Greedy) {
          f.centers = greedyCenters(gridMerged.score, f.full, o.greedyThreshold);
          rec.status = int(f.centers.size()) == tryRows * tryCols ? IlpStatus::Optimal : IlpStatus::Infeasible;
          res.gridAttempts.push_back(rec);
          return f;  // the baseline has one try; the caller checks its count
        }
        std::vector<cv::Point> pts = selectPoints(small, valid, e, cells, tryRows * tryCols, g, &f.ilp);
        rec.status = f.ilp.status, rec.seconds = f.ilp.seconds;
        res.gridAttempts.push_back(rec);
        if (!f.ilp.solved() && g.reduceCandidates && g.candidateRadius != 1) {
          // Local maxima of a noisy map can be too sparse for a lattice: retry with 3x3 maxima.
          GridOptions dense = g;
          dense.candidateRadius = 1;
          pts = selectPoints(small, valid, e, cells, tryRows * tryCols, dense, &f.ilp);
          rec.denseCandidates = true, rec.status = f.ilp.status, rec.seconds = f.ilp.seconds;
          res.gridAttempts.push_back(rec);
        }
        lastIlp = f.ilp;
        if (f.ilp.solved()) {
          for (const auto& p : pts) f.centers.emplace_back(float((p.x + 0.5) / d - 0.5), float((p.y + 0.5) / d - 0.5));
          return f;
        }
      }
    }
    return std::nullopt;
  };

  // The strategies in turn (Sec. 4.4, then what the benchmark needed beyond it):
  // 1. strips: the cells where the strips put them (the paper's method);
  // 2. through the templates: where one type matches at two phases (the purl bumps' brick
  //    pattern) and the other's peaks are weak, the strips and the ILP can settle on a lattice
  //    half a stitch off; a grid off the templates, or none, is solved again with its cells
  //    through them, and the first grid stays if this fails;
  // 3. the runner-up counts on the lattice (below);
  // 4. elastic rows: where no grid meets every "at least one" row (an occluded stitch has no
  //    likelihood peak), the best count once more with those rows elastic, through the
  //    templates, at the widest floor.
  std::optional<FoundGrid> kept;
  if (o.greedyGrid) {
    kept = solveWith(GridStrategy::Greedy, attempts);
    if (kept && int(kept->centers.size()) != kept->rows * kept->cols) {
      res.grid.rows = kept->rows, res.grid.cols = kept->cols;
      res.grid.centers = kept->centers;
      endStage("grid");
      res.failure = "the greedy search placed " + std::to_string(kept->centers.size()) + " stitch centres, the grid needs " +
                    std::to_string(kept->rows) + "x" + std::to_string(kept->cols) + " = " + std::to_string(kept->rows * kept->cols);
      return std::nullopt;
    }
    if (kept) res.gridStrategy = GridStrategy::Greedy;
  } else {
    const std::optional<FoundGrid> first = solveWith(GridStrategy::Strips, attempts);
    if (first && (!o.anchorTemplates || !offTemplates(first->centers, first->full))) {
      kept = first, res.gridStrategy = GridStrategy::Strips;
    } else if (o.anchorTemplates) {
      kept = solveWith(GridStrategy::ThroughTemplates, attempts);
      if (kept) {
        res.gridStrategy = GridStrategy::ThroughTemplates;
        res.warnings.push_back(!first ? "no grid was found where the strips put the cells; one with its cells through the templates was"
                                      : "the grid was half a stitch off the templates; it was solved again with its cells through them");
      } else if (first) {
        kept = first, res.gridStrategy = GridStrategy::Strips;
        res.warnings.push_back("the grid lies half a stitch off the templates, and no grid through them was found");
      }
    }
    // 3. the runner-up counts, where the chosen counts gave no grid with the strips' cells or
    //    through the templates: the two best counts of each axis that are on the lattice,
    //    with the strips' cells, then through the templates. A regular grid of a count the
    //    lattice allows explains the photo before one with regions left empty (judgement case
    //    16 of seed 20261223, a check of 2 x 5 blocks: 29 columns on the lattice, where the
    //    elastic rows at the chosen 28 leave one empty and lose a column).
    if (!kept && !counts.runnerUps.empty()) {
      const int chosenCols = lastCols, chosenRows = lastRows;
      const IlpStats chosenIlp = lastIlp;
      GridStrategy alt = GridStrategy::RunnerUpCount;
      kept = solveWith(alt, counts.runnerUps);
      if (o.anchorTemplates && (!kept || offTemplates(kept->centers, kept->full))) {
        alt = GridStrategy::RunnerUpThroughTemplates;
        kept = solveWith(alt, counts.runnerUps);
      }
      if (kept) {
        res.gridStrategy = alt;
        res.warnings.push_back("no grid was found at the chosen counts; the runner-up, " + std::to_string(kept->rows) + "x" +
                               std::to_string(kept->cols) + ", gave one" +
                               (alt == GridStrategy::RunnerUpThroughTemplates ? " through the templates" : " with the strips' cells"));
      } else {
        lastCols = chosenCols, lastRows = chosenRows, lastIlp = chosenIlp;  // the failure names the chosen counts
      }
    }
    // 4. the elastic rows.
    if (!kept && o.elasticGrid) {
      kept = solveWith(GridStrategy::ElasticRows, attempts);
      if (kept) {
        res.gridStrategy = GridStrategy::ElasticRows;
        res.warnings.push_back("no grid has a centre in every stitch-sized region (Eq. 7-8), as where stitches are occluded; this one leaves " +
                               std::to_string(kept->ilp.unmetRows) + " such regions empty");
      }
    }
  }
  if (kept && kept->floor != floors.front().minUncertainty)
    res.warnings.push_back("the grid needed the size uncertainty widened to " + std::to_string(kept->floor).substr(0, 4));
  if (!kept) {
    res.grid.rows = lastRows, res.grid.cols = lastCols;
    res.grid.ilp = lastIlp;
    endStage("grid");
    res.failure = "the stitch-grid ILP (" + std::to_string(lastRows) + "x" + std::to_string(lastCols) + " stitches, " +
                  std::to_string(lastIlp.variables) + " variables) has no solution: " + ilpStatusText(lastIlp.status);
  }
  return kept;
}

void scanAligned(ScanResult& res, const cv::Mat& img, const std::vector<cv::Rect>& rects, const std::vector<TemplateSpec>& specs,
                 const std::string& photoName, const ScanOptions& o, Stages& stages, const std::function<bool()>& keepGoing) {
  auto progress = [&](const std::string& stage, double f) { stages.report(stage, f); };
  auto endStage = [&](const std::string& name) { stages.end(res, name); };
  GridOptions gridOptions = o.grid;
  gridOptions.keepGoing = keepGoing;
  res.aligned = o.align ? applyAlignment(img, res.alignment) : img;
  for (size_t i = 0; i < rects.size(); ++i) {
    cv::Rect a = moveRectCentre(res.alignment.rotation, rects[i]);
    a.x = std::clamp(a.x, 0, std::max(0, res.aligned.cols - a.width));
    a.y = std::clamp(a.y, 0, std::max(0, res.aligned.rows - a.height));
    if ((a & cv::Rect(0, 0, res.aligned.cols, res.aligned.rows)) != a)
      throw InputError(photoName, "template " + specs[i].type, "a rectangle that fits the aligned photo");
    res.templates.push_back(a);
  }
  endStage("align");

  // A photo without stitch structure (flat, one colour) or templates that show the same
  // pixels give maps that cannot tell the types apart: a grid found on them would be noise and
  // every stitch would read as the first type. Refused with the reason (knitscan exits 3).
  {
    cv::Scalar mean, dev;
    cv::meanStdDev(res.aligned, mean, dev);
    const double spread = 255 * std::max({dev[0], dev[1], dev[2]});
    if (spread < 1.0) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.2f", spread);
      res.failure = std::string("the photo is flat (a standard deviation of ") + buf +
                    " grey levels): it shows no stitch structure to find a grid in";
      return;
    }
    // Stitches repeat at about a template's size (each template covers one stitch, Sec. 4.2):
    // a photo whose mean profiles show no such period along either axis (noise, a gradient)
    // has no grid to find. The bar of 8 lies above what white noise reaches (periodicity.h).
    {
      cv::Mat grey;
      cv::cvtColor(res.aligned, grey, cv::COLOR_BGR2GRAY);
      GrayImage g;
      g.width = grey.cols;
      g.height = grey.rows;
      g.pixels.assign(grey.begin<float>(), grey.end<float>());
      int minW = 1 << 30, maxW = 0, minH = 1 << 30, maxH = 0;
      for (const auto& t : res.templates)
        minW = std::min(minW, t.width), maxW = std::max(maxW, t.width), minH = std::min(minH, t.height), maxH = std::max(maxH, t.height);
      const double bar = o.periodicityBar;
      const double ex = periodicityEvidence(g, 0, 0.5 * minW, 1.5 * maxW), ey = periodicityEvidence(g, 1, 0.5 * minH, 1.5 * maxH);
      if (std::max(ex, ey) < bar) {
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "the photo shows no stitch structure: nothing in it repeats at about the templates' size (periodicity "
                      "%.1f across, %.1f up, where white noise stays below %.0f)", ex, ey, bar);
        res.failure = buf;
        return;
      }
    }
    for (size_t a = 0; a < res.templates.size(); ++a)
      for (size_t b = a + 1; b < res.templates.size(); ++b) {
        if (res.templateTypes[a] == res.templateTypes[b] || res.templates[a].size() != res.templates[b].size()) continue;
        if (cv::norm(res.aligned(res.templates[a]), res.aligned(res.templates[b]), cv::NORM_INF) * 255 <= 0.5) {
          res.failure = "the templates of " + res.types[size_t(res.templateTypes[a])] + " and " +
                        res.types[size_t(res.templateTypes[b])] + " show the same pixels (" + rectText(specs[a].rect) + " and " +
                        rectText(specs[b].rect) + "): the stitch types cannot be told apart";
          return;
        }
      }
  }

  Likelihoods lik;
  if (!likelihoodStage(res, o, stages, lik)) return;
  CountHypotheses counts;
  if (!countStage(res, lik, o, gridOptions, stages, counts)) return;
  const std::optional<FoundGrid> kept = gridStage(res, lik, counts, o, gridOptions, stages);
  if (!kept) return;

  // The grid read: centres sorted into rows and columns, moved onto the fitted lattice where
  // they stray, and their types read.
  const std::vector<cv::Point2f>& centers = kept->centers;
  const StitchExtent& full = kept->full;
  const IlpStats& ilp = kept->ilp;
  res.grid = sortIntoGrid(centers, kept->rows, kept->cols, res.merged.label, res.merged.score);
  res.grid.extent = full;
  res.grid.ilp = ilp;
  // A row or column the grid stops short of at the edge of the usable area, weighed whole
  // (extendGridEdges) on the map the grid was placed on.
  if (o.extendEdges && !o.greedyGrid)
    extendGridEdges(res.grid, lik.grid.score, res.merged.label, res.merged.score, counts.validFull, o.edgeRadius, res.edgeLines);
  const int rows = res.grid.rows, cols = res.grid.cols;
  if (o.regularizeGrid && !o.greedyGrid) res.gridMoved = regularizeGrid(res.grid, res.merged.label, res.merged.score);
  // BBSg's and BBS's maps count best buddies per window and change from pixel to pixel: their
  // types are read over a window. NCC's and SAD's maps are smooth and, on the benchmark, read
  // best at the pixel (docs/EVALUATION.md).
  const bool buddies = o.match.method == MatchMethod::BBSg || o.match.method == MatchMethod::BBS;
  const double window = o.readWindow >= 0 ? o.readWindow : buddies ? 0.2 : 0.0;
  if (window > 0) readStitchTypes(res.grid, res.maps, window);
  // The types read again from the photo's own stitches (readTypesFromStitches).
  if (o.readFromStitches && !o.greedyGrid)
    res.typeReading = readTypesFromStitches(res.grid, res.aligned, res.maps, lik.gridMaps, res.templates, res.templateTypes,
                                            window, o.typeReading);
  else
    res.typeReading.reason = o.greedyGrid ? "the greedy grid reads from the maps" : "not asked for (--read-types maps)";
  progress("grid", 1);
  endStage("grid");

  // Sec. 4.5-4.6: repeat size, error correction, repeat start; the cells weighted by how
  // clearly their types were read (detectRepeat).
  std::vector<float> margins;
  if (o.weightedRepeat) margins = res.typeReading.applied ? res.typeReading.margins : typeMargins(res.grid, res.maps, window);
  LabelGrid m{rows, cols, res.grid.labels, res.grid.scores, margins};
  if (rows * cols < 2) {
    res.failure = "the grid has a single stitch; no repeat can be found";
    return;
  }
  res.repeat = detectRepeat(m, int(res.types.size()));
  endStage("repeat");
  const double share = double(res.repeat.distance) / (rows * cols);
  if (share > 0.25)
    res.failure = "no repeat appears twice: the best, " + std::to_string(res.repeat.cols) + "x" + std::to_string(res.repeat.rows) +
                  " stitches, would change " + std::to_string(res.repeat.distance) + " of " + std::to_string(rows * cols) +
                  " stitches (Sec. 4.5 assumes at least two repeats)";
}

}  // namespace

}  // namespace knit
