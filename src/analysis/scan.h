// knitscan's pipeline (Trunz et al. 2019, Sec. 4): alignment, template matching, stitch grid,
// error correction and repeat, from one photo and one template rectangle per stitch type.
#pragma once

#include <opencv2/core.hpp>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "analysis/alignment.h"
#include "analysis/repeat.h"
#include "analysis/stitch_grid.h"
#include "analysis/template_matching.h"
#include "analysis/type_reading.h"
#include "core/progress.h"

namespace knit {

/// A user rectangle over one typical stitch of a type (Sec. 4.2), in photo pixels.
struct TemplateSpec {
  std::string type;  ///< "knit", "purl" or another name
  cv::Rect rect;
};

struct ScanOptions {
  MatchOptions match;
  GridOptions grid;
  bool align = true;              ///< Sec. 4.1 rotation
  bool latticeAlignment = true;   ///< the angle from the templates' lattice; false: projection profiles alone
  LatticeOptions lattice;         ///< the alignment's lattice (estimateLatticeAlignment)
  /// Further angles (degrees) to scan beside the alignment's and its alternatives: each is
  /// scanned and the grid that explains the maps best is kept, as for the alternatives.
  std::vector<double> extraAnglesDeg;
  bool greedyGrid = false;        ///< the greedy baseline of Sec. 5 instead of the ILP
  bool widenUncertainty = true;   ///< below a floor of widenedFloor, retry an infeasible grid with the uncertainty floored there
  double widenedFloor = 0.4;      ///< the floor of that retry: the default floor (GridOptions::minUncertainty)
  /// A grid lies off the templates when every template's centre is farther than this share of
  /// a pitch from its nearest centre (the strategy "through templates" then solves again): a
  /// centre within a stitch window lies within 0.5 of a pitch, and the ILP's candidates (local
  /// maxima of the half-size map) sit within about 0.2 of the stitch's centre.
  double offTemplatesPitch = 0.3;
  /// A photo whose mean profiles show no periodicity above this at the templates' size is
  /// refused: white-noise profiles stay below 8 (periodicity.h; tests/analysis_test.cpp
  /// draws the null distribution).
  double periodicityBar = 8;
  bool anchorTemplates = true;    ///< a centre must lie near each template's centre (an Eq. 8 cell there)
  bool regularizeGrid = true;     ///< move centres off the lattice of the others onto it (regularizeGrid)
  bool extendEdges = true;        ///< add a row or column the grid stops short of at an edge (extendGridEdges)
  /// extendGridEdges' box, in stitches either side of a centre: the ILP's centres (maxima of
  /// the half-size map) sit within about 0.2 of a stitch's centre, and a box this size around a
  /// gap's midpoint stays 0.3 of a stitch clear of both stitches.
  double edgeRadius = 0.2;
  bool elasticGrid = true;        ///< where no grid meets every Eq. 7-8 "at least one" row, solve once with them elastic
  bool meanStripCount = false;    ///< rank counts by their mean over the strips, not the best strip
  /// Where the chosen counts give no grid with the strips' cells or through the templates, the
  /// runner-up counts on the lattice are solved before the elastic rows (gridStage's strategy 3).
  bool compareCounts = true;
  bool refineCounts = true;       ///< the strips' counts checked against the lattice's step and raised
                                  ///< for stitches at the ends (chooseStripCount); false: the paper's best count
  double readWindow = -1;         ///< stitch types from the maps' means over +-this many stitches
                                  ///< around each centre (readStitchTypes); 0: the label-map pixel;
                                  ///< < 0: the method's own (0.2 for BBSg and BBS, 0 for NCC and SAD)
  double greedyThreshold = 0.2;   ///< t of Sec. 5
  bool weightedRepeat = true;     ///< the repeat's votes and distance weighted by how clearly each cell was read (detectRepeat)
  /// The types read again from the photo's own stitches once the grid stands (a discriminant
  /// fitted to the cells themselves, readTypesFromStitches); false: the maps' reading (Sec. 4.4).
  bool readFromStitches = true;
  TypeReadingOptions typeReading;
  /// The maps the grid is placed on (strips, counts, centres), where they should come from
  /// another method than the types' (match.method, which also gives the pixel labels); unset:
  /// the same maps. NCC by default: BBSg's best-buddy shares change from pixel to pixel, where
  /// NCC's maps fall off smoothly from each stitch's centre, and on three development sets of
  /// 60 photos the grid on NCC's maps lost 1, 0 and 1 grids against BBSg's own 4, 3 and 1
  /// with lower e_G and e_P and the same e_Px (docs/EVALUATION.md, "The grid on NCC's maps").
  std::optional<MatchMethod> gridMethod = MatchMethod::NCC;
  /// The elastic rows' cost per "at least one" row left empty, in likelihood units: above the
  /// largest likelihood a point can add (1 for BBSg and BBS, whose maps are best-buddy shares),
  /// so a row is left empty only where no grid meets it at all.
  double elasticPenalty = 2.0;
  double scale = 1.0;             ///< the photo is resized by this before anything else
  ProgressFn progress;
};

/// Smallest template side (pixels, after scaling) below which a scan is refused; the paper
/// asks for at least 30 (Sec. 5), below which a warning is given.
constexpr int kMinTemplateSide = 12;
constexpr int kRecommendedTemplateSide = 30;

/// The grid stage's strategies, tried in this order (scanPhoto).
enum class GridStrategy {
  None,              ///< no grid was found
  Strips,            ///< cells where the strips put them (Sec. 4.4)
  ThroughTemplates,  ///< cells shifted through the templates' centres
  ElasticRows,       ///< the best count with the "at least one" rows elastic
  RunnerUpCount,     ///< the strips' cells at the runner-up counts on the lattice
  RunnerUpThroughTemplates,  ///< the same with the cells through the templates
  Greedy,            ///< the greedy baseline of Sec. 5 (a setting, not a fallback)
};
const char* gridStrategyName(GridStrategy s);

/// One ILP (or greedy) attempt of the grid stage.
struct GridAttempt {
  GridStrategy strategy = GridStrategy::None;
  int cols = 0, rows = 0;
  double minUncertainty = 0;     ///< the size uncertainty's floor
  bool denseCandidates = false;  ///< retried with 3x3 local maxima as candidates
  IlpStatus status = IlpStatus::NotRun;
  double seconds = 0;
};

/// An alignment angle the scan tried, and how its grid came out.
struct AngleTried {
  double angleDeg = 0;
  bool gridFound = false;
  double gridScore = 0;  ///< the mean merged likelihood at the grid's centres
  bool chosen = false;
};

/// The check of proposed templates' phase across the rows (checkTemplatePhase,
/// analysis/auto_templates.h), once a grid stands on them.
struct TemplatePhase {
  bool checked = false;       ///< false: too few cells (why in `reason`)
  std::string reason;
  /// The two-look residual of the grid's cells (twoLookResidual) with the grid moved by
  /// (0, 0), (1/2, 0), (0, 1/2) and (1/2, 1/2) stitches (across, up).
  double residual[4] = {0, 0, 0, 0};
  double gain = 0;            ///< its relative drop half a stitch across, averaged over both phases up
  bool shifted = false;       ///< the templates were moved half a stitch across and the photo scanned again
  double rescanResidual = -1; ///< the two-look residual of the second scan's own grid (< 0: not scanned again)
  std::string outcome;        ///< what became of that scan
};

struct ScanResult {
  std::vector<std::string> types;   ///< template type names, label i = types[i]
  Alignment alignment;
  std::vector<AngleTried> anglesTried;  ///< the alignment's angle first, then its alternatives
  cv::Mat aligned;                  ///< CV_32FC3 in [0, 1], the photo after scaling and rotation
  std::vector<cv::Rect> templates;  ///< in aligned-image pixels, one per TemplateSpec
  std::vector<int> templateTypes;   ///< each template's type (index into types)
  std::vector<cv::Mat> maps;        ///< likelihood per type (aligned-image size), the maximum over its templates
  MergedLikelihood merged;
  StripCount columnsStrip, rowsStrip;  ///< the strips whose counts were chosen
  bool stripsEveryPixel[2] = {false, false};  ///< columns' (rows') strips solved over every pixel (their maxima allowed no count)
  CountChoice countChoice[2];       ///< how the columns' (rows') count was chosen from the strips
  StitchGrid grid;
  GridStrategy gridStrategy = GridStrategy::None;  ///< the strategy whose grid was kept
  std::vector<GridAttempt> gridAttempts;           ///< every attempt, in order
  int gridMoved = 0;                ///< centres that regularizeGrid moved onto the lattice
  int edgeLines[4] = {0, 0, 0, 0};  ///< rows added below and above, columns left and right (extendGridEdges)
  TypeReading typeReading;          ///< how the types were read again (readTypesFromStitches)
  std::optional<TemplatePhase> templatePhase;  ///< with proposed templates (scanWithProposedTemplates)
  RepeatResult repeat;
  std::vector<std::pair<std::string, double>> stageSeconds;
  std::vector<std::string> warnings;
  std::string failure;  ///< empty on success; otherwise why no grid or pattern exists

  bool ok() const { return failure.empty(); }
};

/// What scanPhoto spends per pixel of the photo it is given, at these templates and scale:
/// per pixel of the scaled photo 256 bytes (its copies, gradients, features and likelihood
/// maps) and 0.035 bytes per template pixel (BBS's patch tables grow with the template). An
/// upper envelope of the peak memory measured on tests/data/knitscan/photo.png at scales 1,
/// 2 and 3 (227, 345 and 654 bytes per scaled pixel above the process's start).
double scanBytesPerPixel(const std::vector<TemplateSpec>& templates, double scale);

/// Throws knit::InputError (file `photoName`) for templates outside the photo or below the
/// hard size floor and for fewer than two templates; algorithmic failures (no feasible grid,
/// fewer than two repeats) come back in `failure` with whatever was computed before them.
ScanResult scanPhoto(const cv::Mat& photoBgr8, const std::string& photoName, const std::vector<TemplateSpec>& templates,
                     const ScanOptions& options);

}  // namespace knit
