#include "analysis/periodicity.h"

#include <opencv2/core.hpp>

#include <cmath>

namespace knit {

double dominantPeriod(const GrayImage& img, int axis, double minPeriod, double maxPeriod, int from, int to) {
  const int n = axis == 0 ? img.width : img.height;
  const int m = axis == 0 ? img.height : img.width;
  if (to < 0 || to > m) to = m;
  // Mean profile along the axis.
  cv::Mat profile(1, n, CV_64F, cv::Scalar(0));
  for (int i = from; i < to; ++i)
    for (int k = 0; k < n; ++k)
      profile.at<double>(0, k) += axis == 0 ? img.pixels[size_t(i) * img.width + k] : img.pixels[size_t(k) * img.width + i];
  profile /= double(std::max(1, to - from));
  profile -= cv::mean(profile)[0];
  // Hann window against leakage, then zero-padding for a finer frequency grid.
  for (int k = 0; k < n; ++k) profile.at<double>(0, k) *= 0.5 - 0.5 * std::cos(2 * M_PI * k / (n - 1));
  const int N = cv::getOptimalDFTSize(8 * n);
  cv::Mat padded(1, N, CV_64F, cv::Scalar(0));
  profile.copyTo(padded(cv::Rect(0, 0, n, 1)));
  cv::Mat spec;
  cv::dft(padded, spec, cv::DFT_COMPLEX_OUTPUT);
  auto power = [&](int f) {
    cv::Vec2d c = spec.at<cv::Vec2d>(0, f);
    return c[0] * c[0] + c[1] * c[1];
  };
  int fLo = std::max(1, int(std::floor(N / maxPeriod))), fHi = std::min(N / 2 - 1, int(std::ceil(N / minPeriod)));
  int best = -1;
  double bestP = 0;
  for (int f = fLo; f <= fHi; ++f)
    if (power(f) > bestP) { bestP = power(f); best = f; }
  if (best < 0 || bestP <= 0) return 0;
  double a = power(best - 1), b = power(best), c = power(best + 1);
  double denom = a - 2 * b + c, shift = denom != 0 ? 0.5 * (a - c) / denom : 0;
  return N / (best + shift);
}

}  // namespace knit
