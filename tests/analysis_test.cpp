// knitscan's steps on constructed inputs, and the whole pipeline on a photo rendered by
// knitrender from a known chart (tests/data/knitscan/photo_scene.json).
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <functional>
#include <numeric>
#include <random>

#include "analysis/alignment.h"
#include "analysis/auto_templates.h"
#include "analysis/periodicity.h"
#include "analysis/photo_io.h"
#include "analysis/repeat.h"
#include "analysis/scan.h"
#include "analysis/scan_output.h"
#include "analysis/stitch_grid.h"
#include "analysis/template_matching.h"
#include "analysis/templates_io.h"
#include "analysis/type_reading.h"
#include "core/budget.h"
#include "core/error.h"
#include "stitch/pattern.h"

using namespace knit;

namespace {

const char* kPhoto = "data/knitscan/photo.png";
// The photo shows the chart below tiled over a 14 x 14 patch; a typical knit and purl stitch.
const std::vector<std::string> kChart = {"KKKPPP", "KKKPPP", "PPPKKK", "PPPKKK"};
const std::vector<TemplateSpec> kTemplates = {{"knit", cv::Rect(240, 225, 40, 32)}, {"purl", cv::Rect(120, 225, 40, 32)}};

/// Planted likelihood map: Gaussian blobs (sigma 3 px, height 1) at a jittered lattice plus noise.
cv::Mat plantedMap(int rows, int cols, double pitchX, double pitchY, cv::Point2d origin, std::vector<cv::Point2d>& centres,
                   uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> jitter(0, 1.0), noise(0, 0.03);
  const cv::Size size(int(origin.x * 2 + (cols - 1) * pitchX), int(origin.y * 2 + (rows - 1) * pitchY));
  cv::Mat m(size, CV_32F, cv::Scalar(0.2));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) centres.emplace_back(origin.x + c * pitchX + jitter(rng), origin.y + r * pitchY + jitter(rng));
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      double v = 0;
      for (const auto& p : centres) v = std::max(v, std::exp(-((x - p.x) * (x - p.x) + (y - p.y) * (y - p.y)) / (2 * 9.0)));
      m.at<float>(y, x) += float(0.6 * v + noise(rng));
    }
  return m;
}

LabelGrid tiledLabels(const std::vector<std::string>& repeat, int rows, int cols) {
  LabelGrid g{rows, cols, {}, {}};
  const int rr = int(repeat.size()), rc = int(repeat[0].size());
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) g.labels.push_back(repeat[i % rr][j % rc] == 'P');
  g.scores.assign(g.labels.size(), 0.5f);
  return g;
}

}  // namespace

TEST(BestBuddies, IdenticalSetsScoreOneAndPermutationDoesNotMatter) {
  cv::Mat P(50, 5, CV_32F);
  cv::randu(P, 0, 1);
  EXPECT_DOUBLE_EQ(bestBuddiesSimilarity(P, P), 1.0);
  cv::Mat Q;
  cv::flip(P, Q, 0);  // the same points in reverse order
  EXPECT_DOUBLE_EQ(bestBuddiesSimilarity(P, Q), 1.0);
}

TEST(BestBuddies, OutliersOnlyLowerTheScoreByTheirShare) {
  // 40 inliers shared, 10 far outliers in Q: the inliers stay best buddies (Dekel et al.'s
  // robustness to clutter), so BBS = 40 / 50.
  cv::Mat P(40, 3, CV_32F);
  cv::randu(P, 0, 1);
  cv::Mat out(10, 3, CV_32F);
  cv::randu(out, 100, 101);
  cv::Mat Q;
  cv::vconcat(P + 0.001, out, Q);
  cv::Mat P2;
  cv::vconcat(P, out + 50, P2);
  EXPECT_NEAR(bestBuddiesSimilarity(P2, Q), 40.0 / 50 + 1.0 / 50, 1.0 / 50 + 1e-9);
}

TEST(TemplateMatching, EveryMethodPeaksAtTheTemplateItself) {
  cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  img.convertTo(img, CV_32FC3, 1.0 / 255);
  for (MatchMethod m : {MatchMethod::BBSg, MatchMethod::BBS, MatchMethod::NCC, MatchMethod::SAD}) {
    MatchOptions o;
    o.method = m;
    const cv::Rect t = kTemplates[0].rect;
    const cv::Mat map = likelihoodMap(img, t, o);
    cv::Point at;
    cv::minMaxLoc(map, nullptr, nullptr, nullptr, &at);
    EXPECT_LE(std::abs(at.x - (t.x + t.width / 2)), 3) << matchMethodName(m);
    EXPECT_LE(std::abs(at.y - (t.y + t.height / 2)), 3) << matchMethodName(m);
  }
}

TEST(Alignment, UprightPhotoStaysAndARotatedOneIsMeasured) {
  cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  EXPECT_LT(std::abs(estimateAlignment(img).angleDeg), 0.5);
  for (double deg : {-9.0, 6.0, 13.0}) {
    // Rotate the fabric counter-clockwise by deg and crop the upright part.
    Alignment truth;
    truth.angleDeg = -deg;  // applyAlignment rotates by -angle
    const cv::Mat rotated = applyAlignment(img, truth, 0);
    const Alignment a = estimateAlignment(rotated);
    EXPECT_NEAR(a.angleDeg, deg, 0.5) << "rotated by " << deg;
  }
}

/// A drawn fabric: stitches w x h on a lattice turned counter-clockwise by `deg` (stitch (0, 0)
/// at the photo's centre moved by `shift` lattice steps), each a knit V
/// (two slanted legs) or a purl bump (a flat arc) by `purl(row, col)`, blurred and noisy, with
/// grey discs over `discs` scattered stitches. Also the rectangles of a knit and a purl stitch
/// near the centre, upright in the photo, as a user draws them.
cv::Mat drawnFabric(double deg, double w, double h, const std::function<bool(int, int)>& purl, int discs,
                    std::vector<TemplateSpec>& templates, uint32_t seed, cv::Point2d shift = {0, 0}, double legFoot = 0) {
  const cv::Size size(520, 440);
  cv::Mat img(size, CV_8UC3, cv::Scalar(40, 60, 90));
  const double t = deg * M_PI / 180, c = std::cos(t), s = std::sin(t);
  const cv::Point2d a1(w * c, -w * s), a2(h * s, h * c);
  const cv::Point2d o = cv::Point2d(0.5 * size.width, 0.5 * size.height) + shift.x * a1 + shift.y * a2;
  auto at = [&](double i, double j) { return o + i * a1 + j * a2; };
  auto pt = [](cv::Point2d p) { return cv::Point(int(std::lround(p.x * 16)), int(std::lround(p.y * 16))); };
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(-5, 5);
  std::vector<cv::Point2d> knitNear, purlNear;
  for (int j = -14; j <= 14; ++j)
    for (int i = -14; i <= 14; ++i) {
      const cv::Point2d ctr = at(i, j);
      if (ctr.x < -w || ctr.y < -h || ctr.x > size.width + w || ctr.y > size.height + h) continue;
      const cv::Scalar yarn(120, 170, 220);
      if (purl(j, i)) {
        // A bump across the upper half and the smile of the loop below.
        for (double u = -0.42; u < 0.42; u += 0.02)
          cv::line(img, pt(at(i + u, j - 0.25 * std::cos(u * M_PI))), pt(at(i + u + 0.02, j - 0.25 * std::cos((u + 0.02) * M_PI))),
                   yarn, int(0.16 * h), cv::LINE_AA, 4);
        cv::line(img, pt(at(i - 0.3, j + 0.3)), pt(at(i + 0.3, j + 0.3)), yarn * 0.8, int(0.12 * h), cv::LINE_AA, 4);
      } else {
        // The legs run from the loop's shoulders to its foot, `legFoot` stitches either side of the axis.
        cv::line(img, pt(at(i - 0.32, j - 0.4)), pt(at(i - legFoot, j + 0.4)), yarn, int(0.2 * w), cv::LINE_AA, 4);
        cv::line(img, pt(at(i + 0.32, j - 0.4)), pt(at(i + legFoot, j + 0.4)), yarn * 0.9, int(0.2 * w), cv::LINE_AA, 4);
      }
      if (std::abs(i) <= 3 && std::abs(j) <= 3) (purl(j, i) ? purlNear : knitNear).push_back(ctr);
    }
  for (int k = 0; k < discs; ++k)
    cv::circle(img, pt(at(pick(rng), pick(rng))), int(0.55 * h * 16), cv::Scalar(150, 150, 150), cv::FILLED, cv::LINE_AA, 4);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.0);
  cv::Mat noise(size, CV_8UC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(6));
  img += noise;
  templates.clear();
  for (const auto& [type, near] : {std::pair{"knit", knitNear}, std::pair{"purl", purlNear}}) {
    const cv::Point2d p = near.front();
    templates.push_back({type, cv::Rect(int(std::lround(p.x - 0.5 * w)), int(std::lround(p.y - 0.5 * h)), int(w), int(h))});
  }
  return img;
}

TEST(Alignment, TheLatticeOfTheTemplatesMatchesGivesTheAngleOfThePhoto) {
  // The rendered photo (a check of 3 x 2 blocks) turned by known angles; the templates follow.
  cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  for (double deg : {0.0, -13.0, -6.0, 9.0, 14.0}) {
    Alignment truth;
    truth.angleDeg = -deg;
    const cv::Mat rotated = applyAlignment(img, truth, 0);
    std::vector<cv::Rect> rects;
    for (const auto& t : kTemplates) rects.push_back(moveRectCentre(truth.rotation, t.rect));
    const Alignment a = estimateLatticeAlignment(rotated, rects);
    ASSERT_EQ(a.method, AlignmentMethod::Lattice) << deg;
    EXPECT_NEAR(a.angleDeg, deg, 0.3) << deg;
    EXPECT_GT(a.uncertaintyDeg, 0) << deg;
    EXPECT_LT(a.uncertaintyDeg, 0.3) << deg;
    // One stitch along the row and one along the column: 40 x 32 px.
    EXPECT_NEAR(std::hypot(a.rowStep.x, a.rowStep.y), 40, 2) << deg;
    EXPECT_NEAR(std::hypot(a.columnStep.x, a.columnStep.y), 32, 2) << deg;
  }
}

TEST(Alignment, BlocksBandsRibsAndDiscsDoNotTurnTheLattice) {
  // Charts whose strongest structure is not the stitch: a check of 3 x 4 blocks, a welt (four
  // knit rows, four purl rows), a 2 x 2 rib, a 9 x 2 repeat of small stitches; each with grey
  // discs over 8 stitches, at angles up to 15 degrees.
  const std::vector<std::pair<std::string, std::function<bool(int, int)>>> charts = {
      {"check 3x4 blocks", [](int r, int c) { return ((r + 400) / 4 + (c + 300) / 3) % 2 == 1; }},
      {"welt 4/4", [](int r, int) { return (r + 400) / 4 % 2 == 1; }},
      {"rib 2x2", [](int, int c) { return (c + 400) / 2 % 2 == 1; }},
      {"9x2 repeat", [](int r, int c) { return ((c + 450) % 9 < 4) != ((r + 400) % 2 == 1); }},
  };
  uint32_t seed = 1;
  for (const auto& [name, purl] : charts)
    for (double deg : {-14.0, -4.0, 7.5, 15.0}) {
      std::vector<TemplateSpec> specs;
      const double w = name == "9x2 repeat" ? 26 : 36, h = 0.82 * w;
      const cv::Mat img = drawnFabric(deg, w, h, purl, 8, specs, seed++);
      std::vector<cv::Rect> rects;
      for (const auto& t : specs) rects.push_back(t.rect);
      const Alignment a = estimateLatticeAlignment(img, rects);
      ASSERT_EQ(a.method, AlignmentMethod::Lattice) << name << " at " << deg;
      EXPECT_NEAR(a.angleDeg, deg, 0.5) << name << " at " << deg;
      EXPECT_NEAR(std::hypot(a.rowStep.x, a.rowStep.y), w, 0.05 * w) << name << " at " << deg;
    }
}

TEST(Scan, EveryAngleLeftOpenIsScannedAndTheGridThatExplainsTheMapsBestIsKept) {
  // The upright test photo scanned at the alignment's angle and at 6 and -11 degrees as well:
  // the aligned angle must win on the mean likelihood at the grid's centres (a grid turned
  // off the stitches is placed on weaker matches, or not found), and the result be the one
  // the single-angle scan gives.
  const cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  const ScanResult one = scanPhoto(img, kPhoto, kTemplates, ScanOptions{});
  ASSERT_TRUE(one.ok()) << one.failure;
  ASSERT_EQ(one.anglesTried.size(), 1u);
  ScanOptions o;
  o.extraAnglesDeg = {6, -11};
  const ScanResult all = scanPhoto(img, kPhoto, kTemplates, o);
  ASSERT_TRUE(all.ok()) << all.failure;
  ASSERT_EQ(all.anglesTried.size(), 3u);
  EXPECT_TRUE(all.anglesTried[0].chosen);
  EXPECT_FALSE(all.anglesTried[1].chosen);
  EXPECT_FALSE(all.anglesTried[2].chosen);
  EXPECT_NEAR(all.anglesTried[1].angleDeg, 6, 1e-9);
  for (size_t k = 1; k < 3; ++k)
    if (all.anglesTried[k].gridFound) EXPECT_LT(all.anglesTried[k].gridScore, all.anglesTried[0].gridScore) << k;
  EXPECT_EQ(all.alignment.angleDeg, one.alignment.angleDeg);
  EXPECT_EQ(all.grid.labels, one.grid.labels);
  EXPECT_EQ(all.repeat.corrected.labels, one.repeat.corrected.labels);
  bool timed = false;
  for (const auto& st : all.stageSeconds) timed = timed || st.first == "other angles";
  EXPECT_TRUE(timed);
}

TEST(AutoTemplates, ProposedTemplatesLieOnStitchesOfTheirType) {
  // Drawn fabrics (knit Vs and purl bumps on a turned lattice whose stitches are off the
  // photo's centre by a third of a stitch across and a fifth up): the stitch size is found,
  // each template's centre is within a quarter stitch of a stitch of its own type across the
  // row, and both templates share one phase up the column (the proposal keeps the probe's
  // there, auto_templates.h), within half a stitch.
  struct Chart {
    std::string name;
    std::function<bool(int, int)> purl;
    double legFoot;
  };
  const std::vector<Chart> charts = {
      {"check 3x4 blocks", [](int r, int c) { return ((r + 400) / 4 + (c + 300) / 3) % 2 == 1; }, 0},
      {"welt 4/4", [](int r, int) { return (r + 400) / 4 % 2 == 1; }, 0},
      {"rib 2x2", [](int, int c) { return (c + 400) / 2 % 2 == 1; }, 0},
      // Mostly knit columns of legs nearly parallel: the legs repeat every half stitch across,
      // a stronger autocorrelation peak than the stitch's own at some angles.
      {"rib k4 p1, upright legs", [](int, int c) { return (c + 400) % 5 == 4; }, 0.15},
  };
  uint32_t seed = 11;
  const cv::Point2d shift(1.0 / 3, 0.2);
  for (const auto& [name, purl, legFoot] : charts)
    for (double deg : {-9.0, 6.0}) {
      std::vector<TemplateSpec> truth;
      const double w = 36, h = 0.82 * w;
      const cv::Mat img = drawnFabric(deg, w, h, purl, 0, truth, seed++, shift, legFoot);
      const ProposedTemplates p = proposeTemplates(img);
      ASSERT_TRUE(p.ok()) << name << " at " << deg << ": " << p.failure;
      EXPECT_NEAR(p.stitch.width, w, 0.05 * w) << name << " at " << deg;
      EXPECT_NEAR(p.stitch.height, h, 0.05 * h) << name << " at " << deg;
      const double t = deg * M_PI / 180, c = std::cos(t), s = std::sin(t);
      const cv::Point2d a1(w * c, -w * s), a2(h * s, h * c);
      const cv::Point2d o = cv::Point2d(0.5 * img.cols, 0.5 * img.rows) + shift.x * a1 + shift.y * a2;
      std::vector<double> phaseUp;
      for (const auto& spec : p.templates) {
        // The template's centre in lattice coordinates (drawnFabric's stitch (i, j) is at o + i a1 + j a2).
        const cv::Point2d d = cv::Point2d(spec.rect.x + 0.5 * spec.rect.width - 0.5, spec.rect.y + 0.5 * spec.rect.height - 0.5) - o;
        const double det = a1.x * a2.y - a2.x * a1.y;
        const double fi = (d.x * a2.y - a2.x * d.y) / det, fj = (a1.x * d.y - d.x * a1.y) / det;
        const int i = int(std::lround(fi)), j = int(std::lround(fj));
        EXPECT_LT(std::abs(fi - i), 0.25) << name << " at " << deg << ", " << spec.type;
        EXPECT_EQ(purl(j, i), spec.type == "purl") << name << " at " << deg << ", " << spec.type;
        phaseUp.push_back(fj - j);
      }
      ASSERT_EQ(phaseUp.size(), 2u);
      EXPECT_LT(std::abs(std::remainder(phaseUp[0] - phaseUp[1], 1.0)), 0.15) << name << " at " << deg;
    }
}

TEST(StitchGrid, StripCountsThePlantedColumns) {
  std::vector<cv::Point2d> c;
  const cv::Mat m = plantedMap(3, 12, 20, 16, {15, 12}, c, 1);
  GridOptions o;
  const cv::Rect valid(0, 0, m.cols, m.rows);
  const StripCount strip = countAlongStrip(m, valid, 0, 20, 36, 20, 6, 24, o);
  ASSERT_NE(strip.best(), nullptr);
  const StripSolution& s = *strip.best();
  EXPECT_EQ(s.count, 12);
  ASSERT_EQ(s.positions.size(), 12u);
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(s.positions[i], c[12 + i].x, 2.5);
}

TEST(StitchGrid, PointSelectionIlpReturnsThePlantedGrid) {
  std::vector<cv::Point2d> c;
  const int rows = 6, cols = 8;
  const cv::Mat m = plantedMap(rows, cols, 20, 16, {14, 12}, c, 2);
  GridOptions o;
  StitchExtent e{20, 16, 0.2, 0.2};
  std::vector<cv::Rect> cells;
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) cells.emplace_back(int(14 + k * 20 - 8), int(12 + r * 16 - 6), 17, 13);
  IlpStats st;
  const auto pts = selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, cells, rows * cols, o, &st);
  ASSERT_EQ(st.status, IlpStatus::Optimal);
  ASSERT_EQ(int(pts.size()), rows * cols);
  for (const auto& p : c) {
    double best = 1e9;
    for (const auto& q : pts) best = std::min(best, std::hypot(q.x - p.x, q.y - p.y));
    EXPECT_LE(best, 2.5) << "planted centre " << p;
  }
}

TEST(StitchGrid, CandidateReductionKeepsTheOptimumOfTheIlpOverEveryPixel) {
  std::vector<cv::Point2d> c;
  const int rows = 2, cols = 3;
  const cv::Mat m = plantedMap(rows, cols, 20, 16, {14, 12}, c, 4);
  StitchExtent e{20, 16, 0.2, 0.2};
  GridOptions reduced, all;
  all.reduceCandidates = false;
  IlpStats a, b;
  selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, {}, rows * cols, reduced, &a);
  selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, {}, rows * cols, all, &b);
  ASSERT_EQ(a.status, IlpStatus::Optimal);
  ASSERT_EQ(b.status, IlpStatus::Optimal);
  EXPECT_GT(b.variables, 10 * a.variables);
  EXPECT_NEAR(a.objective, b.objective, 2e-3 * b.objective);
}

TEST(StitchGrid, RowsImpliedByOthersAreLeftOutWithoutChangingTheSolution) {
  std::vector<cv::Point2d> c;
  const int rows = 4, cols = 5;
  const cv::Mat m = plantedMap(rows, cols, 20, 16, {14, 12}, c, 5);
  StitchExtent e{20, 16, 0.4, 0.4};
  std::vector<cv::Rect> cells;
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) cells.emplace_back(int(14 + k * 20 - 6), int(12 + r * 16 - 5), 13, 11);
  GridOptions dropped, kept;
  kept.dropImpliedRows = false;
  IlpStats a, b;
  auto pa = selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, cells, rows * cols, dropped, &a);
  auto pb = selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, cells, rows * cols, kept, &b);
  ASSERT_EQ(a.status, IlpStatus::Optimal);
  ASSERT_EQ(b.status, IlpStatus::Optimal);
  EXPECT_EQ(a.variables, b.variables);
  EXPECT_LT(2 * a.constraints, b.constraints);
  EXPECT_NEAR(a.objective, b.objective, 1e-9 * b.objective);
  auto less = [](const cv::Point& p, const cv::Point& q) { return p.y != q.y ? p.y < q.y : p.x < q.x; };
  std::sort(pa.begin(), pa.end(), less);
  std::sort(pb.begin(), pb.end(), less);
  EXPECT_EQ(pa, pb);
}

TEST(StitchGrid, ElasticRowsLeaveOnlyTheRowsNoGridCanMeetEmpty) {
  std::vector<cv::Point2d> c;
  const int rows = 2, cols = 3;
  const cv::Mat m = plantedMap(rows, cols, 20, 16, {14, 12}, c, 6);
  StitchExtent e{20, 16, 0.2, 0.2};
  // Two Eq. 8 cells 7 px apart, closer than w_min = 16: no grid has a point in both.
  const cv::Point p0(int(std::lround(c[0].x)), int(std::lround(c[0].y)));
  const std::vector<cv::Rect> cells{cv::Rect(p0.x - 1, p0.y - 1, 3, 3), cv::Rect(p0.x + 6, p0.y - 1, 3, 3)};
  GridOptions hard, elastic;
  elastic.elasticPenalty = 2;
  IlpStats a, b;
  EXPECT_TRUE(selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, cells, rows * cols, hard, &a).empty());
  EXPECT_FALSE(a.solved());
  const auto pts = selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), e, cells, rows * cols, elastic, &b);
  ASSERT_TRUE(b.solved()) << ilpStatusText(b.status);
  EXPECT_EQ(b.unmetRows, 1);
  ASSERT_EQ(int(pts.size()), rows * cols);
  // Every planted centre is found, the one in the first cell included.
  for (const auto& p : c) {
    double best = 1e9;
    for (const auto& q : pts) best = std::min(best, std::hypot(q.x - p.x, q.y - p.y));
    EXPECT_LE(best, 2.5) << "planted centre " << p;
  }
}

TEST(StitchGrid, CountsFollowTheLatticeAndKeepTheStitchesAtTheEnds) {
  // A strip of n centres every `pitch` from `first`, objective / n `score`, gaps at `gap`.
  auto sol = [](int n, double first, double pitch, double score, double gap) {
    StripSolution s{n, score, {}};
    for (int i = 0; i < n; ++i) s.positions.push_back(first + i * pitch);
    s.gapLevel = gap;
    return s;
  };
  auto order = [](const std::vector<std::pair<int, double>>& v) {
    std::vector<int> c;
    for (const auto& [n, score] : v) c.push_back(n);
    return c;
  };
  // Skipped stitch (judgement case 6's columns, map pixels): 33 centres over 13..435 score
  // 0.618, 34 over 13..443 score 0.611; the lattice's step is 12.885, so the span of 33 is
  // 32.75 steps (a stitch passed), that of 34 is 33.4.
  {
    StripCount s;
    s.solutions = {sol(33, 13, 422.0 / 32, 0.6181, 0.45), sol(34, 13, 430.0 / 33, 0.6106, 0.45)};
    const std::vector<std::pair<int, double>> ranked{{33, 0.6181}, {34, 0.6106}};
    CountChoice c;
    EXPECT_EQ(order(chooseStripCount(ranked, {s}, 12.885, false, &c)), (std::vector<int>{34, 33}));
    EXPECT_EQ(c.offLattice, (std::vector<int>{33}));
    // Without the lattice the edge rule alone keeps 33: the 34th point scores 0.364, nearer the
    // gaps (0.45) than the stitches (0.618).
    EXPECT_EQ(order(chooseStripCount(ranked, {s}, 0, false, &c)), (std::vector<int>{33, 34}));
    EXPECT_EQ(c.edgeStitches, 0);
    EXPECT_TRUE(c.offLattice.empty());
  }
  // Edge stitch (case 6's rows): 6 rows score 0.6997, 7 rows 0.6932, so the 7th point adds
  // 4.852 - 4.198 = 0.654, above the midpoint 0.60 between the stitches (0.70) and the gaps
  // (0.50). Both spans are on the lattice (step 10.23).
  {
    StripCount s;
    s.solutions = {sol(6, 7, 10.4, 0.6997, 0.50), sol(7, 7, 62.0 / 6, 0.6932, 0.50)};
    const std::vector<std::pair<int, double>> ranked{{6, 0.6997}, {7, 0.6932}};
    CountChoice c;
    EXPECT_EQ(order(chooseStripCount(ranked, {s}, 10.23, false, &c)), (std::vector<int>{7, 6}));
    EXPECT_EQ(c.edgeStitches, 1);
    EXPECT_TRUE(c.offLattice.empty());
    // With gaps as likely as the stitches (a flat map), no point is a stitch by that test.
    s.solutions[0].gapLevel = 0.69;
    EXPECT_EQ(order(chooseStripCount(ranked, {s}, 10.23, false, &c)), (std::vector<int>{6, 7}));
    // An added count off the lattice is not taken either.
    s.solutions[0].gapLevel = 0.50;
    s.solutions[1] = sol(7, 7, 52.0 / 6, 0.6932, 0.50);
    EXPECT_EQ(order(chooseStripCount(ranked, {s}, 10.23, false, &c)), (std::vector<int>{6, 7}));
  }
  // No count on the lattice: the lattice says nothing about the strips, the order stays.
  {
    StripCount s;
    s.solutions = {sol(10, 0, 20, 0.7, 0.3), sol(11, 0, 18, 0.6, 0.3)};
    CountChoice c;
    EXPECT_EQ(order(chooseStripCount({{10, 0.7}, {11, 0.6}}, {s}, 31, false, &c)), (std::vector<int>{10, 11}));
    EXPECT_TRUE(c.offLattice.empty());
  }
}

TEST(StitchGrid, CountsAreRankedByTheBestStripOrTheMeanOverTheStrips) {
  // Benchmark photo 5's two column strips (normalized objectives): the second strip prefers
  // 18 columns by 0.2 %, the first 19 by 1 %; the photo has 19.
  auto strip = [](std::vector<std::pair<int, double>> v) {
    StripCount s;
    for (auto [n, obj] : v) s.solutions.push_back(StripSolution{n, obj, {}});
    return s;
  };
  auto counts = [](const std::vector<std::pair<int, double>>& v) {
    std::vector<int> c;
    for (const auto& [n, score] : v) c.push_back(n);
    return c;
  };
  const std::vector<StripCount> strips{strip({{18, 0.5555}, {19, 0.5609}, {20, 0.5521}}),
                                       strip({{18, 0.5711}, {19, 0.5700}, {20, 0.5496}})};
  const StripCount* winner = nullptr;
  const auto best = rankStripCounts(strips, false, winner);
  EXPECT_EQ(counts(best), (std::vector<int>{18, 19, 20}));
  EXPECT_DOUBLE_EQ(best[1].second, 0.5700);  // a near tie (0.2 %): both grids are solved
  EXPECT_EQ(winner, &strips[1]);
  const auto mean = rankStripCounts(strips, true, winner);
  EXPECT_EQ(counts(mean), (std::vector<int>{19, 18, 20}));
  EXPECT_NEAR(mean[0].second, (0.5609 + 0.5700) / 2, 1e-12);
  EXPECT_EQ(winner, &strips[1]);  // the strip scoring 19 best
  // With the mean, a count that only some strips reached is left out.
  const std::vector<StripCount> partial{strip({{7, 0.4}, {8, 0.9}}), strip({{7, 0.5}})};
  EXPECT_EQ(counts(rankStripCounts(partial, true, winner)), (std::vector<int>{7}));
  EXPECT_EQ(counts(rankStripCounts(partial, false, winner)), (std::vector<int>{8, 7}));
  EXPECT_TRUE(rankStripCounts({}, false, winner).empty());
  EXPECT_EQ(winner, nullptr);
}

TEST(StitchGrid, StitchTypesAreReadOverAWindowNotOnePixel) {
  // Purl's map is higher around the centre, knit's only at the centre pixel.
  cv::Mat knit(60, 60, CV_32F, cv::Scalar(0.3f)), purl(60, 60, CV_32F, cv::Scalar(0.2f));
  purl(cv::Rect(22, 22, 17, 17)).setTo(cv::Scalar(0.6f));
  knit.at<float>(30, 30) = 0.9f;
  StitchGrid g;
  g.rows = 1, g.cols = 2;
  g.centers = {{30.f, 30.f}, {5.f, 5.f}};
  g.extent = StitchExtent{20, 20, 0.4, 0.4};
  readStitchTypes(g, {knit, purl}, 0.0);
  EXPECT_EQ(g.labels, (std::vector<int>{0, 0}));
  EXPECT_FLOAT_EQ(g.scores[0], 0.9f);
  readStitchTypes(g, {knit, purl}, 0.2);
  EXPECT_EQ(g.labels, (std::vector<int>{1, 0}));
  // 9 x 9 window: one pixel at 0.9, 80 at 0.3 for knit; all 81 at 0.6 for purl.
  EXPECT_NEAR(g.scores[0], 0.6f, 1e-6);
  EXPECT_NEAR(g.scores[1], 0.3f, 1e-6);  // clipped at the image corner: knit everywhere
}

TEST(StitchGrid, InfeasibleCountIsReportedNotGuessed) {
  std::vector<cv::Point2d> c;
  const cv::Mat m = plantedMap(2, 4, 20, 16, {14, 12}, c, 3);
  GridOptions o;
  IlpStats st;
  // 40 points cannot keep a 16 x 13 spacing in this 74 x 40 map.
  const auto pts = selectPoints(m, cv::Rect(0, 0, m.cols, m.rows), StitchExtent{20, 16, 0.2, 0.2}, {}, 40, o, &st);
  EXPECT_TRUE(pts.empty());
  EXPECT_FALSE(st.solved());
}

TEST(StitchGrid, CentresOffTheLatticeMoveOntoItAndAreRelabelled) {
  // A 6x8 grid under mild perspective (a quadratic map of the indices) with 0.5 px of jitter;
  // three centres sit 0.45 stitch off, as local maxima between stitches do. The label map
  // says purl in a disc of 4 px around every true centre, knit elsewhere.
  const int rows = 6, cols = 8;
  const double w = 20, h = 16;
  auto truePos = [&](int r, int c) {
    const double u = c - 3.5, v = r - 2.5;
    return cv::Point2d(100 + w * u + 0.4 * u * v, 80 - h * v + 0.3 * u * u);
  };
  std::mt19937 rng(5);
  std::normal_distribution<double> jitter(0, 0.5);
  StitchGrid g;
  g.rows = rows, g.cols = cols;
  g.extent = StitchExtent{w, h, 0.3, 0.3};
  cv::Mat label(160, 200, CV_8U, cv::Scalar(0)), score(160, 200, CV_32F, cv::Scalar(0.5));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const cv::Point2d p = truePos(r, c);
      cv::circle(label, cv::Point(int(std::lround(p.x)), int(std::lround(p.y))), 4, cv::Scalar(1), cv::FILLED);
      g.centers.emplace_back(float(p.x + jitter(rng)), float(p.y + jitter(rng)));
    }
  const std::vector<int> off = {3, 20, 45};
  for (int i : off) g.centers[i] += cv::Point2f(float(0.45 * w), float(0.45 * h));
  for (const auto& q : g.centers) {
    g.labels.push_back(label.at<uint8_t>(int(std::lround(q.y)), int(std::lround(q.x))));
    g.scores.push_back(0.5f);
  }
  for (int i : off) ASSERT_EQ(g.labels[i], 0) << "the displaced centre should read the wrong type";
  const std::vector<cv::Point2f> before = g.centers;
  EXPECT_EQ(regularizeGrid(g, label, score), 3);
  for (int i = 0; i < rows * cols; ++i) {
    const cv::Point2d p = truePos(i / cols, i % cols);
    const bool moved = std::find(off.begin(), off.end(), i) != off.end();
    if (moved) {
      EXPECT_LT(std::hypot((g.centers[i].x - p.x) / w, (g.centers[i].y - p.y) / h), 0.1) << i;
      EXPECT_EQ(g.labels[i], 1) << i;
    } else {
      EXPECT_EQ(g.centers[i], before[i]) << i;
    }
  }
}

TEST(StitchGrid, RowsAndColumnsTheGridStopsShortOfAreAddedAndNoneBeyondTheFabric) {
  // Stitches planted at 7 rows x 8 columns (20 x 16 px); the grid holds planted rows 1-5 and
  // columns 0-6. A row is missing below and above and a column on the right; beyond them the
  // map is the background, where nothing may be added although there is room.
  const int rows = 7, cols = 8;
  std::vector<cv::Point2d> planted;
  const cv::Mat map = plantedMap(rows, cols, 20, 16, cv::Point2d(34, 30), planted, 9);
  auto gridOf = [&](int r0, int r1, int c0, int c1) {
    StitchGrid g;
    g.rows = r1 - r0 + 1, g.cols = c1 - c0 + 1;
    g.extent = StitchExtent{20, 16, 0.3, 0.3};
    for (int r = r1; r >= r0; --r)  // row 0 of the grid is the bottom one: the largest y
      for (int c = c0; c <= c1; ++c) g.centers.emplace_back(cv::Point2f(planted[size_t(r * cols + c)]));
    return g;
  };
  const cv::Mat label(map.size(), CV_8U, cv::Scalar(0));
  const cv::Rect valid(10, 8, map.cols - 20, map.rows - 16);  // a 20 x 16 template fits
  StitchGrid g = gridOf(1, 5, 0, 6);
  int added[4];
  EXPECT_EQ(extendGridEdges(g, map, label, map, valid, 0.2, added), 2 * 7 + 7);
  EXPECT_EQ(added[0], 1);  // below
  EXPECT_EQ(added[1], 1);  // above
  EXPECT_EQ(added[2], 0);  // left: column 0 is the first
  EXPECT_EQ(added[3], 1);  // right
  ASSERT_EQ(g.rows, rows);
  ASSERT_EQ(g.cols, cols);
  ASSERT_EQ(g.centers.size(), size_t(rows * cols));
  ASSERT_EQ(g.labels.size(), g.centers.size());
  const StitchGrid whole = gridOf(0, rows - 1, 0, cols - 1);
  for (size_t i = 0; i < g.centers.size(); ++i)
    EXPECT_LT(cv::norm(g.centers[i] - whole.centers[i]), 2.0) << "centre " << i;
  // Where the template's window would not fit (the bottom row's), that side is not tried.
  StitchGrid h = gridOf(1, 5, 0, 6);
  // Planted row 5 lies at y = 110 and row 6 at 126: this area ends at 118.
  extendGridEdges(h, map, label, map, cv::Rect(10, 8, map.cols - 20, 110), 0.2, added);
  EXPECT_EQ(added[0], 0);
  EXPECT_EQ(added[1], 1);
  EXPECT_EQ(h.rows, 6);
}

namespace {

/// A constructed aligned photo of a random knit-purl chart, 12 x 12 cells of 20 x 20 px: a
/// knit cell shows a V (two bright legs), a purl cell a bright bar across (its bump), each
/// cell with its own brightness and noise; and maps that read each cell right, by a margin
/// that varies from cell to cell, except every purl whose four neighbours are knits, which
/// they read as knit by a small margin (the error of a purl template cut from a field of
/// purls). types[k] is cell k's true type, bottom row first.
struct ConstructedStitches {
  cv::Mat aligned;
  std::vector<cv::Mat> maps;
  StitchGrid grid;  ///< with the maps' reading
  std::vector<int> types;
  std::vector<cv::Rect> templates;
  int isolated = 0;  ///< purls among four knits
  int misread = 0;   ///< cells the maps read wrong
};

/// One px x px cell of a constructed photo: a knit V (two bright legs) or a purl bar across
/// (its bump), on `base` with noise.
void paintStitch(cv::Mat& img, int x0, int y0, int px, int look, double base, std::normal_distribution<double>& noise,
                 std::mt19937& rng) {
  for (int y = 0; y < px; ++y)
    for (int x = 0; x < px; ++x) {
      const double u = (x + 0.5) / px - 0.5, v = (y + 0.5) / px - 0.5;
      const bool bright = look == 0 ? std::abs(std::abs(u) - (0.25 - 0.5 * v)) < 0.08 : std::abs(v) < 0.12;
      const float g = float(base + (bright ? 0.35 : 0.0) + noise(rng));
      img.at<cv::Vec3f>(y0 + y, x0 + x) = cv::Vec3f(g, g, g);
    }
}

int wrongTypes(const StitchGrid& g, const std::vector<int>& types) {
  int wrong = 0;
  for (size_t k = 0; k < types.size(); ++k) wrong += g.labels[k] != types[k];
  return wrong;
}

ConstructedStitches constructedStitches(uint32_t seed, bool patchesShowTheType) {
  const int n = 12, px = 20;
  std::mt19937 rng(seed);
  std::bernoulli_distribution purl(0.4);
  std::normal_distribution<double> noise(0, 0.08), shade(0, 0.05), mapNoise(0, 0.04);
  ConstructedStitches c;
  std::vector<int> chart(size_t(n * n));  // chart[r * n + col], row 0 the top one of the image
  for (int& t : chart) t = purl(rng);
  c.aligned = cv::Mat(n * px, n * px, CV_32FC3);
  c.maps = {cv::Mat(n * px, n * px, CV_32F), cv::Mat(n * px, n * px, CV_32F)};
  c.grid.rows = c.grid.cols = n;
  c.grid.extent = StitchExtent{double(px), double(px), 0.3, 0.3};
  auto at = [&](int r, int col) { return r < 0 || col < 0 || r >= n || col >= n ? 0 : chart[size_t(r * n + col)]; };
  for (int r = 0; r < n; ++r)
    for (int col = 0; col < n; ++col) {
      const int t = at(r, col);
      const bool isolated = t == 1 && !at(r - 1, col) && !at(r + 1, col) && !at(r, col - 1) && !at(r, col + 1);
      const double base = 0.4 + shade(rng);
      // The appearance; where the patches are to carry nothing, both types draw the same.
      const int look = patchesShowTheType ? t : int(std::uniform_int_distribution<int>(0, 1)(rng));
      paintStitch(c.aligned, col * px, r * px, px, look, base, noise, rng);
      const double margin = isolated ? -0.02 - 0.25 * std::abs(mapNoise(rng)) : (t == 1 ? 0.1 : -0.1) + mapNoise(rng);  // purl - knit
      c.maps[0](cv::Rect(col * px, r * px, px, px)).setTo(cv::Scalar(0.5 - margin / 2));
      c.maps[1](cv::Rect(col * px, r * px, px, px)).setTo(cv::Scalar(0.5 + margin / 2));
      c.isolated += isolated;
    }
  for (int r = n - 1; r >= 0; --r)  // row 0 of the grid is the bottom one
    for (int col = 0; col < n; ++col) {
      c.grid.centers.emplace_back(col * px + px / 2.0f, r * px + px / 2.0f);
      c.types.push_back(at(r, col));
    }
  readStitchTypes(c.grid, c.maps, 0.2);
  c.misread = wrongTypes(c.grid, c.types);
  // The templates: the first knit and the first purl that are not isolated.
  for (int want = 0; want < 2; ++want)
    for (int r = 1; r < n - 1 && int(c.templates.size()) == want; ++r)
      for (int col = 1; col < n - 1 && int(c.templates.size()) == want; ++col)
        if (at(r, col) == want && at(r, col - 1) == want) c.templates.push_back(cv::Rect(col * px, r * px, px, px));
  return c;
}

}  // namespace

TEST(TypeReading, PurlsAmongKnitsThatTheMapsMisreadAreReadRightFromThePhotosOwnStitches) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    ConstructedStitches c = constructedStitches(seed, true);
    ASSERT_GT(c.isolated, 3) << "seed " << seed;
    ASSERT_GE(c.misread, c.isolated) << "seed " << seed;
    const TypeReading t = readTypesFromStitches(c.grid, c.aligned, c.maps, c.maps, c.templates, {0, 1}, 0.2);
    ASSERT_TRUE(t.applied) << t.reason;
    EXPECT_EQ(wrongTypes(c.grid, c.types), 0) << "seed " << seed;
    EXPECT_EQ(t.changed, c.misread) << "seed " << seed;
    ASSERT_EQ(t.margins.size(), c.types.size());
  }
}

TEST(TypeReading, WherePatchesCarryNothingTheMapsReadingStands) {
  // The patches draw either look at random, whatever the type: the discriminant can only
  // follow the maps' margin, and no cell may change.
  for (uint32_t seed : {4u, 5u}) {
    ConstructedStitches c = constructedStitches(seed, false);
    const std::vector<int> before = c.grid.labels;
    const TypeReading t = readTypesFromStitches(c.grid, c.aligned, c.maps, c.maps, c.templates, {0, 1}, 0.2);
    ASSERT_TRUE(t.applied) << t.reason;
    EXPECT_EQ(c.grid.labels, before) << "seed " << seed;
    EXPECT_EQ(t.changed, 0);
  }
}

TEST(TypeReading, CellsThatLookLikeNeitherTypeWeighLittleInTheRepeat) {
  // Four cells covered by grey discs (as the occlusion sweep's), their maps flat: the repeat
  // must not take their types, however far they lie from the discriminant's boundary.
  ConstructedStitches c = constructedStitches(7, true);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.02);
  const std::vector<size_t> covered = {13, 40, 77, 118};
  for (size_t k : covered) {
    const cv::Point2f p = c.grid.centers[k];
    for (int dy = -10; dy < 10; ++dy)
      for (int dx = -10; dx < 10; ++dx)
        if (dx * dx + dy * dy <= 100) {
          const float g = float(0.5 + noise(rng));
          c.aligned.at<cv::Vec3f>(int(p.y) + dy, int(p.x) + dx) = cv::Vec3f(g, g, g);
        }
    for (auto& m : c.maps) m(cv::Rect(int(p.x) - 10, int(p.y) - 10, 20, 20)).setTo(cv::Scalar(0.5));
  }
  readStitchTypes(c.grid, c.maps, 0.2);
  const TypeReading t = readTypesFromStitches(c.grid, c.aligned, c.maps, c.maps, c.templates, {0, 1}, 0.2);
  ASSERT_TRUE(t.applied) << t.reason;
  std::vector<float> sorted = t.margins;
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  const float median = sorted[sorted.size() / 2];
  for (size_t k : covered) EXPECT_LT(t.margins[k], 0.01f * median) << "cell " << k;
}

TEST(TypeReading, TooFewCellsOrALabellingAgainstTheTemplatesIsNotKept) {
  ConstructedStitches c = constructedStitches(6, true);
  // The templates swapped: every start that reads the photo right contradicts them.
  const std::vector<int> before = c.grid.labels;
  const TypeReading swapped = readTypesFromStitches(c.grid, c.aligned, c.maps, c.maps, c.templates, {1, 0}, 0.2);
  EXPECT_FALSE(swapped.applied);
  EXPECT_EQ(c.grid.labels, before);
  StitchGrid small = c.grid;
  small.rows = 1, small.cols = 12;
  small.centers.resize(12), small.labels.resize(12), small.scores.resize(12);
  const TypeReading few = readTypesFromStitches(small, c.aligned, c.maps, c.maps, c.templates, {0, 1}, 0.2);
  EXPECT_FALSE(few.applied);
  EXPECT_EQ(few.reason, "fewer than 16 cells");
}

TEST(AutoTemplates, TwoLooksLeaveLittleResidualAndNoLooksLeaveNearlyAll) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.08), none(0, 1);
  cv::Mat img(20, 40 * 20, CV_32FC3);
  std::vector<cv::Point2f> centres;
  for (int k = 0; k < 40; ++k) {
    paintStitch(img, k * 20, 0, 20, k % 3 == 0, 0.4, noise, rng);
    centres.emplace_back(k * 20 + 9.5f, 9.5f);
  }
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  // The noise's share of a patch's variance is about a fifth here (0.08^2 against the
  // legs' 0.35 contrast over a third of the cell): what two looks leave is that share.
  EXPECT_LT(twoLookResidual(stitchPatches(centres, {20, 20}, grey, 12)), 0.3);
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) grey.at<float>(y, x) = float(none(rng));
  EXPECT_GT(twoLookResidual(stitchPatches(centres, {20, 20}, grey, 12)), 0.85);
}

TEST(AutoTemplates, AGridHalfAStitchOffAcrossIsMovedOntoTheStitchesAndOneOnThemIsNot) {
  // Ribs k2 p2 and k3 p1 and a random chart, 14 x 12 cells of 20 x 20 px (knit Vs, purl bars):
  // on the stitches the cells show two looks; half a stitch off across they show the mixtures
  // of neighbouring columns, and the check must say to move there, and only there.
  const int px = 20, cols = 14, rows = 12;
  for (int chart = 0; chart < 3; ++chart) {
    std::mt19937 rng(10 + chart);
    std::normal_distribution<double> noise(0, 0.08), shade(0, 0.05);
    std::bernoulli_distribution coin(0.5);
    ScanResult r;
    r.aligned = cv::Mat(rows * px, cols * px, CV_32FC3);
    for (int row = 0; row < rows; ++row)
      for (int col = 0; col < cols; ++col) {
        const int type = chart == 0 ? (col % 4) / 2 : chart == 1 ? int(col % 4 == 3) : int(coin(rng));
        paintStitch(r.aligned, col * px, row * px, px, type, 0.4 + shade(rng), noise, rng);
      }
    r.grid.extent = StitchExtent{double(px), double(px), 0.3, 0.3};
    for (double off : {0.0, 0.5}) {
      r.grid.centers.clear();
      for (int row = 0; row < rows; ++row)
        for (int col = 0; col < cols; ++col) r.grid.centers.emplace_back(float((col + 0.5 + off) * px - 0.5), float((row + 0.5) * px - 0.5));
      const AutoTemplateOptions o;
      const TemplatePhase t = checkTemplatePhase(r, o);
      ASSERT_TRUE(t.checked) << t.reason;
      if (off == 0)
        EXPECT_LE(t.gain, o.phaseGain) << "chart " << chart << " on the stitches";
      else
        EXPECT_GT(t.gain, o.phaseGain) << "chart " << chart << " half a stitch off";
    }
  }
  ScanResult none;
  EXPECT_FALSE(checkTemplatePhase(none).checked);
}

TEST(AutoTemplates, TemplatesHalfAStitchOffAcrossARibAreMovedOntoStitchesOfTheirTypeAndTheRibIsRead) {
  // A photo of a rib k2 p2, 16 x 12 cells of 28 px (knit Vs, purl bars). The knit template is
  // put half a stitch right of a knit column's second stitch, over knit | purl; the purl
  // template half a stitch right of a purl, over purl | purl. Moved by the same half stitch
  // both ways, the knit template would land on a purl: it must go left, and the rib be read.
  const int px = 28, cols = 16, rows = 12;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.05), shade(0, 0.03);
  cv::Mat img(rows * px, cols * px, CV_32FC3);
  for (int row = 0; row < rows; ++row)
    for (int col = 0; col < cols; ++col) paintStitch(img, col * px, row * px, px, (col % 4) / 2, 0.4 + shade(rng), noise, rng);
  cv::Mat photo;
  img.convertTo(photo, CV_8UC3, 255);
  ProposedTemplates p;
  p.templates = {{"knit", cv::Rect(5 * px + px / 2, 6 * px, px, px)}, {"purl", cv::Rect(6 * px + px / 2, 5 * px, px, px)}};
  ScanOptions o;
  o.grid.timeLimitS = 10;
  const ScanResult r = scanWithProposedTemplates(photo, "rib.png", p, o);
  ASSERT_TRUE(r.ok()) << r.failure;
  ASSERT_TRUE(r.templatePhase && r.templatePhase->checked) << (r.templatePhase ? r.templatePhase->reason : "no check");
  EXPECT_TRUE(r.templatePhase->shifted) << r.templatePhase->outcome << " gain " << r.templatePhase->gain;
  // Each template now lies on a stitch of its type, within a tenth of a stitch.
  for (const auto& t : p.templates) {
    const double cx = t.rect.x + 0.5 * t.rect.width, col = cx / px - 0.5;
    EXPECT_NEAR(col, std::round(col), 0.1) << t.type;
    EXPECT_EQ((int(std::round(col)) % 4) / 2, t.type == "purl" ? 1 : 0) << t.type << " at column " << col;
  }
  // The grid's cells are read as the rib: each cell's type is its column's.
  ASSERT_GT(r.grid.cols, 8);
  int wrong = 0;
  const int knit = int(std::find(r.types.begin(), r.types.end(), "knit") - r.types.begin());
  for (size_t k = 0; k < r.grid.centers.size(); ++k) {
    const int col = int(std::lround(r.grid.centers[k].x / px - 0.5));  // the aligned image is the photo (no rotation)
    wrong += (r.grid.labels[k] != knit) != bool((col % 4) / 2);
  }
  EXPECT_EQ(wrong, 0);
}

TEST(Repeat, RecoversAPlantedRepeatWithFivePercentFlippedCells) {
  const std::vector<std::string> rep = {"KKPPKP", "KPPKKP", "PPKKPK", "KKKPPP"};
  const LabelGrid truth = tiledLabels(rep, 24, 24);
  LabelGrid noisy = truth;
  std::mt19937 rng(5);
  std::vector<int> idx(noisy.labels.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::shuffle(idx.begin(), idx.end(), rng);
  const int flips = int(0.05 * idx.size());
  for (int k = 0; k < flips; ++k) noisy.labels[idx[k]] ^= 1;
  const RepeatResult r = detectRepeat(noisy, 2);
  EXPECT_EQ(r.rows, 4);
  EXPECT_EQ(r.cols, 6);
  EXPECT_EQ(r.distance, flips);
  EXPECT_EQ(r.corrected.labels, truth.labels);
  EXPECT_EQ(int(r.correctedCells.size()), flips);
}

TEST(Repeat, GuessedCellsWeighLittleSoTheRepeatDoesNotAbsorbThem) {
  // A welt of six knit and two purl rows, 21 rows x 7 columns, as read where the purl
  // template came from one edge of the purl band: in every band's other purl row the cells
  // alternate P K P K ... (four of the seven right), each a near-tie (margin 0.005 against
  // the others' 0.1). Counted
  // alike, the guesses' alternation is absorbed by a 2-column repeat of 20 rows; weighted by
  // their margins they count for next to nothing, the 8 x 1 welt is the repeat and every
  // guess is corrected. One confident misreading is corrected as well.
  const std::vector<std::string> rep = {"K", "K", "K", "K", "K", "K", "P", "P"};
  const LabelGrid truth = tiledLabels(rep, 21, 7);
  LabelGrid read = truth;
  read.margins.assign(read.labels.size(), 0.1f);
  for (int i = 7; i < 21; i += 8)
    for (int j = 0; j < 7; ++j) {
      read.labels[size_t(i) * 7 + j] = j % 2 == 0 ? 1 : 0;
      read.margins[size_t(i) * 7 + j] = 0.005f;
    }
  read.labels[size_t(2) * 7 + 3] ^= 1;  // a knit cell read purl, clearly
  LabelGrid unweighted = read;
  unweighted.margins.clear();
  const RepeatResult u = detectRepeat(unweighted, 2);
  EXPECT_FALSE(u.rows == 8 && u.cols == 1) << u.rows << "x" << u.cols;
  const RepeatResult r = detectRepeat(read, 2);
  EXPECT_EQ(r.rows, 8);
  EXPECT_EQ(r.cols, 1);
  EXPECT_EQ(r.corrected.labels, truth.labels);
  EXPECT_EQ(r.distance, 2 * 3 + 1);  // the guesses that were wrong, and the misreading
}

TEST(Repeat, StartPrefersSymmetryThenFewestTypeChanges) {
  // Row "KKP": the cyclic start "KPK" is symmetric along x.
  RepeatResult r;
  r.rows = 1, r.cols = 3;
  r.repeat = {0, 0, 1};
  chooseRepeatStart(r);
  EXPECT_TRUE(r.symmetric);
  EXPECT_EQ(r.startCol, 1);  // K P K starts at the second K
  EXPECT_EQ(r.startedRepeat, (std::vector<int>{0, 1, 0}));
  // Blocks "KPPK" / "PKKP": a symmetric start wins over the start "KKPP" that has fewer changes.
  RepeatResult b;
  b.rows = 4, b.cols = 4;
  b.repeat = {0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 0, 1, 1, 0, 0, 1};
  chooseRepeatStart(b);
  EXPECT_TRUE(b.symmetric);
  EXPECT_EQ(b.startRow, 0);
  EXPECT_EQ(b.startCol, 0);
  EXPECT_EQ(b.typeChanges, 12);
  // No symmetric start in "KKP" / "KPP": the fewest type changes (3) at the original start.
  RepeatResult n;
  n.rows = 2, n.cols = 3;
  n.repeat = {0, 0, 1, 0, 1, 1};
  chooseRepeatStart(n);
  EXPECT_FALSE(n.symmetric);
  EXPECT_EQ(n.typeChanges, 3);
  EXPECT_EQ(n.startCol, 0);
}

TEST(Scan, PhotoRenderedFromAKnownChartGivesTheChartBack) {
  const cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  ScanOptions o;
  const ScanResult r = scanPhoto(img, kPhoto, kTemplates, o);
  ASSERT_TRUE(r.ok()) << r.failure;
  EXPECT_LT(std::abs(r.alignment.angleDeg), 0.5);
  // Stitch centres lie where the templates fit: patch columns and rows 1..11 of the 14 x 14
  // patch, and 12, whose centres lie on that area's far border (the photo shows columns and
  // rows 1..12 whole), may be in the grid or not.
  const Pattern patch = patternFromChart(kChart).tiled(14, 14);
  ASSERT_GE(r.grid.rows, 11);
  ASSERT_LE(r.grid.rows, 12);
  ASSERT_GE(r.grid.cols, 11);
  ASSERT_LE(r.grid.cols, 12);
  int errorsBefore = 0;
  for (int i = 0; i < r.grid.rows; ++i)
    for (int j = 0; j < r.grid.cols; ++j) {
      const int want = patch.at(i + 1, j + 1) == Stitch::Purl;
      EXPECT_EQ(r.repeat.corrected.at(i, j), want) << "row " << i << " col " << j;
      errorsBefore += r.grid.labels[size_t(i * r.grid.cols + j)] != want;
    }
  EXPECT_LE(errorsBefore, 0.05 * r.grid.rows * r.grid.cols);  // e_G <= 0.05 before correction
  // The repeat is the chart, up to where it starts.
  const Pattern got = scannedPattern(r);
  EXPECT_EQ(got.repeatHeight(), 4);
  EXPECT_EQ(got.repeatWidth(), 6);
  Pattern chart = patternFromChart(kChart);
  bool found = false;
  for (int dr = 0; dr < 4 && !found; ++dr)
    for (int dc = 0; dc < 6 && !found; ++dc) {
      bool same = true;
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 6; ++j) same = same && got.at(i, j) == chart.at((i + dr) % 4, (j + dc) % 6);
      found = same;
    }
  EXPECT_TRUE(found);
}

TEST(Scan, OccludedStitchesKeepTheGridAndGetTheirTypesBackFromTheRepeat) {
  // Grey discs 1.1 stitch heights across over 8 of the grid's stitches, as knitbench's occlusion
  // sweep draws them: the same grid is still found, and error correction gives the covered
  // stitches their types. (The elastic solve is tested on its own above: on this photo the
  // hard rows still hold at 8 discs, and with more the column count is lost.)
  const cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  const ScanResult clean = scanPhoto(img, kPhoto, kTemplates, ScanOptions{});
  ASSERT_TRUE(clean.ok()) << clean.failure;
  ASSERT_EQ(clean.aligned.size(), img.size());  // upright: aligned pixels are photo pixels
  const int rows = clean.grid.rows, cols = clean.grid.cols;
  ASSERT_GE(rows, 11);
  ASSERT_GE(cols, 11);
  cv::Mat occluded = img.clone();
  int covered = 0;
  // Scattered (row, column) picks: discs on a line would show the alignment a false direction.
  const std::vector<std::pair<int, int>> picks{{1, 8}, {2, 2}, {3, 5}, {6, 1}, {7, 9}, {9, 4}, {10, 7}, {5, 10}, {8, 6}, {0, 4}};
  for (const auto& [row, col] : picks) {
    if (covered == 8) break;
    const cv::Point2f c = clean.grid.centers[size_t(row * cols + col)];
    bool nearTemplate = false;
    for (const auto& t : kTemplates)
      nearTemplate = nearTemplate || (cv::Rect(t.rect.x - 40, t.rect.y - 32, t.rect.width + 80, t.rect.height + 64).contains(c));
    if (nearTemplate) continue;
    cv::circle(occluded, cv::Point(int(std::lround(c.x)), int(std::lround(c.y))), int(std::lround(0.55 * 32)), cv::Scalar(150, 150, 150), cv::FILLED);
    ++covered;
  }
  ASSERT_EQ(covered, 8);
  // Aligned as every scan is: the discs vote for no lattice (the projection profiles alone
  // were pulled 14 degrees off by their edges).
  const ScanResult r = scanPhoto(occluded, kPhoto, kTemplates, ScanOptions{});
  ASSERT_TRUE(r.ok()) << r.failure;
  EXPECT_EQ(r.alignment.method, AlignmentMethod::Lattice);
  EXPECT_LT(std::abs(r.alignment.angleDeg), 0.5);
  // Patch rows and columns 1..11, and 12 or not (its centres lie on the far border of where
  // the templates fit; see the test above).
  ASSERT_GE(r.grid.rows, 11);
  ASSERT_LE(r.grid.rows, 12);
  ASSERT_GE(r.grid.cols, 11);
  ASSERT_LE(r.grid.cols, 12);
  const Pattern patch = patternFromChart(kChart).tiled(14, 14);
  int wrongBefore = 0;
  for (int i = 0; i < r.grid.rows; ++i)
    for (int j = 0; j < r.grid.cols; ++j) {
      const int want = patch.at(i + 1, j + 1) == Stitch::Purl;
      wrongBefore += r.grid.labels[size_t(i * r.grid.cols + j)] != want;
      EXPECT_EQ(r.repeat.corrected.at(i, j), want) << "row " << i << " col " << j;
    }
  EXPECT_GT(wrongBefore, 0);  // the discs were read wrong, and the repeat put them right
}

TEST(Scan, ATypeMayHaveSeveralTemplatesAndItsMapIsTheirMaximum) {
  const cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  std::vector<TemplateSpec> specs = kTemplates;
  specs.push_back({"purl", cv::Rect(120, 97, 40, 32)});  // another purl stitch, a repeat (4 rows) up
  const ScanResult one = scanPhoto(img, kPhoto, kTemplates, ScanOptions{});
  const ScanResult two = scanPhoto(img, kPhoto, specs, ScanOptions{});
  ASSERT_TRUE(two.ok()) << two.failure;
  EXPECT_EQ(two.types, (std::vector<std::string>{"knit", "purl"}));
  EXPECT_EQ(two.templateTypes, (std::vector<int>{0, 1, 1}));
  ASSERT_EQ(two.maps.size(), 2u);
  // The purl map is at least the single template's everywhere, and the knit map unchanged.
  cv::Mat below;
  cv::compare(two.maps[1], one.maps[1], below, cv::CMP_LT);
  EXPECT_EQ(cv::countNonZero(below), 0);
  EXPECT_EQ(cv::norm(two.maps[0], one.maps[0], cv::NORM_INF), 0.0);
  // The grid is placed on the first template of each type, so it is the same grid.
  ASSERT_EQ(two.grid.centers.size(), one.grid.centers.size());
  for (size_t k = 0; k < one.grid.centers.size(); ++k) EXPECT_EQ(two.grid.centers[k], one.grid.centers[k]);
  // And the chart is still read right.
  const Pattern patch = patternFromChart(kChart).tiled(14, 14);
  for (int i = 0; i < 11; ++i)
    for (int j = 0; j < 11; ++j) EXPECT_EQ(two.repeat.corrected.at(i, j), patch.at(i + 1, j + 1) == Stitch::Purl);
}

TEST(Scan, EveryStageStopsWhenAskedTo) {
  cv::Mat img = cv::imread(kPhoto);
  ASSERT_FALSE(img.empty());
  cv::Mat f;
  img.convertTo(f, CV_32FC3, 1.0 / 255);
  // Template matching asks between windows (and between blocks of BBS's distances).
  for (MatchMethod m : {MatchMethod::BBSg, MatchMethod::BBS, MatchMethod::SAD}) {
    MatchOptions o;
    o.method = m;
    // BBS: yes between the first blocks of distances, no at the first window; SAD: no at once.
    const int answers = m == MatchMethod::SAD ? 1 : 2;
    int asked = 0;
    o.progress = [&](double) { return ++asked < answers; };
    EXPECT_THROW(likelihoodMap(f, kTemplates[0].rect, o), Cancelled) << matchMethodName(m);
    EXPECT_EQ(asked, answers) << matchMethodName(m);
  }
  EXPECT_THROW(estimateAlignment(f, 30, {}, [] { return false; }), Cancelled);
  // The ILPs: before each, and from GLPK's branch-and-bound callback while it runs.
  // A map of noise, every pixel a variable: branch and bound has work to do.
  cv::Mat noise(50, 60, CV_32F);
  cv::randu(noise, 0, 1);
  GridOptions g;
  g.reduceCandidates = false;
  int asked = 0;
  g.keepGoing = [&] { return ++asked < 2; };
  IlpStats st;
  EXPECT_THROW(selectPoints(noise, cv::Rect(0, 0, noise.cols, noise.rows), StitchExtent{10, 8, 0.2, 0.2}, {}, 30, g, &st), Cancelled);
  EXPECT_EQ(asked, 2);  // the first before the ILP, the second inside GLPK
  std::vector<cv::Point2d> c;
  const cv::Mat m = plantedMap(6, 8, 20, 16, {14, 12}, c, 2);
  g.keepGoing = [] { return false; };
  EXPECT_THROW(countAlongStrip(m, cv::Rect(0, 0, m.cols, m.rows), 0, 20, 36, 20, 6, 24, g), Cancelled);
  // The whole scan, stopped in each of its stages in turn.
  for (const char* stage : {"align", "match", "grid size", "grid"}) {
    ScanOptions o;
    o.progress = [&](const std::string& s, double) { return s != stage; };
    EXPECT_THROW(scanPhoto(img, "photo.png", kTemplates, o), Cancelled) << stage;
  }
}

TEST(Scan, APhotoWithoutStitchStructureOrWithIdenticalTemplatesFailsWithTheReason) {
  // A flat grey photo was read as an 8 x 8 stockinette.
  const cv::Mat flat(160, 160, CV_8UC3, cv::Scalar(128, 128, 128));
  const std::vector<TemplateSpec> two = {{"knit", cv::Rect(10, 10, 40, 40)}, {"purl", cv::Rect(60, 10, 40, 40)}};
  ScanResult r = scanPhoto(flat, "flat.png", two, ScanOptions{});
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.failure.find("the photo is flat"), std::string::npos) << r.failure;
  // The same rectangle for both types gave an all-knit chart.
  const cv::Mat photo = cv::imread(kPhoto);
  r = scanPhoto(photo, "photo.png", {{"knit", kTemplates[0].rect}, {"purl", kTemplates[0].rect}}, ScanOptions{});
  EXPECT_NE(r.failure.find("the templates of knit and purl show the same pixels"), std::string::npos) << r.failure;
  // Two rectangles one period apart on a periodic texture show the same pixels too.
  cv::Mat periodic(200, 200, CV_8UC3);
  for (int y = 0; y < periodic.rows; ++y)
    for (int x = 0; x < periodic.cols; ++x) {
      const uint8_t v = uint8_t(128 + 100 * std::sin(2 * M_PI * (x % 40) / 40) * std::cos(2 * M_PI * (y % 40) / 40));
      periodic.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
    }
  ScanOptions noAlign;
  noAlign.align = false;
  r = scanPhoto(periodic, "periodic.png", {{"knit", cv::Rect(20, 20, 40, 40)}, {"purl", cv::Rect(60, 20, 40, 40)}}, noAlign);
  EXPECT_NE(r.failure.find("show the same pixels"), std::string::npos) << r.failure;
  EXPECT_TRUE(r.maps.empty());  // refused before any matching
}

TEST(Periodicity, WhiteNoiseStaysBelowTheBarAPeriodicProfileFarAbove) {
  // The null distribution of periodicityEvidence, drawn: profiles of white noise (one row
  // each) at the sizes and lag ranges of photos and templates. The scan's bar of 8 must lie
  // above all of it, and a faint period in the same noise must clear it.
  std::mt19937 gen(7);
  std::normal_distribution<float> normal;
  struct Case { int n; double period; };
  for (const Case c : {Case{150, 32}, Case{300, 40}, Case{800, 80}}) {
    std::vector<double> null;
    for (int draw = 0; draw < 4000; ++draw) {
      GrayImage g{c.n, 1, std::vector<float>(size_t(c.n))};
      for (auto& v : g.pixels) v = normal(gen);
      null.push_back(periodicityEvidence(g, 0, 0.5 * c.period, 1.5 * c.period));
    }
    std::sort(null.begin(), null.end());
    EXPECT_LT(null.back(), 8.0) << "n " << c.n;
    EXPECT_GT(null[null.size() / 2], 2.5) << "the statistic is measured in units of 1/sqrt(n)";
    // A sinusoid of the template's period with as much power as the noise (amplitude 1.5,
    // power 1.125): its expected evidence is about 2 * 0.53 * sqrt(n), 13 or more here.
    GrayImage g{c.n, 1, std::vector<float>(size_t(c.n))};
    for (int x = 0; x < c.n; ++x) g.pixels[size_t(x)] = normal(gen) + 1.5f * float(std::sin(2 * M_PI * x / c.period));
    EXPECT_GT(periodicityEvidence(g, 0, 0.5 * c.period, 1.5 * c.period), 8.0) << "n " << c.n;
  }
}

TEST(PhotoIo, DecodesEveryLayoutAsBgrAndRefusesBadPhotosWithOneReason) {
  const std::string dir = ::testing::TempDir();
  // Grey, grey + alpha, RGB and RGBA PNGs, and a 16-bit one: all 8-bit BGR with the same grey.
  cv::Mat bgr(3, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  const std::string rgbFile = dir + "/rgb.png", greyFile = dir + "/grey.png", deepFile = dir + "/deep.png";
  cv::imwrite(rgbFile, bgr);
  cv::imwrite(greyFile, cv::Mat(3, 4, CV_8UC1, cv::Scalar(77)));
  cv::imwrite(deepFile, cv::Mat(3, 4, CV_16UC3, cv::Scalar(10 * 257, 20 * 257, 30 * 257)));
  for (const std::string& f : {rgbFile, deepFile}) {
    const cv::Mat m = readPhoto(f);
    ASSERT_EQ(m.type(), CV_8UC3) << f;
    EXPECT_EQ(m.at<cv::Vec3b>(2, 3), cv::Vec3b(10, 20, 30)) << f;
  }
  EXPECT_EQ(readPhoto(greyFile).at<cv::Vec3b>(1, 1), cv::Vec3b(77, 77, 77));
  // A truncated file, a file that is no image, a folder, and a photo over the budget.
  std::vector<unsigned char> bytes;
  cv::imencode(".png", cv::Mat(200, 200, CV_8UC3, cv::Scalar(1, 2, 3)), bytes);
  auto expectRefused = [](const std::function<void()>& f, const std::string& fragment) {
    try {
      f();
      ADD_FAILURE() << "accepted; expected: " << fragment;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expectRefused([&] { decodePhoto("cut.png", bytes.data(), bytes.size() / 2); }, "cut.png: a readable image; it is damaged");
  const std::string text = "not an image";
  expectRefused([&] { decodePhoto("text.png", text.data(), text.size()); },
                "text.png: a PNG, JPEG, TIFF, BMP, WebP, PNM, OpenEXR or Radiance HDR photo; its first bytes are none of these");
  expectRefused([&] { readPhoto(dir); }, "a regular file");
  setMemoryBudget(uint64_t(1) << 20);
  cv::Mat big(1000, 1000, CV_8UC3, cv::Scalar(5));
  std::vector<unsigned char> bigBytes;
  cv::imencode(".png", big, bigBytes);
  expectRefused([&] { decodePhoto("big.png", bigBytes.data(), bigBytes.size(), 100, "scanning"); },
                "big.png: scanning a 1000 x 1000 photo needs about 107 MiB, over the memory budget of 1.0 MiB");
  setMemoryBudget(kDefaultMemoryBudget);
}

TEST(TemplatesIo, ReadsOptionsByHandAndRefusesEveryMalformedOne) {
  const TemplateSpec t = parseTemplateOption("knit:-5,7,40,32");
  EXPECT_EQ(t.type, "knit");
  EXPECT_EQ(t.rect, cv::Rect(-5, 7, 40, 32));
  // A value of a million digits (std::regex overflowed the stack on it), and every malformed form.
  for (const std::string bad : {"knit:" + std::string(1000000, '1') + ",1,1,1", std::string("knit"), std::string(":1,2,3,4"),
                                std::string("knit:1,2,3"), std::string("knit:1,2,-3,4"), std::string("knit:1,2,3,4,5"),
                                std::string("kn1t:1,2,3,4"), std::string("knit:1,,3,4"), std::string("knit:-,2,3,4")})
    EXPECT_THROW(parseTemplateOption(bad), InputError) << bad.substr(0, 40);
}
