// Pre-processing of a knitted-fabric photo (Trunz et al. 2019, Sec. 4.1): the dominant
// directions of the stitch grid from a histogram of oriented gradients, and the rotation that
// makes the grid axis-aligned.
#pragma once

#include <opencv2/core.hpp>

#include <functional>
#include <vector>

namespace knit {

/// What decided an alignment's angle.
enum class AlignmentMethod {
  None,        ///< not aligned (the scan was asked not to)
  Lattice,     ///< the stitch lattice fitted to the templates' matches (estimateLatticeAlignment)
  Profiles,    ///< projection profiles of the photo (estimateAlignment)
  Histogram,   ///< the histogram of oriented gradients alone (Sec. 4.1), no profile stood out
};
const char* alignmentMethodName(AlignmentMethod m);

struct Alignment {
  double angleDeg = 0;  ///< in-plane rotation of the grid in the photo, counter-clockwise positive
  double uncertaintyDeg = -1;  ///< standard error of angleDeg; < 0 where the method gives none
  AlignmentMethod method = AlignmentMethod::None;
  /// The stitch lattice's basis in photo pixels (y down) where the lattice method found it:
  /// one stitch along the row and one along the column.
  cv::Point2d rowStep, columnStep;
  /// Other angles the evidence does not rule out (the lattice method's runner-up bases),
  /// best first; a scan tries each and keeps the grid that explains the maps best.
  std::vector<double> alternativesDeg;
  cv::Mat rotation;     ///< 2x3 affine map from photo pixels to aligned-image pixels
  cv::Size size;        ///< size of the aligned image (the largest upright rectangle inside)
};

/// The constants of the lattice alignment, each with its reason.
struct LatticeOptions {
  /// The row step may be this factor shorter or longer than the templates' mean width, the
  /// column step than their mean height: the user draws each template over one stitch (Sec.
  /// 4.2), so a step of two stitches (2x) is not one.
  double stepRange = 1.4;
  /// The row and column steps meet at 90 degrees within this: the eye up to 8 degrees off the
  /// fabric's normal shears them by less than 2 degrees, while a lattice diagonal meets a step
  /// at atan(h / w), 35-55 degrees for stitches of h / w in 0.7-1.43.
  double maxShearDeg = 12;
  /// Matches kept: this many per stitch-sized area of the photo (one peak per stitch).
  double peaksPerStitch = 1.0;
  /// Displacements between matches up to this many stitches apart vote; farther ones add
  /// little precision and are bent by perspective and the fabric's warp.
  double reachStitches = 2.6;
  /// Width of a lattice point in the displacement histogram, in stitches: the benchmark's
  /// hand-knit jitter (0.06 stitch per stitch) spreads a displacement by 0.085.
  double spreadStitches = 0.08;
  /// A displacement within this many stitches of a lattice point refines the basis.
  double assignStitches = 0.25;
  /// A runner-up basis at another angle is kept as an alternative when its score is at least
  /// this share of the best (the grid stage then decides between them).
  double alternativeShare = 0.75;
  /// Fewer matches than this, or no basis scoring above the background, is no lattice.
  int minPeaks = 12;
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

/// The rectangle of r's size centred where the 2x3 affine map takes r's centre (a template
/// carried into the aligned image, or back into the photo).
cv::Rect moveRectCentre(const cv::Mat& affine2x3, const cv::Rect& r);

/// Points from strongest to weakest (`points` sorted so), each kept unless a kept one lies
/// within `radius`, until `limit` are kept: the non-maximum suppression of template matches.
/// Buckets of the radius' size make it linear in the points.
std::vector<cv::Point2d> suppressNearPoints(const std::vector<cv::Point2d>& points, double radius, size_t limit);

/// The grid angle from the stitch lattice (beyond Sec. 4.1, which uses the histogram of
/// oriented gradients alone). Each template is matched over the photo by normalized cross-
/// correlation; the strongest local maxima, one per stitch-sized area, are the stitches'
/// centres (either type: both lie on the one lattice). The displacements between them within
/// a few stitches are histogrammed: that histogram is the point set's autocorrelation, and its
/// peaks are the lattice's points. Of the bases made of two of its peaks, those whose steps
/// match the templates' width and height and meet at a right angle are scored by the
/// histogram at the lattice's points (i, j in -2..2, less the background); the best basis is
/// refined by least squares on the displacements near its points, and its row step gives the
/// angle with a standard error from the residuals. A chart's blocks, stripes or diagonals do
/// not move the lattice's points, and occluders add displacements that vote for no lattice.
/// Returns an alignment with method None where the matches form no lattice (too few, no basis
/// within the ranges): the caller falls back to estimateAlignment.
Alignment estimateLatticeAlignment(const cv::Mat& image, const std::vector<cv::Rect>& templates, double maxAngleDeg = 30,
                                   const LatticeOptions& options = {}, const std::function<bool()>& keepGoing = {});

/// The photo rotated by the alignment and cropped to its upright rectangle. An alignment of
/// less than minAngleDeg is applied as the identity (no resampling).
cv::Mat applyAlignment(const cv::Mat& image, Alignment& a, double minAngleDeg = 0.5);

}  // namespace knit
