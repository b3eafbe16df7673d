// The accuracy measures of knitscan's evaluation (Trunz et al. 2019, Sec. 5, Table 2), against
// a photo's ground truth:
//   e_Px  the fraction of misclassified pixels of the merged label map, excluding a band at the
//         transitions between stitch types (and pixels off the patch or occluded);
//   e_G   the fraction of wrong stitch types in the recovered grid;
//   e_P   the same after error correction (the repeat tiled over the grid);
// and whether the grid's rows and columns were counted right. As in Table 2, e_G and e_P are
// meaningful only where the grid is right; a scan whose grid is lost is reported as such.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "stitch/pattern.h"

namespace knit {

struct ScanResult;

/// Values of a ground-truth stitch-type mask: the stitch type (0 knit, 1 purl), or one of these.
constexpr uint8_t kMaskBand = 254;    ///< within the band at a stitch-type transition
constexpr uint8_t kMaskIgnore = 255;  ///< off the patch or occluded

struct TruthStitch {
  int row = 0, col = 0;   ///< in the patch, row 0 at the bottom
  Stitch type = Stitch::Knit;
  cv::Point2d centre;     ///< photo pixels, OpenCV convention (pixel (0, 0)'s centre at (0, 0))
};

/// What is known about a benchmark photo.
struct CaseTruth {
  cv::Size size;                      ///< photo size
  cv::Size2d stitchPx;                ///< one stitch's width and height in pixels (at the centre)
  double gridAngleDeg = 0;            ///< direction of the rows at the centre, counter-clockwise positive
  std::vector<TruthStitch> stitches;  ///< every stitch whose centre lies in the photo
  cv::Mat mask;                       ///< CV_8U, photo size: 0 knit, 1 purl, kMaskBand, kMaskIgnore
  int repeatRows = 0, repeatCols = 0; ///< the chart's smallest repeat
  cv::Rect knitTemplate, purlTemplate;///< a typical stitch of each type, photo pixels
  std::string renderer = "knitrender"; ///< what rendered the photo (knitrender, or another renderer's linear.exr)
};

/// e_Px over the pixels of `valid` whose mask is a stitch type; `labels` (CV_8U) holds the type
/// index per pixel (0 knit, 1 purl). Returns NaN when no pixel counts.
double pixelError(const cv::Mat& labels, const cv::Mat& mask, const cv::Rect& valid, long* counted = nullptr);

/// A recovered grid in the truth's coordinates: centres bottom row first, left to right.
struct RecoveredGrid {
  int rows = 0, cols = 0;
  std::vector<cv::Point2d> centres;
  std::vector<Stitch> types;      ///< read from the likelihoods
  std::vector<Stitch> corrected;  ///< after error correction (empty when no repeat was found)
};

struct GridMetrics {
  bool found = false;          ///< a grid came back
  bool sizeOk = false;         ///< rows and columns counted right (Table 2's criterion)
  bool rowsMiscounted = true, colsMiscounted = true;
  int rowsTruthMin = 0, rowsTruthMax = 0, colsTruthMin = 0, colsTruthMax = 0;
  int cells = 0, wrong = 0, wrongCorrected = -1;
  int unmatched = 0;  ///< points on no stitch, on a stitch already taken, or off the common index offset
  int missing = 0;    ///< stitches that must be in the grid but are not
  /// Shares of the points whose nearest true centre lies more than a quarter of a stitch away
  /// across (along the rows) and up (along the columns): near 1 where the grid lies half a
  /// stitch off the stitches that way, the proposed templates' phase failure.
  double offAcross = 0, offUp = 0;
  double eG = 1, eP = 1;       ///< wrong / cells, against the true chart under the index translation
                               ///< most points agree on
};

/// Compares a grid with the truth. `domain` is where a stitch centre can be found (every
/// template window inside the image); stitches within `margin` stitch sizes inside it must be in
/// the grid, stitches farther than `margin` outside it must not: the row and column counts
/// must lie between those two. A point matches the nearest true centre within half a stitch;
/// the matches vote for the translation from grid indices to the patch's rows and columns.
GridMetrics compareGrid(const RecoveredGrid& grid, const std::vector<TruthStitch>& truth, cv::Size2d stitchPx,
                        const cv::Rect2d& domain, double margin = 0.3);

/// Everything measured on one scan.
struct ScanMetrics {
  double ePx = 0;
  GridMetrics grid;
  bool repeatOk = false;  ///< the repeat size equals the chart's smallest repeat
  int repeatRows = 0, repeatCols = 0;
  int gridRows = 0, gridCols = 0;  ///< the grid size the scan settled on (also when its ILP failed)
  double angleErrorDeg = 0;  ///< |alignment angle - the rows' true direction|, modulo 90 degrees
  std::string failure;
};

/// Maps the truth into the scan's aligned image (scale, then the alignment's rotation) and
/// measures e_Px, e_G and e_P there. `scale` is ScanOptions::scale.
ScanMetrics evaluateScan(const ScanResult& result, const CaseTruth& truth, double scale);

}  // namespace knit
