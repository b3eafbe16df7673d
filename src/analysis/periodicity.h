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

}  // namespace knit
