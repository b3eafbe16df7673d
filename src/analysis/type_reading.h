#pragma once
// The stitch types read again from the photo's own stitches (beyond the paper). Sec. 4.4
// reads each grid cell's type from the likelihood maps, i.e. from one template per type; a
// purl among knits (or a knit among purls) looks unlike a template cut from a field of its
// own type, and is read as the other type. Here the grid's cells themselves are the
// training set: each cell's patch of the aligned photo, reduced by PCA, with the cell's two
// standardised map margins, is classified by Fisher's linear discriminant fitted to the
// cells' current labels, and the labels refitted until they hold (classification EM,
// Celeux & Govaert 1992, for two Gaussian classes with one covariance). Started from the
// types' maps, from the grid's maps and from both, it keeps the labelling with the largest
// classification likelihood whose cells under the templates keep the templates' types.

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "analysis/stitch_grid.h"

namespace knit {

struct TypeReadingOptions {
  /// Samples across and up a cell's patch (one stitch's extent, bilinear): 12 resolve a
  /// stitch's two legs and its bump at the 20-30 px a stitch spans in the photos Sec. 5 asks for
  /// (8 read as well in the ablation below: e_G 0.0046 against 0.0045).
  int patchSamples = 12;
  /// Principal components of the patches kept, at most a quarter of the cells. An ablation
  /// over 3, 4, 6, 8, 12 and 24 on four development sets, 210 photos (docs/EVALUATION.md,
  /// "This round"; a one-start prototype), gave e_G 0.0043-0.0048 from 3 to 8 and 0.0058 at
  /// 12 and 24, where the components begin to fit each cell's noise.
  int components = 6;
  int maxIterations = 10;  ///< refits of the discriminant; it stops once no label changes
};

/// How the types were read again (report.json grid.type_reading).
struct TypeReading {
  bool applied = false;    ///< false: the maps' reading kept (why in `reason`)
  std::string reason;      ///< where not applied
  std::string start;       ///< the start whose labelling was kept: "types' maps", "grid's maps", "both maps"
  int changed = 0;         ///< cells whose type differs from the maps' reading
  double logLikelihood = 0;  ///< the kept labelling's classification log-likelihood
  std::vector<float> margins;  ///< per cell |discriminant| x its typicality, the repeat's weights (detectRepeat)
};

/// Each centre's patch of `grey` (CV_32F): samples x samples bilinear samples over `extent`
/// (pixels) around it, row by row, to zero mean and unit deviation (so that shading across the
/// fabric does not separate the cells); one CV_64F row per centre.
cv::Mat stitchPatches(const std::vector<cv::Point2f>& centres, cv::Size2d extent, const cv::Mat& grey, int samples);

/// Reads the types of g's cells again (two types only: labels 0 and 1, as `typeMaps`).
/// `aligned` is the aligned photo (CV_32FC3); typeMaps and gridMaps are per type (the grid's
/// may be the same); templates and templateTypes are in aligned pixels. The maps' reading
/// (argmax of the window means over `window` stitches, readStitchTypes) is what g holds on
/// entry; on success g.labels is replaced.
TypeReading readTypesFromStitches(StitchGrid& g, const cv::Mat& aligned, const std::vector<cv::Mat>& typeMaps,
                                  const std::vector<cv::Mat>& gridMaps, const std::vector<cv::Rect>& templates,
                                  const std::vector<int>& templateTypes, double window, const TypeReadingOptions& o = {});

}  // namespace knit
