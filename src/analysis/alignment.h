// Pre-processing of a knitted-fabric photo (Trunz et al. 2019, Sec. 4.1): the dominant
// directions of the stitch grid from a histogram of oriented gradients, and the rotation that
// makes the grid axis-aligned.
#pragma once

#include <opencv2/core.hpp>

#include <functional>

namespace knit {

struct Alignment {
  double angleDeg = 0;  ///< in-plane rotation of the grid in the photo, counter-clockwise positive
  cv::Mat rotation;     ///< 2x3 affine map from photo pixels to aligned-image pixels
  cv::Size size;        ///< size of the aligned image (the largest upright rectangle inside)
};

/// The grid angle. Orientation histogram of the photo's gradients (magnitude-weighted, 0.5
/// degree bins over 180 degrees, soft-binned, from a centred disc so the frame's edges do not
/// vote), folded to 90 degrees (a grid has two perpendicular dominant directions) and smoothed
/// over +-10 degrees: its maximum is the coarse estimate. Shading makes that histogram lopsided
/// by several degrees, so the angle is decided by projection profiles: over +-maxAngleDeg in 1
/// degree steps (then 0.1 around the best), the rotation whose column-mean or row-mean profile of
/// the central square has the most variance relative to its median over all rotations (the wales
/// or courses line up with an axis). Where no profile stands out by 1.5x, the histogram's
/// estimate is used. With the stitch size known (from the templates), a profile's measure is its
/// power at the stitch periods only (0.7 to 1.45 stitch widths for the column means, heights
/// for the row means), so that a chart's larger motifs (diagonals, blocks) do not decide.
/// `keepGoing`, when set, is asked before each rotation tried; false stops the search
/// (knit::Cancelled is thrown).
Alignment estimateAlignment(const cv::Mat& image, double maxAngleDeg = 30, cv::Size2d stitch = {},
                            const std::function<bool()>& keepGoing = {});

/// The photo rotated by the alignment and cropped to its upright rectangle. An alignment of
/// less than minAngleDeg is applied as the identity (no resampling).
cv::Mat applyAlignment(const cv::Mat& image, Alignment& a, double minAngleDeg = 0.5);

}  // namespace knit
