#include "evaluation/scan_metrics.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "analysis/scan.h"

namespace knit {

double pixelError(const cv::Mat& labels, const cv::Mat& mask, const cv::Rect& valid, long* counted) {
  CV_Assert(labels.type() == CV_8U && mask.type() == CV_8U && labels.size() == mask.size());
  const cv::Rect r = valid & cv::Rect(0, 0, mask.cols, mask.rows);
  long n = 0, wrong = 0;
  for (int y = r.y; y < r.y + r.height; ++y) {
    const uint8_t* l = labels.ptr<uint8_t>(y);
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = r.x; x < r.x + r.width; ++x) {
      if (m[x] > 1) continue;
      ++n;
      wrong += l[x] != m[x];
    }
  }
  if (counted) *counted = n;
  return n ? double(wrong) / double(n) : std::numeric_limits<double>::quiet_NaN();
}

GridMetrics compareGrid(const RecoveredGrid& g, const std::vector<TruthStitch>& truth, cv::Size2d px,
                        const cv::Rect2d& domain, double margin) {
  GridMetrics m;
  m.found = g.rows > 0 && g.cols > 0 && !g.centres.empty();
  // Which true stitches must be in the grid, and which may be.
  auto inside = [&](const cv::Point2d& p, double grow) {
    const double gx = grow * px.width, gy = grow * px.height;
    return p.x >= domain.x - gx && p.x <= domain.x + domain.width + gx && p.y >= domain.y - gy &&
           p.y <= domain.y + domain.height + gy;
  };
  std::set<int> reqRows, reqCols, allowRows, allowCols;
  std::vector<char> required(truth.size()), allowed(truth.size());
  for (size_t j = 0; j < truth.size(); ++j) {
    required[j] = inside(truth[j].centre, -margin);
    allowed[j] = inside(truth[j].centre, margin);
    if (required[j]) reqRows.insert(truth[j].row), reqCols.insert(truth[j].col);
    if (allowed[j]) allowRows.insert(truth[j].row), allowCols.insert(truth[j].col);
  }
  m.rowsTruthMin = int(reqRows.size()), m.rowsTruthMax = int(allowRows.size());
  m.colsTruthMin = int(reqCols.size()), m.colsTruthMax = int(allowCols.size());
  if (!m.found) return m;
  m.rowsMiscounted = g.rows < m.rowsTruthMin || g.rows > m.rowsTruthMax;
  m.colsMiscounted = g.cols < m.colsTruthMin || g.cols > m.colsTruthMax;

  // Nearest true centre of every point (in stitch units): its match where it lies within half a
  // stitch, and along each axis whether it lies more than a quarter of a stitch away.
  const int n = g.rows * g.cols;
  std::vector<int> match(n, -1);
  std::map<std::pair<int, int>, int> offsets;
  int across = 0, up = 0;
  for (int k = 0; k < n; ++k) {
    double best = std::numeric_limits<double>::infinity(), bx = 0, by = 0;
    int nearest = -1;
    for (size_t j = 0; j < truth.size(); ++j) {
      const double dx = (g.centres[k].x - truth[j].centre.x) / px.width, dy = (g.centres[k].y - truth[j].centre.y) / px.height;
      const double d2 = dx * dx + dy * dy;
      if (d2 < best) best = d2, nearest = int(j), bx = dx, by = dy;
    }
    if (nearest < 0) continue;
    across += std::abs(bx) > 0.25, up += std::abs(by) > 0.25;
    if (best < 0.25) {  // (half a stitch)^2
      match[k] = nearest;
      ++offsets[{truth[nearest].row - k / g.cols, truth[nearest].col - k % g.cols}];
    }
  }
  if (!truth.empty()) m.offAcross = double(across) / n, m.offUp = double(up) / n;
  std::pair<int, int> offset{0, 0};
  int votes = -1;
  for (const auto& [o, v] : offsets)
    if (v > votes) votes = v, offset = o;

  // The recovered chart against the true one under that translation of the indices: a cell
  // is wrong where its type differs from the true stitch at its index (or no stitch is there).
  std::map<std::pair<int, int>, Stitch> typeAt;
  for (const auto& t : truth) typeAt[{t.row, t.col}] = t.type;
  std::set<int> used;
  m.cells = n;
  m.wrong = 0;
  m.wrongCorrected = g.corrected.empty() ? -1 : 0;
  for (int k = 0; k < n; ++k) {
    const int j = match[k];
    const bool consistent = j >= 0 && truth[j].row - k / g.cols == offset.first && truth[j].col - k % g.cols == offset.second &&
                            allowed[j] && used.insert(j).second;
    m.unmatched += !consistent;
    const auto it = votes > 0 ? typeAt.find({k / g.cols + offset.first, k % g.cols + offset.second}) : typeAt.end();
    if (it == typeAt.end() || g.types[k] != it->second) ++m.wrong;
    if (!g.corrected.empty() && (it == typeAt.end() || g.corrected[k] != it->second)) ++m.wrongCorrected;
  }
  for (size_t j = 0; j < truth.size(); ++j)
    if (required[j] && !used.count(int(j))) ++m.missing;
  // As Table 2 of the paper: the grid is right when its rows and columns are counted right.
  m.sizeOk = !m.rowsMiscounted && !m.colsMiscounted;
  m.eG = double(m.wrong) / n;
  m.eP = m.wrongCorrected >= 0 ? double(m.wrongCorrected) / n : 1.0;
  return m;
}

ScanMetrics evaluateScan(const ScanResult& res, const CaseTruth& truth, double scale) {
  ScanMetrics out;
  out.failure = res.failure;
  out.angleErrorDeg = std::abs(std::remainder(res.alignment.angleDeg - truth.gridAngleDeg, 90.0));
  // Photo -> scaled photo (cv::resize's pixel-centre convention) -> aligned image.
  cv::Mat S = (cv::Mat_<double>(3, 3) << scale, 0, 0.5 * (scale - 1), 0, scale, 0.5 * (scale - 1), 0, 0, 1);
  cv::Mat R = cv::Mat::eye(3, 3, CV_64F);
  if (!res.alignment.rotation.empty()) res.alignment.rotation.copyTo(R.rowRange(0, 2));
  const cv::Mat RS = R * S;
  const cv::Mat A = RS.rowRange(0, 2).clone();
  auto map = [&](const cv::Point2d& p) {
    return cv::Point2d(A.at<double>(0, 0) * p.x + A.at<double>(0, 1) * p.y + A.at<double>(0, 2),
                       A.at<double>(1, 0) * p.x + A.at<double>(1, 1) * p.y + A.at<double>(1, 2));
  };
  std::vector<TruthStitch> stitches = truth.stitches;
  for (auto& s : stitches) s.centre = map(s.centre);
  const double linear = std::sqrt(std::abs(cv::determinant(A.colRange(0, 2))));
  const cv::Size2d px(truth.stitchPx.width * linear, truth.stitchPx.height * linear);

  // Where a stitch centre can be: every template window inside the aligned image.
  int tw = 0, th = 0;
  for (const auto& t : res.templates) tw = std::max(tw, t.width), th = std::max(th, t.height);
  const cv::Size sz = res.aligned.empty() ? truth.size : res.aligned.size();
  const cv::Rect2d domain(tw / 2, th / 2, std::max(0, sz.width - tw), std::max(0, sz.height - th));

  if (!res.merged.label.empty()) {
    cv::Mat mask;
    cv::warpAffine(truth.mask, mask, A, res.merged.label.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(kMaskIgnore));
    // Template type names -> stitch-type indices of the mask.
    cv::Mat labels(res.merged.label.size(), CV_8U, cv::Scalar(kMaskIgnore));
    for (size_t t = 0; t < res.types.size(); ++t)
      labels.setTo(cv::Scalar(res.types[t] == "purl" ? 1 : res.types[t] == "knit" ? 0 : 2), res.merged.label == int(t));
    out.ePx = pixelError(labels, mask, cv::Rect(cv::Point(int(domain.x), int(domain.y)), cv::Size(int(domain.width), int(domain.height))));
  } else {
    out.ePx = std::numeric_limits<double>::quiet_NaN();
  }

  RecoveredGrid g;
  if (res.grid.rows > 0 && int(res.grid.centers.size()) == res.grid.rows * res.grid.cols) {
    g.rows = res.grid.rows;
    g.cols = res.grid.cols;
    auto typeOf = [&](int label) { return res.types[label] == "purl" ? Stitch::Purl : Stitch::Knit; };
    for (size_t k = 0; k < res.grid.centers.size(); ++k) {
      g.centres.emplace_back(res.grid.centers[k].x, res.grid.centers[k].y);
      g.types.push_back(typeOf(res.grid.labels[k]));
    }
    if (res.repeat.rows > 0 && int(res.repeat.corrected.labels.size()) == g.rows * g.cols)
      for (int l : res.repeat.corrected.labels) g.corrected.push_back(typeOf(l));
  }
  out.grid = compareGrid(g, stitches, px, domain);
  out.gridRows = res.grid.rows;
  out.gridCols = res.grid.cols;
  out.repeatRows = res.repeat.rows;
  out.repeatCols = res.repeat.cols;
  out.repeatOk = res.repeat.rows == truth.repeatRows && res.repeat.cols == truth.repeatCols;
  return out;
}

}  // namespace knit
