#include "analysis/periodicity.h"

#include <opencv2/core.hpp>

#include <cmath>

namespace knit {

namespace {
/// The mean profile's linear autocorrelation sums c_k (lag k, n - k products), k < n.
cv::Mat profileAutocorrelation(const GrayImage& img, int axis, int from, int to) {
  const int n = axis == 0 ? img.width : img.height;
  // Mean profile along the axis.
  cv::Mat profile(1, n, CV_64F, cv::Scalar(0));
  for (int i = from; i < to; ++i)
    for (int k = 0; k < n; ++k)
      profile.at<double>(0, k) += axis == 0 ? img.pixels[size_t(i) * img.width + k] : img.pixels[size_t(k) * img.width + i];
  profile /= double(std::max(1, to - from));
  profile -= cv::mean(profile)[0];
  // Linear autocorrelation by Wiener-Khinchin: zero-pad to >= 2n, |F|^2, inverse DFT.
  const int N = cv::getOptimalDFTSize(2 * n);
  cv::Mat padded(1, N, CV_64F, cv::Scalar(0));
  profile.copyTo(padded(cv::Rect(0, 0, n, 1)));
  cv::Mat spec, ac;
  cv::dft(padded, spec, cv::DFT_COMPLEX_OUTPUT);
  cv::mulSpectrums(spec, spec, spec, 0, true);
  cv::idft(spec, ac, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  return ac;
}
}  // namespace

double periodicityEvidence(const GrayImage& img, int axis, double minPeriod, double maxPeriod) {
  const int n = axis == 0 ? img.width : img.height;
  if (n < 4) return 0;
  const cv::Mat ac = profileAutocorrelation(img, axis, 0, axis == 0 ? img.height : img.width);
  const double c0 = ac.at<double>(0, 0);
  if (!(c0 > 0)) return 0;
  auto r = [&](int k) { return ac.at<double>(0, k) / c0; };  // the biased, normalized estimate
  const int kLo = std::max(2, int(std::floor(minPeriod))), kHi = std::min(n - 2, int(std::ceil(maxPeriod)));
  int best = -1;
  for (int k = kLo; k <= kHi; ++k)
    if (r(k) > r(k - 1) && r(k) >= r(k + 1) && (best < 0 || r(k) > r(best))) best = k;
  if (best < 0) return 0;
  double trough = r(1);
  for (int k = 2; k < best; ++k) trough = std::min(trough, r(k));
  return (r(best) - trough) * std::sqrt(double(n));
}

double dominantPeriod(const GrayImage& img, int axis, double minPeriod, double maxPeriod, int from, int to) {
  const int n = axis == 0 ? img.width : img.height;
  const int m = axis == 0 ? img.height : img.width;
  if (to < 0 || to > m) to = m;
  const cv::Mat ac = profileAutocorrelation(img, axis, from, to);
  // Unbiased estimate: lag k averages n - k products.
  auto r = [&](int k) { return ac.at<double>(0, k) / (n - k); };
  if (r(0) <= 0) return 0;
  const int kLo = std::max(1, int(std::floor(minPeriod))), kHi = std::min(n - 2, int(std::ceil(maxPeriod)));
  int best = -1;
  double bestR = 0;
  for (int k = kLo; k <= kHi; ++k)
    if (r(k) > r(k - 1) && r(k) >= r(k + 1) && r(k) > bestR) { bestR = r(k); best = k; }
  if (best < 0) return 0;
  // Parabolic refinement of the peak.
  double a = r(best - 1), b = r(best), c = r(best + 1);
  double denom = a - 2 * b + c, shift = denom != 0 ? 0.5 * (a - c) / denom : 0;
  return best + shift;
}

}  // namespace knit
