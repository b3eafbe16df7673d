#include "analysis/alignment.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/progress.h"

namespace knit {

namespace {
constexpr int kBins = 360;  // 0.5 degree bins over [0, 180)
}

namespace {
/// Power of a profile (a row or column of means) at periods in [lo, hi] pixels: the DFT of the
/// mean-free profile, summed over those frequencies.
double bandPower(const cv::Mat& profile, double lo, double hi) {
  cv::Mat p = profile.reshape(1, 1).clone();
  p -= cv::mean(p)[0];
  cv::Mat spec;
  cv::dft(p, spec, cv::DFT_COMPLEX_OUTPUT);
  const int n = p.cols;
  double power = 0;
  for (int k = 1; k <= n / 2; ++k) {
    const double period = double(n) / k;
    if (period < lo || period > hi) continue;
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    power += double(c[0]) * c[0] + double(c[1]) * c[1];
  }
  return power;
}
}  // namespace

Alignment estimateAlignment(const cv::Mat& image, double maxAngleDeg, cv::Size2d stitch, const std::function<bool()>& keepGoing) {
  auto check = [&] {
    if (keepGoing && !keepGoing()) throw Cancelled{};
  };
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
  // Fine: the rotation at which the wales (or courses) line up with an image axis, judged by
  // the column-mean (row-mean) profile of the central square: 1 degree steps over the whole
  // range, then 0.1 degree steps around the best.
  const int side = int(std::min(image.cols, image.rows) / std::sqrt(2.0));
  const bool banded = stitch.width > 0 && stitch.height > 0;
  struct Profiles {
    double colVar, rowVar, colBand, rowBand;
  };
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
    Profiles p{s1[0] * s1[0], s2[0] * s2[0], 0, 0};
    if (banded) {
      // Wales repeat every stitch width along a row, courses every stitch height; a chart's
      // motifs (diagonals, blocks) and the lattice's diagonals have other periods.
      p.colBand = bandPower(colMean, 0.8 * stitch.width, 1.3 * stitch.width);
      p.rowBand = bandPower(rowMean, 0.8 * stitch.height, 1.3 * stitch.height);
    }
    return p;
  };
  // A grid turned counter-clockwise by t is made upright by rotating the image by -t.
  std::vector<double> angles;
  std::vector<Profiles> prof;
  for (double t = -std::floor(maxAngleDeg); t <= maxAngleDeg + 1e-9; t += 1.0) {
    check();
    angles.push_back(t);
    prof.push_back(profiles(-t));
  }
  auto median = [&](double Profiles::*field) {
    std::vector<double> v;
    for (const auto& p : prof) v.push_back(p.*field);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return std::max(1e-12, v[v.size() / 2]);
  };
  const double colMed = median(&Profiles::colVar), rowMed = median(&Profiles::rowVar);
  double bestDeg = 0, bestS = -1;
  bool useCols = true;
  if (banded) {
    // Wales and courses line up at once only at the grid's angle; a family of diagonal lattice
    // lines, or a chart's diagonal motif, lines up with one axis alone (its band power can be
    // 40 times the median while the other axis stays below it). So the geometric mean of both
    // band powers decides among the angles where both exceed their medians, and elsewhere only
    // if there is no such angle.
    const double cb = median(&Profiles::colBand), rb = median(&Profiles::rowBand);
    double anyS = -1, anyDeg = 0;
    bool anyCols = true;
    for (size_t i = 0; i < angles.size(); ++i) {
      const double c = prof[i].colBand / cb, r = prof[i].rowBand / rb, g = std::sqrt(c * r);
      // The finer search then follows the sharper of the two profiles.
      const bool cols = prof[i].colVar / colMed >= prof[i].rowVar / rowMed;
      if (g > anyS) anyS = g, anyDeg = angles[i], anyCols = cols;
      if (std::min(c, r) >= 1 && g > bestS) bestS = g, bestDeg = angles[i], useCols = cols;
    }
    if (bestS < 0) bestS = anyS, bestDeg = anyDeg, useCols = anyCols;
  } else {
    for (size_t i = 0; i < angles.size(); ++i) {
      if (prof[i].colVar / colMed > bestS) bestS = prof[i].colVar / colMed, bestDeg = angles[i], useCols = true;
      if (prof[i].rowVar / rowMed > bestS) bestS = prof[i].rowVar / rowMed, bestDeg = angles[i], useCols = false;
    }
  }
  if (bestS < 1.5) {
    // No profile stands out (fabric without clear wales or courses): the histogram's estimate.
    bestDeg = -coarse * 180.0 / kBins;
  } else {
    // Around the best whole degree, the variance of the sharper profile (its every period)
    // places the angle to 0.1 degree.
    const double c0 = bestDeg, reach = banded ? 1.5 : 1.0;
    double best = -1;
    for (double t = c0 - reach; t <= c0 + reach + 1e-9; t += 0.1) {
      check();
      const Profiles p = profiles(-t);
      const double v = useCols ? p.colVar : p.rowVar;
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
