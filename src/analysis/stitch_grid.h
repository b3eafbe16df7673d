// The grid of stitch centres from a likelihood map (Trunz et al. 2019, Sec. 4.4): the number of
// columns and rows by the one-strip ILP of Sec. 4.4.2, the stitch size and its uncertainty
// (Sec. 4.4.3), then the point-selection ILP of Eq. 5-9, solved with GLPK. The greedy
// baseline of Sec. 5 for comparison.
#pragma once

#include <opencv2/core.hpp>

#include <functional>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace knit {

/// Stitch extent in pixels of the map the ILP runs on: mean w, h and uncertainties u (fractions),
/// so that w_min = w (1 - u_w), w_max = w (1 + u_w) (Sec. 4.4.3).
struct StitchExtent {
  double w = 0, h = 0, uw = 0.25, uh = 0.25;
  double wMin() const { return w * (1 - uw); }
  double wMax() const { return w * (1 + uw); }
  double hMin() const { return h * (1 - uh); }
  double hMax() const { return h * (1 + uh); }
};

struct GridOptions {
  double downsize = 0.5;       ///< likelihood maps are scaled by this before the ILPs (Sec. 5)
  double stripTolerance = 0.25;///< u_y of Sec. 4.4.2: strip half-height beyond the template, and
                               ///< the size uncertainty of the strip ILPs (25% of the template)
  double minUncertainty = 0.4; ///< floor of u_w, u_h: map pixels are quantized, candidates
                               ///< (local maxima) sit up to their radius off the stitch centre,
                               ///< and the strips sample few stitches; on the 30 benchmark
                               ///< photos 0.4 loses no grid, 0.3 one (docs/EVALUATION.md)
  double maxUncertainty = 0.45;
  double mipGap = 1e-3;        ///< GLPK relative MIP gap
  double timeLimitS = 30;      ///< GLPK time limit per ILP
  bool reduceCandidates = true;///< variables only at local maxima of the score (else every pixel)
  bool dropImpliedRows = true; ///< leave out the Eq. 7-8 rows that other rows imply
  double elasticPenalty = 0;   ///< > 0: an "at least one" row of Eq. 7-8 may go unmet at this
                               ///< cost (a likelihood is at most 1); 0: every row is hard
  int candidateRadius = 0;     ///< local-maximum neighbourhood radius in map pixels (0: min(w_min, h_min) / 6)
  /// Asked from the thread that solves, before each ILP and from GLPK's branch-and-bound
  /// callback (about every 50 ms); returning false ends the search at once: selectPoints and
  /// countAlongStrip then throw knit::Cancelled. Empty: never stop early.
  std::function<bool()> keepGoing;
};

/// How a point-selection ILP ended.
enum class IlpStatus {
  NotRun,              ///< not solved yet
  Optimal,             ///< proven optimal
  FeasibleGap,         ///< feasible, stopped within the MIP gap
  FeasibleTimeLimit,   ///< feasible, stopped at the time limit
  NoSolutionTimeLimit, ///< the time limit came before any solution
  Infeasible,          ///< GLPK proved it infeasible
  TooFewCandidates,    ///< refused before GLPK: fewer candidates than stitches
  EmptyRegion,         ///< refused before GLPK: a w_max x h_max region without candidates
  EmptyCell,           ///< refused before GLPK: a grid cell without candidates
};
/// The status in words, for report.json and messages ("optimal", "infeasible (a grid cell
/// without candidates)", ...).
const char* ilpStatusText(IlpStatus s);

/// One ILP's outcome.
struct IlpStats {
  int variables = 0, constraints = 0, nonzeros = 0;
  double seconds = 0, objective = 0;  ///< objective: the selected points' summed likelihood
  int unmetRows = 0;  ///< with elastic rows, the "at least one" rows left without a point
  IlpStatus status = IlpStatus::NotRun;
  bool solved() const {
    return status == IlpStatus::Optimal || status == IlpStatus::FeasibleGap || status == IlpStatus::FeasibleTimeLimit;
  }
};

/// A point-selection problem on `score` (CV_32F): variables at candidate pixels; at most one
/// point in every w_min x h_min rectangle, at least one in every w_max x h_max rectangle inside
/// `valid`, at least one in each of `cells`, exactly `count` points (Eq. 5-9). Returns the
/// selected pixels.
std::vector<cv::Point> selectPoints(const cv::Mat& score, const cv::Rect& valid, const StitchExtent& e,
                                    const std::vector<cv::Rect>& cells, int count, const GridOptions& o,
                                    IlpStats* stats);

/// Sec. 4.4.2: the count of stitches along a strip of the map (axis 0: a horizontal strip
/// [from, to) of rows, counting columns; axis 1: a vertical strip of columns, counting rows).
/// Every count n in [nMin, nMax] is solved as a one-row point selection (the strip's best pixel
/// per position along it) and scored by its objective / n.
struct StripSolution {
  int count = 0;
  double normalizedObjective = 0;
  std::vector<double> positions;  ///< selected centres along the strip (map pixels), sorted
  /// The strip's mean likelihood half-way between consecutive centres (the gaps between
  /// stitches); NaN for one centre.
  double gapLevel = std::numeric_limits<double>::quiet_NaN();
};
struct StripCount {
  std::vector<StripSolution> solutions;  ///< one per feasible count, ascending
  double seconds = 0;
  /// The solution with the largest normalized objective; nullptr when no count was feasible.
  const StripSolution* best() const;
  /// The solution for count n, or nullptr.
  const StripSolution* find(int n) const;
};
StripCount countAlongStrip(const cv::Mat& score, const cv::Rect& valid, int axis, int from, int to, double extent,
                           int nMin, int nMax, const GridOptions& o);

/// The strip counts of all templates combined (Sec. 4.4.2), best first, with their scores: the
/// paper takes the count of one template's strip; with a strip through each template, a count
/// scores its best normalized objective over the strips, or with `mean` the mean over the
/// strips that have it (of the counts that the most strips have). `winner` is the strip that
/// scored the first count best (for the report). Empty when no strip had a solution.
std::vector<std::pair<int, double>> rankStripCounts(const std::vector<StripCount>& strips, bool mean, const StripCount*& winner);

/// How chooseStripCount reordered one axis' ranked counts.
struct CountChoice {
  double latticePitch = 0;        ///< the lattice's step along the axis (map pixels); 0: none known
  std::vector<int> offLattice;    ///< counts whose strip span is not (count - 1) lattice steps
  int edgeStitches = 0;           ///< counts added above the ranking's first for stitches at the ends
};

/// The count of one axis from its ranked strip counts (beyond Sec. 4.4.2). The paper's
/// objective / n is biased towards fewer points in two ways, and each is undone by evidence
/// the ranking does not use:
/// - Skipped stitch. Fewer points can cover the same span a little farther apart, passing a
///   stitch in a weak stretch of the map (benchmark photo 5: 18 columns over 19 stitches).
///   With the lattice's step p known (estimateLatticeAlignment, from displacements of up to a
///   few stitches), a count n whose strips span s is on the lattice when s / p rounds to
///   n - 1 (|s / p - (n - 1)| <= 1/2); counts on the lattice go first, in their order.
/// - Edge stitch. A stitch at either end of the usable area, partly cut off, scores below the
///   mean, so adding it lowers objective / n although it is there: with objective T_n = n S_n,
///   a point of likelihood l > 0 moves the mean by (l - S_n) / (n + 1). The point added by
///   n + 1 has likelihood T_{n+1} - T_n (less what the others give up to make room); it is a
///   stitch when that lies nearer the stitch level S_n than the gap level between stitches
///   (StripSolution::gapLevel), the midpoint being the two-class decision with equal spreads.
///   Counts are raised one at a time while that holds, on the strip that scored n best (or,
///   with `mean`, on the means over the strips having both counts).
/// `latticePitch` <= 0 skips the first rule. Returns the counts reordered, the chosen first.
std::vector<std::pair<int, double>> chooseStripCount(std::vector<std::pair<int, double>> ranked, const std::vector<StripCount>& strips,
                                                     double latticePitch, bool mean, CountChoice* choice = nullptr);

/// The recovered grid: rows x cols stitch centres in full-image pixels, row 0 the bottom row,
/// each row left to right; the label and score at each.
struct StitchGrid {
  int rows = 0, cols = 0;
  std::vector<cv::Point2f> centers;
  std::vector<int> labels;
  std::vector<float> scores;
  StitchExtent extent;  ///< in full-image pixels
  IlpStats ilp;
};

/// Sorts selected points into the r x c matrix (Sec. 4.4.1: by y into rows of c points, each
/// row by x), bottom row first, reading labels and scores from the full-resolution maps.
StitchGrid sortIntoGrid(const std::vector<cv::Point2f>& points, int rows, int cols, const cv::Mat& label,
                        const cv::Mat& score);

/// Stitches the grid stops one row or column short of (beyond Sec. 4.4). The strips count
/// stitches along one line each, where a stitch at the end of the usable area is a single
/// point that scores between the stitch and the gap levels (chooseStripCount); here a whole
/// row (column) beyond each side is weighed at once. Its centres are extrapolated from the
/// side's last two steps. Each takes the largest `evidence` (the map the grid was placed on)
/// within +-radius x the stitch's extent of it and inside `valid` (where a template's window
/// fits, full-image pixels; a side whose box misses it for any centre is not tried), as do the
/// grid's centres (the stitch level S) and the midpoints between neighbours across that side
/// (the gap level G). The row is a stitch row when its mean lies nearer S
/// than G (the two-class midpoint, as chooseStripCount), and it is added at those maxima;
/// sides are tried until none adds. `added` counts rows added below and above, columns
/// left and right. Returns the stitches added; their labels and scores come from `label` and
/// `score` as in sortIntoGrid.
int extendGridEdges(StitchGrid& grid, const cv::Mat& evidence, const cv::Mat& label, const cv::Mat& score, const cv::Rect& valid,
                    double radius, int added[4]);

/// Centres the ILP placed off the lattice of the others. Eq. 5-9 bound where the points lie,
/// but a weak or blotchy likelihood map leaves local maxima between stitches, and sorting by
/// y (Sec. 4.4.1) can put a point of a bent row into the next. A smooth map from (column, row)
/// to pixels, quadratic in both (it follows rotation left after alignment, mild perspective
/// and a gently curved fabric), is fitted to the centres by iteratively reweighted least
/// squares (Tukey's biweight, cut off at half a stitch); a centre more than `tolerance`
/// stitches from it moves onto it, and its label and score are read there. Returns the number
/// of centres moved.
int regularizeGrid(StitchGrid& grid, const cv::Mat& label, const cv::Mat& score, double tolerance = 0.3);

/// The read window around each of the grid's centres: window x the stitch size either side,
/// clipped to the maps (readStitchTypes, typeMargins and readTypesFromStitches read the same cells).
std::vector<cv::Rect> readWindows(const StitchGrid& g, const cv::Size& maps, double window);

/// Reads each centre's stitch type from the per-type likelihood maps, each averaged over a
/// window of +-`window` stitch extents around the centre: the type with the largest mean wins,
/// and `scores` holds its mean. The paper reads the label map at the centre pixel (Sec. 4.5);
/// a centre is only known to a few pixels, and a BBSg map changes from pixel to pixel. On the
/// 30 benchmark photos the window of 0.2 lowers BBSg's e_G from 0.013 to 0.011 (NCC's and SAD's
/// smooth maps read better at the pixel; docs/EVALUATION.md). Needs the grid's extent.
void readStitchTypes(StitchGrid& grid, const std::vector<cv::Mat>& maps, double window = 0.2);

/// How clearly each cell's type was read: its type's map mean over the same window as
/// readStitchTypes (0: the pixel) less the largest other type's, at least 0. Near 0 where the
/// stitch looks like neither template more than the other (a purl row at a band's edge whose
/// template came from the band's other edge), for the repeat's weighted correction.
std::vector<float> typeMargins(const StitchGrid& grid, const std::vector<cv::Mat>& maps, double window);

/// The greedy baseline of Sec. 5: repeatedly the highest remaining likelihood becomes a stitch
/// centre and a w_min x h_min region around it is discarded, until no likelihood above
/// `threshold` remains. Points in full-image pixels.
std::vector<cv::Point2f> greedyCenters(const cv::Mat& score, const StitchExtent& fullImageExtent, double threshold);

}  // namespace knit
