// Periodicity of an image along one axis: the dominant spacing of a repeated structure, such
// as the wale (column) pitch of a knitted patch (Sec. 4.4.2 counts rows and columns from it).
#pragma once

#include <vector>

namespace knit {

/// A single-channel float image, row-major.
struct GrayImage {
  int width = 0, height = 0;
  std::vector<float> pixels;
};

/// Dominant period (pixels) of the image's mean profile along x (axis 0, averaging columns
/// over the rows from..to) or along y (axis 1, averaging over the columns from..to): the
/// highest local maximum of the profile's unbiased autocorrelation at lags within
/// [minPeriod, maxPeriod], refined by parabolic interpolation. Returns 0 when the profile is
/// flat or has no such peak.
double dominantPeriod(const GrayImage& image, int axis, double minPeriod, double maxPeriod,
                      int from = 0, int to = -1);

/// Evidence of a periodic structure along one axis: the highest local maximum of the mean
/// profile's autocorrelation (normalized, r_0 = 1) at lags within [minPeriod, maxPeriod], less
/// the lowest value at the lags below it, in units of 1/sqrt(n) (the standard deviation of
/// one lag's autocorrelation of a white-noise profile of n samples). 0 without such a maximum.
/// Under white noise it stays below 8 (tests/analysis_test.cpp draws the null distribution:
/// 4000 profiles each of 150, 300 and 800 samples, lags up to 1.5 template sizes).
double periodicityEvidence(const GrayImage& image, int axis, double minPeriod, double maxPeriod);

}  // namespace knit
