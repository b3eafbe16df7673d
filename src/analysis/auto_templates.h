// Templates proposed from the photo alone (beyond Trunz et al. 2019, whose user marks one stitch
// of each type, Sec. 4.2): the stitch size from the photo's autocorrelation, the stitches found
// by a probe window's matches, their windows clustered into two looks, and the knit and purl
// labels from their appearance.
#pragma once

#include <opencv2/core.hpp>

#include <functional>
#include <string>
#include <vector>

#include "analysis/scan.h"

namespace knit {

/// The constants of the proposal, each with its reason.
struct AutoTemplateOptions {
  /// The stitch periods along an axis are the autocorrelation peaks that reach this share of
  /// the axis' highest peak: a knit V's two legs and the purl bumps' half-stitch offsets give
  /// weaker peaks at half a stitch, a chart's repeat stronger ones at several stitches (on the
  /// 10 photos of knitbench's judgement set with seed 11, the sub-stitch peaks reached at most
  /// 0.35 of the highest, the stitch's at least 0.85; on a rib k4 p1 turned 10 degrees, the
  /// half-stitch peak across reached 0.57, which is why the proportions choose among them).
  double firstPeakShare = 0.5;
  /// Knitted stitches are wider than tall: h / w within this range (the benchmark draws
  /// 0.78-0.84; hand-knit stockinette gauges give 0.65-0.85); outside, no stitch was found.
  double minAspect = 0.55, maxAspect = 1.15;
  /// The axes are searched this far (degrees) around the profiles' alignment, which chart
  /// motifs can pull several degrees off (the lattice alignment then corrects the angle).
  double coneDeg = 8;
  /// A look held by fewer than this share of the windows is not a stitch type.
  double minClusterShare = 0.05;
  /// The phase check (checkTemplatePhase) moves the templates half a stitch across where the
  /// grid's two-look residual drops by more than this share there. On three development sets
  /// (seeds 1798088608, 1798082643 and 1798077378, 138 photos with a grid on the stitches at
  /// one of the four phases; docs/EVALUATION.md) the grids half a stitch off across whose
  /// chart varies along the rows dropped by 0.013 to 0.136 where they dropped at all, and the
  /// grids on the stitches by at most 0.0013: 0.005 lies between, and moved 18 grids onto the
  /// stitches and none off.
  double phaseGain = 0.005;
  /// Cells the check needs (at every phase inside the photo): as the type reading's minimum,
  /// below which two looks are not estimated.
  int phaseMinCells = 16;
  int phaseSamples = 12;  ///< samples a side of a cell's patch, as the type reading's (TypeReadingOptions)
};

struct ProposedTemplates {
  std::vector<TemplateSpec> templates;  ///< one knit and one purl rectangle, photo pixels
  cv::Size2d stitch;                    ///< the stitch size found (pixels)
  double angleDeg = 0;                  ///< the profiles' alignment the axes were searched around
  int windows[2] = {0, 0};              ///< windows of each look (knit, purl)
  std::string failure;                  ///< empty where templates were proposed
  bool ok() const { return failure.empty(); }
};

/// Proposes one knit and one purl template for `photoBgr8`.
/// 1. The grid's rough angle: the 2-D autocorrelation's lattice (the pair of its strong peaks
///    meeting at a right angle that spans the smallest cell), else the projection profiles
///    (estimateAlignment without a stitch size), which a chart's diagonals can turn far off.
/// 2. The stitch size: the photo's normalized autocorrelation (central square, high-passed,
///    Hann-windowed) along the row and column directions (within +-coneDeg), each axis' peaks
///    reaching firstPeakShare of its highest; of their pairs with h / w within [minAspect,
///    maxAspect], the one spanning the smallest cell (where the autocorrelation's angle gives
///    no such pair, the profiles' angle is taken).
/// 3. The stitches: a probe window of that size at the photo's centre, matched by normalized
///    cross-correlation; the strongest local maxima, one per stitch-sized area.
/// 4. The two looks: the windows (each normalized to zero mean and unit norm) split by their
///    correlation with the probe at Otsu's threshold, refined by k-means (k = 2) from there;
///    the look whose windows have the more near-vertical strands is knit (a knit stitch shows
///    two legs, a purl stitch bumps across), checked again on the lattice's windows around the
///    templates (step 5), which are centred as the templates are.
/// 5. The knit template: the knit look's most typical window near the centre, moved across the
///    row to where its look's mean is most like a V (strands running down to the axis), then
///    up the column to where its windows' strands run most vertically (a window on a V holds
///    both legs whole, one half a stitch off the loop heads across), then across again to
///    where its windows, one by one, are most like a V.
///    The purl template lies on the knit template's own lattice (estimateLatticeAlignment of its
///    matches; the upright axes where they form none): of the lattice's windows within 4
///    stitches, those below Otsu's cut of their correlation with the knit template are purl,
///    and the one most like the others is chosen. Both are placed at that phase up the column
///    and at half a stitch from it, and the placement kept is the one whose lattice windows set
///    the two sides' strands farther apart (mean log gradient ratio, knit side less purl side).
ProposedTemplates proposeTemplates(const cv::Mat& photoBgr8, const AutoTemplateOptions& options = {},
                                   const std::function<bool()>& keepGoing = {});

/// How far the rows of `patches` (one cell each, stitchPatches) are from two looks: the
/// within-cluster sum of squares of their 2-means clustering over their total sum of squares
/// (0: two looks exactly; 1: no split explains anything). Lloyd's iterations from the split
/// at the sign of the first principal component, so the result does not depend on a seed.
double twoLookResidual(const cv::Mat& patches);

/// The proposed templates' phase across the rows, checked on the grid they gave (r must hold a
/// grid). The proposal places the knit template on a V by its look alone, and in a rib the
/// look of a cell half a stitch off (the right half of one column, the left half of the next)
/// can pass for a stitch. A grid on the stitches holds cells of two looks, knit and purl; a
/// grid half a stitch off across holds the mixtures of neighbouring columns (knit|purl,
/// purl|knit, purl|purl, ...), more looks than two wherever the chart varies along the rows.
/// So the grid's cells are sampled at the four half-stitch phases (the same cells at each,
/// those inside the photo at all four) and the two-look residual compared across: where it is
/// lower by more than options.phaseGain half a stitch across (averaged over both phases up),
/// `shifted` says to move the templates there. Up the column no such cue was found (the same
/// residual picked the phase up on 84 of 113 development photos, the proposal's own 87).
TemplatePhase checkTemplatePhase(const ScanResult& r, const AutoTemplateOptions& options = {});

/// knitscan --templates auto: scans `photo` with `proposed` templates, checks their phase
/// across (checkTemplatePhase) and, where it says so, moves each template half a stitch
/// across, to the side where its column's cells show its type more (the knit template to the
/// higher mean log gradient ratio, the purl template to the lower: over knit | purl, the
/// other side would turn the chart over), and scans again. The second scan is kept where it
/// found a grid whose own cells are nearer two looks than the first grid's. `proposed` holds
/// the templates of the scan returned; result.templatePhase says what was done.
ScanResult scanWithProposedTemplates(const cv::Mat& photoBgr8, const std::string& photoName, ProposedTemplates& proposed,
                                     const ScanOptions& scan, const AutoTemplateOptions& options = {});

}  // namespace knit
