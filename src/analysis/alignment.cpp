#include "analysis/alignment.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace knit {

namespace {
constexpr int kBins = 360;  // 0.5 degree bins over [0, 180)
}

Alignment estimateAlignment(const cv::Mat& image, double maxAngleDeg) {
  cv::Mat gray, gx, gy;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image;
  gray.convertTo(gray, CV_32F);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 1.0);
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  // Histogram of oriented gradients over the centred disc (one cell: the whole fabric).
  std::vector<double> h(kBins, 0.0);
  const double cx = 0.5 * (image.cols - 1), cy = 0.5 * (image.rows - 1);
  const double r2 = std::pow(0.5 * std::min(image.cols, image.rows) - 2, 2);
  for (int y = 1; y < image.rows - 1; ++y)
    for (int x = 1; x < image.cols - 1; ++x) {
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > r2) continue;
      const double dx = gx.at<float>(y, x), dy = gy.at<float>(y, x);
      const double mag = std::hypot(dx, dy);
      if (mag <= 0) continue;
      double a = std::atan2(dy, dx) * 180.0 / M_PI;  // (-180, 180]
      a = std::fmod(a + 360.0, 180.0) * (kBins / 180.0);
      const int b0 = int(a) % kBins, b1 = (b0 + 1) % kBins;
      const double t = a - std::floor(a);
      h[b0] += (1 - t) * mag;
      h[b1] += t * mag;
    }
  // Coarse: the dominant direction of the histogram folded to 90 degrees (a grid has two
  // perpendicular directions), smoothed over +-10 degrees. Gradient angles use image axes (y
  // down), so a grid turned counter-clockwise turns its histogram the other way.
  const int quarter = kBins / 2, maxShift = int(std::round(maxAngleDeg * kBins / 180.0));
  std::vector<double> folded(quarter);
  for (int b = 0; b < quarter; ++b) folded[b] = h[b] + h[b + quarter];
  const int win = kBins / 36;
  double best = -1;
  int coarse = 0;
  for (int s = -maxShift; s <= maxShift; ++s) {
    double v = 0;
    for (int k = -win; k <= win; ++k) v += folded[((s + k) % quarter + quarter) % quarter];
    if (v > best) best = v, coarse = s;
  }
  // Fine: the rotation whose column-mean (or row-mean) profile of the central square has the
  // most variance relative to its median over all rotations: wales (or courses) line up with
  // the axes. 1 degree steps over the whole range, then 0.1 degree steps around the best.
  const int side = int(std::min(image.cols, image.rows) / std::sqrt(2.0));
  auto profiles = [&](double deg) {
    cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(float(cx), float(cy)), deg, 1.0);
    R.at<double>(0, 2) -= cx - 0.5 * side;
    R.at<double>(1, 2) -= cy - 0.5 * side;
    cv::Mat rot, colMean, rowMean;
    cv::warpAffine(gray, rot, R, cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::reduce(rot, colMean, 0, cv::REDUCE_AVG);
    cv::reduce(rot, rowMean, 1, cv::REDUCE_AVG);
    cv::Scalar m1, s1, m2, s2;
    cv::meanStdDev(colMean, m1, s1);
    cv::meanStdDev(rowMean, m2, s2);
    return std::make_pair(s1[0] * s1[0], s2[0] * s2[0]);
  };
  // A grid turned counter-clockwise by t is made upright by rotating the image by -t.
  std::vector<double> angles, colVar, rowVar;
  for (double t = -std::floor(maxAngleDeg); t <= maxAngleDeg + 1e-9; t += 1.0) {
    const auto [c, r] = profiles(-t);
    angles.push_back(t), colVar.push_back(c), rowVar.push_back(r);
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double colMed = std::max(1e-12, median(colVar)), rowMed = std::max(1e-12, median(rowVar));
  double bestDeg = 0, bestS = -1;
  bool useCols = true;
  for (size_t i = 0; i < angles.size(); ++i) {
    if (colVar[i] / colMed > bestS) bestS = colVar[i] / colMed, bestDeg = angles[i], useCols = true;
    if (rowVar[i] / rowMed > bestS) bestS = rowVar[i] / rowMed, bestDeg = angles[i], useCols = false;
  }
  if (bestS < 1.5) {
    // No profile stands out (fabric without clear wales or courses): the histogram's estimate.
    bestDeg = -coarse * 180.0 / kBins;
  } else {
    const double c0 = bestDeg;
    double best = -1;
    for (double t = c0 - 1.0; t <= c0 + 1.0 + 1e-9; t += 0.1) {
      const auto [c, r] = profiles(-t);
      const double v = useCols ? c : r;
      if (v > best) best = v, bestDeg = t;
    }
  }
  Alignment a;
  a.angleDeg = bestDeg;
  a.size = image.size();
  a.rotation = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 0);
  return a;
}

cv::Mat applyAlignment(const cv::Mat& image, Alignment& a, double minAngleDeg) {
  if (std::abs(a.angleDeg) < minAngleDeg) {
    a.rotation = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 0);
    a.size = image.size();
    return image.clone();
  }
  // Rotating the photo by -angle (clockwise for a counter-clockwise grid) makes it upright;
  // keep the largest rectangle of the photo's aspect that stays inside the rotated frame.
  const double t = std::abs(a.angleDeg) * M_PI / 180.0, c = std::cos(t), s = std::sin(t);
  const double w = image.cols, hgt = image.rows;
  const double scale = std::min(w / (w * c + hgt * s), hgt / (w * s + hgt * c));
  a.size = cv::Size(int(std::floor(w * scale)), int(std::floor(hgt * scale)));
  cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(float(0.5 * (w - 1)), float(0.5 * (hgt - 1))), -a.angleDeg, 1.0);
  R.at<double>(0, 2) -= 0.5 * (w - a.size.width);
  R.at<double>(1, 2) -= 0.5 * (hgt - a.size.height);
  a.rotation = R;
  cv::Mat out;
  cv::warpAffine(image, out, R, a.size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace knit
