// knitscan's benchmark photos: seeded random knit-purl charts (or named patterns) rendered by
// the forward path under drawn yarns (the Appendix 5.B sampler), lighting, camera distance,
// in-plane rotation and mild perspective, hand-knit irregularity, and sensor effects; with the
// ground truth of each photo (chart, stitch centres, stitch-type mask, templates).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <string>

#include "core/progress.h"
#include "evaluation/scan_metrics.h"
#include "render/integrator.h"
#include "scene/scene.h"

namespace knit {

/// The ranges a benchmark set draws from.
struct BenchPreset {
  std::string name = "full";
  int maxRepeat = 12;                 ///< repeat rows and columns drawn in [1, maxRepeat]
  int minRepeats = 2, maxRepeats = 5; ///< repeats shown in each direction
  int minStitches = 6;                ///< at least this many whole stitches each way
  int maxSide = 800;                  ///< longest image side (pixels); exceeded only where the
                                      ///< largest repeats need it
  double stitchPxMin = 32, stitchPxMax = 46;  ///< stitch width in pixels (the templates' height is
                                              ///< about 0.8 of it; the paper asks for 30 px)
  double maxRotationDeg = 15, maxTiltDeg = 8;
  double namedShare = 0.3;            ///< share of named patterns
  double maxStitchJitter = 0.06, maxRowJitter = 0.05;
  double maxNoise = 0.02, maxBlurPx = 1.0, maxExposureEv = 0.7;
  int spp = 8;
  /// Charts also from the families the random draw rarely gives (a fifth each with random and
  /// named charts): ribs k a p b (1 x (a + b), a or b up to 8), welts of a knit and b purl rows
  /// ((a + b) x 1, up to 6 each), checks of a x b blocks (2a x 2b, blocks of 2 to 5); and in half
  /// the photos a shown width and height that are not whole repeats (1 to size - 1 stitches
  /// more).
  bool families = false;
  static BenchPreset full();
  static BenchPreset ci();    ///< a few small photos for the test suite
  /// The judgement set: full's photos with the families. Generate it with a seed that is new
  /// for every reported run (the development set keeps seed 1), and report the seed.
  static BenchPreset evaluation();
};

/// Applied to the rendered image, in this order: exposure, occlusion, blur, noise.
struct SensorEffects {
  double exposureEv = 0;
  double occludedShare = 0;  ///< share of the visible stitches covered by grey discs
  double blurSigmaPx = 0;    ///< Gaussian optical blur
  double noiseSigma = 0;     ///< noise of a linear value of 1: sigma^2 = n^2 (0.1 + x), Poisson-Gaussian
  uint64_t seed = 1;
};

struct ScanCase {
  int index = 0;
  uint64_t seed = 0;
  std::string patternName;  ///< a named pattern, "random", or a family's ("rib k2 p6", "welt 4/3", "check 3x2")
  Pattern repeat;           ///< the chart's smallest repeat
  int repeatsX = 0, repeatsY = 0;
  int extraX = 0, extraY = 0;  ///< stitches shown beyond the whole repeats (families only)
  double rotationDeg = 0, tiltDeg = 0, stitchPx = 0;
  Scene scene;              ///< what is rendered (camera, lights, patch, yarn)
  std::string sceneJson;    ///< the same as a scene file
  SensorEffects sensor;
};

/// Draws case `index` of the set with this seed.
ScanCase drawCase(const BenchPreset& preset, uint64_t seed, int index);

/// Builds the medium and renders the case's scene (linear RGB).
Film renderCase(const ScanCase& c, const ProgressFn& progress = {});

/// Builds the case's medium and exports it to Mitsuba 3 (exportMitsuba) into `dir`, with the
/// SGGX phase function (Mitsuba has no fiber microflake): another renderer's photo of the
/// same case, rendered by bench/mitsuba_photos.py into the case's linear.exr.
void exportCaseToMitsuba(const ScanCase& c, const std::filesystem::path& dir, const ProgressFn& progress = {});

/// Another renderer's linear RGB image of the case (a linear.exr at the camera's resolution)
/// as linear BGR; throws InputError naming the file when it has another size.
cv::Mat readExternalRender(const ScanCase& c, const std::filesystem::path& file);

/// The ground truth of a scene's photo: every stitch centre projected through the camera (after
/// the patch's irregularity warp), the stitch-type mask (each pixel's ray met with the patch
/// plane, the warp undone; a band of `bandStitches` of a stitch at type transitions), the
/// chart's repeat, and one template per type: the stitch with the most neighbours of its own
/// type, nearest the centre, at least one stitch from the border.
CaseTruth computeTruth(const Scene& scene, const Pattern& repeat, double bandStitches = 0.1);

/// A second template of a type, as a user marks one where that type looks different: the
/// stitch of the type with the fewest 8-neighbours of its own type (one among the other type),
/// then nearest the centre, at least one stitch inside the photo.
cv::Rect contextTemplate(const CaseTruth& truth, Stitch type);

/// Linear film -> CV_32FC3 BGR (linear).
cv::Mat filmToMat(const Film& film);
/// Sensor effects on a linear BGR image; occlusion also marks the truth's mask.
void applySensor(cv::Mat& linearBgr, const SensorEffects& s, CaseTruth& truth);
/// Linear BGR -> 8-bit BGR as knitrender's PNG (ACES tone curve, sRGB).
cv::Mat toneMap(const cv::Mat& linearBgr);
/// An affine change of the photo (rotation, scale) applied to image and truth alike; `out` is
/// the new size. Templates stay centred on their stitch and are scaled.
void transformCase(cv::Mat& linearBgr, CaseTruth& truth, const cv::Mat& affine2x3, cv::Size out);

/// The photo with the truth drawn on it: a dot on every stitch centre (red knit, blue purl),
/// the transition band and off-patch pixels darkened, the two templates boxed.
cv::Mat truthOverlay(const cv::Mat& photoBgr8, const CaseTruth& truth);

/// truth.json (and mask.png beside it) and back.
void writeTruth(const std::filesystem::path& dir, const CaseTruth& truth, const ScanCase* c);
CaseTruth readTruth(const std::filesystem::path& dir);

}  // namespace knit
