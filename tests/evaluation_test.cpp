// knitscan's evaluation: the hand-knit irregularity warp, the ground truth of benchmark photos
// (projection, mask, templates), and the accuracy measures on hand-made cases with known answers.
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>

#include <cmath>
#include <map>
#include <set>

#include "analysis/scan.h"
#include "core/error.h"
#include "evaluation/scan_case.h"
#include "evaluation/scan_metrics.h"
#include "stitch/irregularity.h"
#include "stitch/loops.h"

using namespace knit;

namespace {

TEST(PatchWarp, IdentityWithoutIrregularity) {
  const PatchWarp w(Irregularity{}, 10, 10, 4.0, 3.2);
  EXPECT_TRUE(w.identity());
  EXPECT_EQ(w.apply({1.5, 2.5}), Eigen::Vector2d(1.5, 2.5));
  EXPECT_EQ(w.maxDisplacement(), 0);
}

TEST(PatchWarp, InverseUndoesTheWarpAndTheJitterHasItsSpread) {
  Irregularity irr;
  irr.stitchJitter = 0.1;
  irr.rowJitter = 0.08;
  irr.seed = 3;
  const int rows = 40, cols = 40;
  const double w = 4.0, h = 3.2;
  const PatchWarp warp(irr, rows, cols, w, h);
  ASSERT_FALSE(warp.identity());
  double worst = 0;
  for (double x = -2; x < cols * w + 2; x += 1.37)
    for (double y = -2; y < rows * h + 2; y += 1.11) {
      const Eigen::Vector2d p(x, y);
      worst = std::max(worst, (warp.invert(warp.apply(p)) - p).norm());
    }
  EXPECT_LT(worst, 1e-4);  // mm
  // The horizontal displacement of the stitch centres: standard deviation 0.1 stitch widths
  // (a normal clipped at 2.5 sigma has 0.986 of its spread).
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double dx = (warp.stitchCentre(r, c).x() - (c + 0.5) * w) / w;
      sum += dx, sum2 += dx * dx, ++n;
    }
  const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  EXPECT_NEAR(sd, 0.1 * 0.986, 0.012);
  // Uneven row heights keep the patch's total height.
  EXPECT_NEAR(warp.apply({0.5 * w, rows * h}).y() - (warp.stitchCentre(rows - 1, 0).y() - (rows - 0.5) * h), rows * h, 0.6 * h);
}

TEST(PatchWarp, WarpedCenterlineStaysSmooth) {
  // A C1 curve's largest turn between successive samples halves when the samples are twice as
  // dense; at a kink it would stay.
  Pattern p = namedPattern("seed").tiled(8, 8);
  Irregularity irr;
  irr.stitchJitter = 0.08;
  irr.rowJitter = 0.05;
  const PatchWarp warp(irr, 8, 8, 4.0, 3.2);
  auto maxTurn = [&](int samples, int row) {
    LoopShape shape = loopShapeFor(4.0, 3.2, 0.6);
    shape.samplesPerStitch = samples;
    std::vector<Eigen::Vector3d> pts = rowCenterline(p, shape, row);
    for (auto& q : pts) q.head<2>() = warp.apply(q.head<2>());
    double worst = 0;
    for (size_t i = 2; i < pts.size(); ++i) {
      const Eigen::Vector3d a = (pts[i - 1] - pts[i - 2]).normalized(), b = (pts[i] - pts[i - 1]).normalized();
      worst = std::max(worst, std::acos(std::clamp(a.dot(b), -1.0, 1.0)));
    }
    return worst;
  };
  for (int row = 0; row < 8; ++row) EXPECT_LT(maxTurn(192, row), 0.6 * maxTurn(96, row)) << "row " << row;
}

TEST(Irregularity, SceneKeyIsReadAndChecked) {
  const std::string base = R"({"lights": [{"type": "environment"}], "objects": [{"type": "knit_patch", "irregularity": )";
  Scene s = parseScene(base + R"({"stitch_jitter": 0.05, "row_jitter": 0.02, "seed": 9}}]})", "s.json");
  EXPECT_DOUBLE_EQ(s.object.irregularity.stitchJitter, 0.05);
  EXPECT_DOUBLE_EQ(s.object.irregularity.rowJitter, 0.02);
  EXPECT_EQ(s.object.irregularity.seed, 9u);
  try {
    parseScene(base + R"({"stitch_jitter": 0.5}}]})", "s.json");
    FAIL() << "accepted a jitter of half a stitch";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/objects/0/irregularity/stitch_jitter"), std::string::npos) << e.what();
  }
}

// --- ground truth ---------------------------------------------------------------------

/// A camera straight above stitch (row 5, col 6) of a 12x10 chart patch.
Scene frontalScene(double upAngleDeg) {
  const double w = 4.0, h = 3.2, D = 200;
  const double a = upAngleDeg * M_PI / 180;
  char text[1024];
  std::snprintf(text, sizeof text,
                R"({"camera": {"position": [%g, %g, %g], "target": [%g, %g, 0], "up": [%g, %g, 0], "fov_deg": 8, "resolution": [320, 240]},
                    "lights": [{"type": "environment"}],
                    "objects": [{"type": "knit_patch", "pattern": ["KKPP", "PPKK"], "stitches": [12, 10],
                                 "stitch_width_mm": %g, "stitch_height_mm": %g}]})",
                6.5 * w, 5.5 * h, D, 6.5 * w, 5.5 * h, -std::sin(a), std::cos(a), w, h);
  return parseScene(text, "frontal.json");
}

TEST(Truth, StitchCentresMaskAndTemplatesAgreeWithTheCamera) {
  const Scene s = frontalScene(0);
  const Pattern repeat = patternFromChart({"KKPP", "PPKK"});
  const CaseTruth t = computeTruth(s, repeat);
  ASSERT_EQ(t.size, cv::Size(320, 240));
  // Pixel footprint: the vertical field of view spans 2 D tan(4 deg) mm over 240 pixels.
  const double mmPerPx = 2 * 200 * std::tan(4 * M_PI / 180) / 240;
  EXPECT_NEAR(t.stitchPx.width, 4.0 / mmPerPx, 0.05);
  EXPECT_NEAR(t.stitchPx.height, 3.2 / mmPerPx, 0.05);
  EXPECT_NEAR(t.gridAngleDeg, 0, 1e-6);
  bool sawTarget = false;
  for (const auto& st : t.stitches) {
    if (st.row == 5 && st.col == 6) {
      sawTarget = true;
      EXPECT_NEAR(st.centre.x, 159.5, 1e-6);
      EXPECT_NEAR(st.centre.y, 119.5, 1e-6);
    }
    EXPECT_EQ(st.type, repeat.at(st.row % 2, st.col % 4));
    const int x = int(std::lround(st.centre.x)), y = int(std::lround(st.centre.y));
    if (x >= 0 && y >= 0 && x < 320 && y < 240) {
      EXPECT_EQ(t.mask.at<uint8_t>(y, x), st.type == Stitch::Purl ? 1 : 0);
    }
  }
  EXPECT_TRUE(sawTarget);
  // The band lies where the type changes: between columns 1 and 2 (x = 2 w) in row 5.
  const double xEdge = 159.5 + (2 * 4.0 - 6.5 * 4.0) / mmPerPx;
  EXPECT_EQ(t.mask.at<uint8_t>(120, int(std::lround(xEdge))), kMaskBand);
  EXPECT_EQ(t.mask.at<uint8_t>(120, int(std::lround(xEdge - 0.3 * 4.0 / mmPerPx))), 0);  // column 1 of row 5: K
  // Templates: a stitch of their type, a stitch inside the photo.
  for (const auto& [rect, type] : {std::pair{t.knitTemplate, 0}, std::pair{t.purlTemplate, 1}}) {
    EXPECT_TRUE((rect & cv::Rect(0, 0, 320, 240)) == rect);
    EXPECT_EQ(t.mask.at<uint8_t>(rect.y + rect.height / 2, rect.x + rect.width / 2), type);
  }
}

TEST(Truth, RotationIsTheGridAngleAndTransformsKeepTheTruthConsistent) {
  const CaseTruth rotated = computeTruth(frontalScene(10), patternFromChart({"KKPP", "PPKK"}));
  EXPECT_NEAR(std::abs(rotated.gridAngleDeg), 10, 0.01);

  CaseTruth t = computeTruth(frontalScene(0), patternFromChart({"KKPP", "PPKK"}));
  cv::Mat img(t.size, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  const cv::Mat A = cv::getRotationMatrix2D(cv::Point2f(159.5f, 119.5f), 7.0, 0.5);
  transformCase(img, t, A, cv::Size(160, 120));
  EXPECT_EQ(img.size(), cv::Size(160, 120));
  EXPECT_NEAR(t.gridAngleDeg, 7.0, 1e-6);
  EXPECT_NEAR(t.stitchPx.width, 0.5 * 4.0 / (2 * 200 * std::tan(4 * M_PI / 180) / 240), 0.05);
  int checked = 0;
  for (const auto& st : t.stitches) {
    const int x = int(std::lround(st.centre.x)), y = int(std::lround(st.centre.y));
    if (x < 0 || y < 0 || x >= 160 || y >= 120) continue;
    EXPECT_EQ(t.mask.at<uint8_t>(y, x), st.type == Stitch::Purl ? 1 : 0) << st.row << "," << st.col;
    ++checked;
  }
  EXPECT_GE(checked, 15);
}

TEST(Truth, DrawnCasesShowTwoRepeatsAndBothTypes) {
  for (const BenchPreset& preset : {BenchPreset::ci(), BenchPreset::full()})
    for (int i = 0; i < 12; ++i) {
      const ScanCase c = drawCase(preset, 5, i);
      SCOPED_TRACE(preset.name + " case " + std::to_string(i) + " " + c.patternName);
      EXPECT_LE(std::max(c.scene.camera.width, c.scene.camera.height), 1.35 * preset.maxSide);
      EXPECT_LE(c.repeat.rows, preset.maxRepeat);
      EXPECT_LE(c.repeat.cols, preset.maxRepeat);
      const CaseTruth t = computeTruth(c.scene, c.repeat);
      std::set<int> rows, cols;
      for (const auto& s : t.stitches) rows.insert(s.row), cols.insert(s.col);
      EXPECT_GE(int(cols.size()), 2 * c.repeat.cols + 1);
      EXPECT_GE(int(rows.size()), 2 * c.repeat.rows + 1);
      EXPECT_GE(t.stitchPx.width, 0.75 * preset.stitchPxMin);
      EXPECT_NE(t.knitTemplate, t.purlTemplate);
    }
}

TEST(Truth, TheEvaluationSetDrawsItsChartFamilies) {
  // The judgement set: ribs (1 x N), welts (N x 1), checks of blocks, random and named charts,
  // each a smallest repeat with both types, shown at least twice each way, half of them with
  // stitches beyond the whole repeats; the development presets draw none of that.
  const BenchPreset eval = BenchPreset::evaluation();
  std::map<std::string, int> families;
  int extra = 0, wide = 0;
  for (int i = 0; i < 30; ++i) {
    const ScanCase c = drawCase(eval, 11, i);
    SCOPED_TRACE("case " + std::to_string(i) + " " + c.patternName);
    const std::string family = c.patternName.substr(0, c.patternName.find(' '));
    ++families[family == "rib" || family == "welt" || family == "check" || family == "random" ? family : "named"];
    if (family == "rib") {
      EXPECT_EQ(c.repeat.rows, 1);
      wide += c.repeat.cols > 5 && std::count(c.repeat.cells.begin(), c.repeat.cells.end(), Stitch::Knit) > 4;
    }
    if (family == "welt") {
      EXPECT_EQ(c.repeat.cols, 1);
    }
    EXPECT_GT(std::count(c.repeat.cells.begin(), c.repeat.cells.end(), Stitch::Knit), 0);
    EXPECT_GT(std::count(c.repeat.cells.begin(), c.repeat.cells.end(), Stitch::Purl), 0);
    EXPECT_LT(c.extraX, std::max(1, c.repeat.cols));
    EXPECT_LT(c.extraY, std::max(1, c.repeat.rows));
    extra += c.extraX + c.extraY > 0;
    const CaseTruth t = computeTruth(c.scene, c.repeat);
    std::set<int> rows, cols;
    for (const auto& s : t.stitches) rows.insert(s.row), cols.insert(s.col);
    EXPECT_GE(int(cols.size()), 2 * c.repeat.cols + c.extraX + 1);
    EXPECT_GE(int(rows.size()), 2 * c.repeat.rows + c.extraY + 1);
    EXPECT_GE(t.stitchPx.width, 0.75 * eval.stitchPxMin);
  }
  for (const char* f : {"rib", "welt", "check", "random", "named"}) EXPECT_GE(families[f], 2) << f;
  EXPECT_GE(extra, 8);
  EXPECT_GE(wide, 1);  // a rib with more than 4 knit stitches
  for (const BenchPreset& dev : {BenchPreset::ci(), BenchPreset::full()})
    for (int i = 0; i < 12; ++i) {
      const ScanCase c = drawCase(dev, 5, i);
      EXPECT_TRUE(c.patternName.find(' ') == std::string::npos) << c.patternName;
      EXPECT_EQ(c.extraX + c.extraY, 0);
    }
}

// --- metrics ------------------------------------------------------------------------

TEST(Metrics, PixelErrorCountsOnlyStitchPixelsInTheValidRegion) {
  cv::Mat mask(10, 10, CV_8U, cv::Scalar(0)), labels(10, 10, CV_8U, cv::Scalar(0));
  mask.rowRange(5, 8).setTo(1);                 // 30 purl pixels
  mask.rowRange(8, 10).setTo(kMaskBand);        // 20 band pixels, not counted
  labels.rowRange(5, 8).setTo(1);
  labels(cv::Rect(0, 0, 4, 1)).setTo(1);        // 4 knit pixels read as purl
  labels(cv::Rect(0, 5, 4, 1)).setTo(0);        // 4 purl pixels read as knit
  labels.rowRange(8, 10).setTo(1);              // wrong only in the band
  long n = 0;
  EXPECT_DOUBLE_EQ(pixelError(labels, mask, cv::Rect(0, 0, 10, 10), &n), 8.0 / 80.0);
  EXPECT_EQ(n, 80);
  EXPECT_DOUBLE_EQ(pixelError(labels, mask, cv::Rect(5, 0, 5, 10), &n), 0.0);  // the errors lie left of x = 5
  EXPECT_EQ(n, 40);
}

struct GridFixture {
  std::vector<TruthStitch> truth;
  cv::Size2d px{30, 24};
  cv::Rect2d domain;
  GridFixture() {
    // 8 x 7 true stitches; the domain's edges lie half a stitch outside columns 1..6, rows 1..5.
    for (int r = 0; r < 7; ++r)
      for (int c = 0; c < 8; ++c)
        truth.push_back({r, c, (r + c) % 3 ? Stitch::Knit : Stitch::Purl, cv::Point2d(20 + c * 30.0, 200 - r * 24.0)});
    domain = cv::Rect2d(35, 68, 180, 120);
  }
  /// The grid of columns c0.., rows r0.. (bottom row first), moved by `shift` pixels.
  RecoveredGrid grid(int r0, int rows, int c0, int cols, cv::Point2d shift = {2, -1}) const {
    RecoveredGrid g;
    g.rows = rows, g.cols = cols;
    for (int r = r0; r < r0 + rows; ++r)
      for (int c = c0; c < c0 + cols; ++c) {
        const TruthStitch& t = truth[size_t(r) * 8 + c];
        g.centres.push_back(t.centre + shift);
        g.types.push_back(t.type);
        g.corrected.push_back(t.type);
      }
    return g;
  }
};

TEST(Metrics, GridEqualToTheTruthHasNoError) {
  GridFixture f;
  const GridMetrics m = compareGrid(f.grid(1, 5, 1, 6), f.truth, f.px, f.domain);
  EXPECT_TRUE(m.found);
  EXPECT_TRUE(m.sizeOk);
  EXPECT_FALSE(m.rowsMiscounted);
  EXPECT_FALSE(m.colsMiscounted);
  EXPECT_EQ(m.cells, 30);
  EXPECT_EQ(m.eG, 0);
  EXPECT_EQ(m.eP, 0);
  EXPECT_EQ(m.offAcross, 0);
  EXPECT_EQ(m.offUp, 0);
}

TEST(Metrics, WrongTypesCountInEGAndCorrectionsInEP) {
  GridFixture f;
  RecoveredGrid g = f.grid(1, 5, 1, 6);
  g.types[3] = g.types[3] == Stitch::Knit ? Stitch::Purl : Stitch::Knit;
  g.types[17] = g.types[17] == Stitch::Knit ? Stitch::Purl : Stitch::Knit;
  g.corrected[17] = g.types[17];
  const GridMetrics m = compareGrid(g, f.truth, f.px, f.domain);
  EXPECT_TRUE(m.sizeOk);
  EXPECT_DOUBLE_EQ(m.eG, 2.0 / 30);
  EXPECT_DOUBLE_EQ(m.eP, 1.0 / 30);
}

TEST(Metrics, MiscountedShiftedSlippedAndDisplacedGrids) {
  GridFixture f;
  const GridMetrics missing = compareGrid(f.grid(1, 5, 1, 5), f.truth, f.px, f.domain);
  EXPECT_FALSE(missing.sizeOk);
  EXPECT_TRUE(missing.colsMiscounted);
  EXPECT_FALSE(missing.rowsMiscounted);
  EXPECT_EQ(missing.colsTruthMin, 6);
  // The same count one column to the right: the chart is read right, but column 7 lies outside
  // the domain and column 1 is missing.
  const GridMetrics shifted = compareGrid(f.grid(1, 5, 2, 6), f.truth, f.px, f.domain);
  EXPECT_TRUE(shifted.sizeOk);
  EXPECT_EQ(shifted.eG, 0);
  EXPECT_EQ(shifted.unmatched, 5);
  EXPECT_EQ(shifted.missing, 5);
  // One point on the neighbouring stitch: it reads that stitch's type into the wrong cell.
  RecoveredGrid slipped = f.grid(1, 5, 1, 6);
  slipped.centres[8] = f.truth[size_t(2) * 8 + 4].centre;  // cell (1, 2) -> stitch (row 2, col 4)
  slipped.types[8] = f.truth[size_t(2) * 8 + 4].type;
  const GridMetrics s2 = compareGrid(slipped, f.truth, f.px, f.domain);
  EXPECT_EQ(s2.unmatched, 1);
  EXPECT_EQ(s2.missing, 1);
  EXPECT_EQ(s2.wrong, f.truth[size_t(2) * 8 + 4].type != f.truth[size_t(2) * 8 + 3].type ? 1 : 0);
  // Points half a stitch off each way match no stitch.
  const GridMetrics off = compareGrid(f.grid(1, 5, 1, 6, {15, 12}), f.truth, f.px, f.domain);
  EXPECT_EQ(off.unmatched, 30);
  EXPECT_EQ(off.eG, 1.0);
  EXPECT_EQ(off.offAcross, 1.0);
  EXPECT_EQ(off.offUp, 1.0);
  // Half a stitch off across only (0.4 of a stitch up is 9.6 px; 0.2 of one is within a quarter).
  const GridMetrics across = compareGrid(f.grid(1, 5, 1, 6, {15, 4.8}), f.truth, f.px, f.domain);
  EXPECT_EQ(across.offAcross, 1.0);
  EXPECT_EQ(across.offUp, 0.0);
  const GridMetrics up = compareGrid(f.grid(1, 5, 1, 6, {-3, 12}), f.truth, f.px, f.domain);
  EXPECT_EQ(up.offAcross, 0.0);
  EXPECT_EQ(up.offUp, 1.0);
  // One point of 30 on the midpoint between two columns.
  RecoveredGrid one = f.grid(1, 5, 1, 6, {0, 0});
  one.centres[7].x += 15;
  const GridMetrics m1 = compareGrid(one, f.truth, f.px, f.domain);
  EXPECT_DOUBLE_EQ(m1.offAcross, 1.0 / 30);
  EXPECT_EQ(m1.offUp, 0.0);
  // No grid at all.
  const GridMetrics none = compareGrid(RecoveredGrid{}, f.truth, f.px, f.domain);
  EXPECT_FALSE(none.found);
  EXPECT_FALSE(none.sizeOk);
}

}  // namespace

TEST(Scan, GridLiesOnTheStitchesWhereThePurlTemplateMatchesAtTwoPhases) {
  // Benchmark case 28 (seed 1): a purl-dominated 7x4 chart, 40 px stitches, blurred and noisy.
  // The purl bumps' brick pattern matches the purl template half a stitch off as well as on
  // the stitches, and the knit peaks are weak, so the strips and the ILP settle on a lattice
  // between the stitches (or, within the 2 s given here, on none). The grid is then solved again
  // with its cells through the templates. That is a property of BBSg's maps, so the grid is
  // placed on them here (the default places it on NCC's, below).
  const std::string dir = "data/knitscan/two_phase";
  const cv::Mat photo = cv::imread(dir + "/photo.png");
  ASSERT_FALSE(photo.empty());
  const CaseTruth truth = readTruth(dir);
  const std::vector<TemplateSpec> templates = {{"knit", truth.knitTemplate}, {"purl", truth.purlTemplate}};
  ScanOptions o;
  o.grid.timeLimitS = 2;
  o.gridMethod.reset();
  o.latticeAlignment = false;  // aligned by the profiles, the strips' grid lies off the stitches
  const ScanResult r = scanPhoto(photo, "photo.png", templates, o);
  ASSERT_TRUE(r.ok()) << r.failure;
  EXPECT_EQ(r.gridStrategy, GridStrategy::ThroughTemplates);
  EXPECT_NE(std::find_if(r.warnings.begin(), r.warnings.end(),
                         [](const std::string& w) { return w.find("its cells through") != std::string::npos; }),
            r.warnings.end())
      << "this photo should need the second solve, or the test shows nothing";
  const ScanMetrics m = evaluateScan(r, truth, 1.0);
  EXPECT_TRUE(m.grid.sizeOk);
  EXPECT_EQ(m.grid.unmatched, 0);
  EXPECT_LE(m.grid.eG, 0.02);
  EXPECT_EQ(m.grid.eP, 0);
  // Aligned by the templates' lattice (the default), the strips' grid lies on the stitches.
  ScanOptions own;
  own.gridMethod.reset();
  const ScanResult l = scanPhoto(photo, "photo.png", templates, own);
  ASSERT_TRUE(l.ok()) << l.failure;
  EXPECT_EQ(l.alignment.method, AlignmentMethod::Lattice);
  EXPECT_EQ(l.gridStrategy, GridStrategy::Strips);
  const ScanMetrics ml = evaluateScan(l, truth, 1.0);
  EXPECT_TRUE(ml.grid.sizeOk);
  EXPECT_LE(ml.grid.eG, 0.02);
  EXPECT_LT(ml.angleErrorDeg, 0.3);
  // The default, the grid on NCC's maps, reads the same chart, whichever alignment.
  for (bool lattice : {true, false}) {
    ScanOptions d;
    d.grid.timeLimitS = 2;
    d.latticeAlignment = lattice;
    const ScanResult n = scanPhoto(photo, "photo.png", templates, d);
    ASSERT_TRUE(n.ok()) << n.failure;
    const ScanMetrics mn = evaluateScan(n, truth, 1.0);
    EXPECT_TRUE(mn.grid.sizeOk) << "lattice alignment " << lattice;
    EXPECT_EQ(mn.grid.unmatched, 0) << "lattice alignment " << lattice;
    EXPECT_LE(mn.grid.eG, 0.02) << "lattice alignment " << lattice;
  }
}
