// Pre-processing of a knitted-fabric photo (Trunz et al. 2019, Sec. 4.1): the dominant
// directions of the stitch grid from a histogram of oriented gradients, and the rotation that
// makes the grid axis-aligned.
#pragma once

#include <opencv2/core.hpp>

namespace knit {

struct Alignment {
  double angleDeg = 0;  ///< in-plane rotation of the grid in the photo, counter-clockwise positive
  cv::Mat rotation;     ///< 2x3 affine map from photo pixels to aligned-image pixels
  cv::Size size;        ///< size of the aligned image (the largest upright rectangle inside)
};

/// The grid angle in two steps. Coarse: an orientation histogram of the photo's gradients
/// (magnitude-weighted, 0.5 degree bins over 180 degrees, soft-binned, from a centred disc so the
/// frame's edges do not vote), folded to 90 degrees and smoothed over +-10 degrees; its maximum
/// within +-maxAngleDeg is the dominant direction. Fine: within 10 degrees of it (1 then 0.1
/// degree steps), the rotation that maximizes the variance of the column- and row-mean profiles
/// of the central square, where wales and courses line up with the image axes. Shading makes
/// the histogram lopsided by a few degrees; the profiles are not fooled by it.
Alignment estimateAlignment(const cv::Mat& image, double maxAngleDeg = 30);

/// The photo rotated by the alignment and cropped to its upright rectangle. An alignment of
/// less than minAngleDeg is applied as the identity (no resampling).
cv::Mat applyAlignment(const cv::Mat& image, Alignment& a, double minAngleDeg = 0.25);

}  // namespace knit
