#include "evaluation/scan_case.h"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/random.h"
#include "core/text_file.h"
#include "scene/fiber_object.h"
#include "render/image_io.h"
#include "scene/mitsuba_export.h"
#include "yarn/sampler.h"
#include "yarn/yarn_io.h"

namespace knit {
namespace {

using json = nlohmann::json;

/// The smallest repeat of a chart that is one repeat of the tiled patch, as a pattern of that
/// size.
Pattern smallestRepeat(Pattern p) {
  p.repeatRows = p.repeatCols = 0;
  p.findSmallestTilingRepeat();
  Pattern r;
  r.rows = p.repeatHeight();
  r.cols = p.repeatWidth();
  for (int i = 0; i < r.rows; ++i)
    for (int j = 0; j < r.cols; ++j) r.cells.push_back(p.at(i, j));
  return r;
}

bool hasBothTypes(const Pattern& p) {
  return std::count(p.cells.begin(), p.cells.end(), Stitch::Knit) > 0 &&
         std::count(p.cells.begin(), p.cells.end(), Stitch::Purl) > 0;
}

Eigen::Vector3d hsvToRgb(double h, double s, double v) {
  const double c = v * s, hp = h / 60.0, x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  Eigen::Vector3d rgb = hp < 1 ? Eigen::Vector3d(c, x, 0) : hp < 2 ? Eigen::Vector3d(x, c, 0)
                      : hp < 3 ? Eigen::Vector3d(0, c, x) : hp < 4 ? Eigen::Vector3d(0, x, c)
                      : hp < 5 ? Eigen::Vector3d(x, 0, c) : Eigen::Vector3d(c, 0, x);
  return rgb.array() + (v - c);
}

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

/// Pinhole projection exactly as the integrator's camera generates rays.
struct Projector {
  Eigen::Vector3d pos, fwd, right, up;
  double tanHalf, aspect;
  int w, h;
  explicit Projector(const CameraSpec& c) {
    pos = c.position;
    fwd = (c.target - c.position).normalized();
    right = fwd.cross(c.up).normalized();
    up = right.cross(fwd);
    tanHalf = std::tan(c.fovDeg * M_PI / 360.0);
    w = c.width, h = c.height;
    aspect = double(w) / h;
  }
  /// Photo pixels, OpenCV convention.
  cv::Point2d project(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - pos;
    const double z = d.dot(fwd);
    const double xn = d.dot(right) / (z * tanHalf * aspect), yn = d.dot(up) / (z * tanHalf);
    return {(xn + 1) / 2 * w - 0.5, (1 - yn) / 2 * h - 0.5};
  }
  /// The point where the ray through pixel (x, y) meets the plane z = 0.
  Eigen::Vector2d onPlane(double x, double y) const {
    const double xn = (2 * (x + 0.5) / w - 1) * tanHalf * aspect, yn = (1 - 2 * (y + 0.5) / h) * tanHalf;
    const Eigen::Vector3d d = fwd + xn * right + yn * up;
    const double t = -pos.z() / d.z();
    return (pos + t * d).head<2>();
  }
};

/// The template of one type: of the stitches of that type at least one stitch inside the
/// photo, the one with the most (`most`) or the fewest 8-neighbours of its own type, then the
/// one nearest the centre; one stitch in size.
cv::Rect pickTemplate(const CaseTruth& t, Stitch type, bool most) {
  std::map<std::pair<int, int>, Stitch> at;
  for (const auto& s : t.stitches) at[{s.row, s.col}] = s.type;
  const cv::Point2d mid(0.5 * (t.size.width - 1), 0.5 * (t.size.height - 1));
  const TruthStitch* best = nullptr;
  int bestSame = 0;
  double bestDist = 1e300;
  for (const auto& s : t.stitches) {
    if (s.type != type) continue;
    if (s.centre.x < t.stitchPx.width || s.centre.y < t.stitchPx.height || s.centre.x > t.size.width - 1 - t.stitchPx.width ||
        s.centre.y > t.size.height - 1 - t.stitchPx.height)
      continue;
    int same = 0;
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        auto it = at.find({s.row + dr, s.col + dc});
        same += (dr || dc) && it != at.end() && it->second == type;
      }
    const double dist = cv::norm(s.centre - mid);
    const bool better = !best || (most ? same > bestSame : same < bestSame) || (same == bestSame && dist < bestDist);
    if (better) best = &s, bestSame = same, bestDist = dist;
  }
  if (!best) throw std::runtime_error(std::string("no ") + (type == Stitch::Knit ? "knit" : "purl") +
                                      " stitch lies a stitch inside the photo for a template");
  return cv::Rect(int(std::lround(best->centre.x - 0.5 * t.stitchPx.width)), int(std::lround(best->centre.y - 0.5 * t.stitchPx.height)),
                  int(std::lround(t.stitchPx.width)), int(std::lround(t.stitchPx.height)));
}

/// One template per type (Sec. 4.2's advice: a stitch that looks like the others of its
/// type): the stitch with the most 8-neighbours of its own type.
void chooseTemplates(CaseTruth& t) {
  t.knitTemplate = pickTemplate(t, Stitch::Knit, true);
  t.purlTemplate = pickTemplate(t, Stitch::Purl, true);
}

}  // namespace

BenchPreset BenchPreset::full() { return BenchPreset{}; }

BenchPreset BenchPreset::evaluation() {
  BenchPreset p;
  p.name = "eval";
  p.families = true;
  return p;
}

BenchPreset BenchPreset::ci() {
  BenchPreset p;
  p.name = "ci";
  p.maxRepeat = 4;
  p.minRepeats = 2;
  p.maxRepeats = 3;
  p.minStitches = 6;
  p.maxSide = 360;
  p.stitchPxMin = 30;
  p.stitchPxMax = 34;
  p.maxRotationDeg = 8;
  p.maxTiltDeg = 4;
  p.maxStitchJitter = 0.04;
  p.maxRowJitter = 0.04;
  p.maxNoise = 0.01;
  p.maxBlurPx = 0.6;
  p.maxExposureEv = 0.4;
  p.spp = 4;
  return p;
}

ScanCase drawCase(const BenchPreset& P, uint64_t seed, int index) {
  ScanCase c;
  c.index = index;
  c.seed = deriveSeed(seed, uint64_t(index));
  Rng rng(c.seed, 0x62656e6368ull);

  // The chart: a named pattern or a random knit-purl repeat with both stitch types.
  std::vector<std::string> named;
  for (const auto& n : patternNames()) {
    const Pattern r = smallestRepeat(namedPattern(n));
    if (hasBothTypes(r) && r.rows <= P.maxRepeat && r.cols <= P.maxRepeat) named.push_back(n);
  }
  const double family = P.families ? rng.uniform() : 1.0;  // [0, 0.6): rib, welt, check
  if (family < 0.6) {
    Pattern p;
    char name[32];
    if (family < 0.2) {
      // A rib k a p b: one row; 1 x N.
      const int a = rng.uniformInt(1, 8), b = rng.uniformInt(1, 8);
      p.rows = 1;
      p.cols = a + b;
      for (int j = 0; j < p.cols; ++j) p.cells.push_back(j < a ? Stitch::Knit : Stitch::Purl);
      std::snprintf(name, sizeof name, "rib k%d p%d", a, b);
    } else if (family < 0.4) {
      // A welt: a knit rows, then b purl rows; N x 1, clean horizontal bands.
      const int a = rng.uniformInt(1, 6), b = rng.uniformInt(1, 6);
      p.rows = a + b;
      p.cols = 1;
      for (int i = 0; i < p.rows; ++i) p.cells.push_back(i < a ? Stitch::Knit : Stitch::Purl);
      std::snprintf(name, sizeof name, "welt %d/%d", a, b);
    } else {
      // A check of a x b blocks (rows x columns), knit and purl alternating.
      const int a = rng.uniformInt(2, 5), b = rng.uniformInt(2, 5);
      p.rows = 2 * a;
      p.cols = 2 * b;
      for (int i = 0; i < p.rows; ++i)
        for (int j = 0; j < p.cols; ++j) p.cells.push_back((i / a + j / b) % 2 == 0 ? Stitch::Knit : Stitch::Purl);
      std::snprintf(name, sizeof name, "check %dx%d", a, b);
    }
    c.patternName = name;
    c.repeat = smallestRepeat(p);
  } else if (!named.empty() && rng.uniform() < (P.families ? 0.5 : P.namedShare)) {
    c.patternName = named[rng.uniformInt(0, int(named.size()) - 1)];
    c.repeat = smallestRepeat(namedPattern(c.patternName));
  } else {
    c.patternName = "random";
    for (int attempt = 0;; ++attempt) {
      Pattern p;
      p.rows = rng.uniformInt(1, P.maxRepeat);
      p.cols = rng.uniformInt(1, P.maxRepeat);
      for (int i = 0; i < p.rows * p.cols; ++i) p.cells.push_back(rng.uniform() < 0.5 ? Stitch::Knit : Stitch::Purl);
      // Kept only where no shorter period holds even within the chart (the view's meaning,
      // stricter than the tiling's), so that the chart is its own smallest repeat either way.
      Pattern view = p;
      view.findSmallestRepeatOfView();
      const Pattern r = smallestRepeat(p);
      if (hasBothTypes(r) && view.repeatRows == p.rows && view.repeatCols == p.cols) {
        c.repeat = r;
        break;
      }
      if (attempt > 1000) throw std::runtime_error("could not draw a random chart");
    }
  }

  // How many repeats are shown, and the photo's size.
  // The yarn: the Appendix 5.B sampler's draw, with its hair thinned. The sampler's flyaway
  // ranges are those of yarn close-ups (12 um per pixel); at the 0.1-0.3 mm per pixel of a
  // fabric photo its loop flyaways (reaching up to 30 yarn radii out) and hair densities cover
  // every stitch: a drawn 6-ply yarn gave 66814 flyaways against 15648 fibers and no visible
  // stitch. So the count is scaled by U(0.1, 0.5) and the loop distance kept below 2 radii.
  YarnParams yarn = sampleYarnParams(deriveSeed(c.seed, 1));
  yarn.flyaways.count = std::max(1, int(std::lround(yarn.flyaways.count * rng.uniform(0.1, 0.5))));
  yarn.flyaways.loopDistanceMean = std::min(yarn.flyaways.loopDistanceMean, rng.uniform(0.8, 2.0));
  yarn.flyaways.loopDistanceStd = std::min(yarn.flyaways.loopDistanceStd, 0.3);
  // Level of detail: at the 0.1-0.3 mm voxels of a fabric photo a fiber is far below a voxel,
  // so a ply of more than 64 fibers is modeled by 64 thicker ones of the same total cross-section
  // (the same volume fraction, hence the same density grid), which bounds the build time. The
  // extinction per volume fraction falls as 1 / fiber radius (integrator.h), so the density
  // scale makes up for it and the medium keeps its optical density.
  double densityScale = 1;
  if (yarn.fibersPerPly > 64) {
    const double f = std::sqrt(double(yarn.fibersPerPly) / 64);
    densityScale = f;
    yarn.fiberRadiusX *= f;
    yarn.fiberRadiusY *= f;
    yarn.fibersPerPly = 64;
  }
  // Hair and loop lengths up to 35 mm would reach across several stitches.
  yarn.flyaways.hairLength = std::min(yarn.flyaways.hairLength, rng.uniform(0.5, 2.0));
  yarn.flyaways.loopLength = std::min(yarn.flyaways.loopLength, rng.uniform(1.0, 6.0));
  const double R = yarn.yarnRadius();
  const double wMm = R * rng.uniform(5.0, 6.0), hMm = wMm * rng.uniform(0.78, 0.84);
  c.repeatsX = std::max(rng.uniformInt(P.minRepeats, P.maxRepeats), (P.minStitches + c.repeat.cols - 1) / c.repeat.cols);
  c.repeatsY = std::max(rng.uniformInt(P.minRepeats, P.maxRepeats), (P.minStitches + c.repeat.rows - 1) / c.repeat.rows);
  if (P.families && rng.uniform() < 0.5) {
    // Not whole repeats: the smallest repeat does not divide the shown count.
    if (c.repeat.cols > 1) c.extraX = rng.uniformInt(1, c.repeat.cols - 1);
    if (c.repeat.rows > 1) c.extraY = rng.uniformInt(1, c.repeat.rows - 1);
  }
  c.rotationDeg = rng.uniform(-P.maxRotationDeg, P.maxRotationDeg);
  c.tiltDeg = rng.uniform(0, P.maxTiltDeg);
  double sx = rng.uniform(P.stitchPxMin, P.stitchPxMax);
  double W = 0, H = 0;
  auto frame = [&]() {
    // Whole stitches shown, plus the half templates at the borders and some slack; the frame
    // grows so that the upright crop after alignment still holds them.
    const double W0 = (c.repeatsX * c.repeat.cols + c.extraX + 1.3) * sx,
                 H0 = (c.repeatsY * c.repeat.rows + c.extraY + 1.3) * sx * hMm / wMm;
    const double t = std::abs(c.rotationDeg) * M_PI / 180, co = std::cos(t), si = std::sin(t);
    const double k = std::min(W0 / (W0 * co + H0 * si), H0 / (W0 * si + H0 * co));
    W = W0 / k, H = H0 / k;
    return std::max(W, H) / P.maxSide;
  };
  for (double over = frame(); over > 1; over = frame()) {
    if (sx / over >= P.stitchPxMin) {
      sx /= over;
      continue;
    }
    // Too many stitches for the image: show fewer repeats along the longer side, down to the
    // minimum; beyond that the stitches get smaller.
    int& more = W >= H ? c.repeatsX : c.repeatsY;
    const int fewest = std::max(P.minRepeats, (P.minStitches + (W >= H ? c.repeat.cols : c.repeat.rows) - 1) /
                                                  (W >= H ? c.repeat.cols : c.repeat.rows));
    if (more > fewest) --more;
    else {
      // Never below 0.8 of the smallest stitch: the image may then exceed maxSide.
      sx = std::max(sx / over, 0.8 * P.stitchPxMin);
      frame();
      break;
    }
  }
  c.stitchPx = sx;
  const int width = std::max(64, int(std::lround(W))), height = std::max(64, int(std::lround(H)));

  // Camera: a field of view of a phone's main lens to a short tele (so the distance follows
  // from the frame), in-plane rotation (the up vector), mild perspective (an off-axis eye).
  const double mmPerPx = wMm / sx;
  const double frameW = width * mmPerPx, frameH = height * mmPerPx;
  const double fov = rng.uniform(8.0, 25.0);
  const double D = 0.5 * frameH / std::tan(0.5 * fov * M_PI / 180);
  const double t = std::abs(c.rotationDeg) * M_PI / 180;
  const double coverW = frameW * std::cos(t) + frameH * std::sin(t), coverH = frameW * std::sin(t) + frameH * std::cos(t);
  Irregularity irr;
  irr.stitchJitter = rng.uniform(0, P.maxStitchJitter);
  irr.rowJitter = rng.uniform(0, P.maxRowJitter);
  irr.seed = deriveSeed(c.seed, 2);
  const int patchCols = std::min(400, int(std::ceil(coverW / wMm * 1.15)) + 4);
  const int patchRows = std::min(400, int(std::ceil(coverH / hMm * 1.15)) + 4);
  const Eigen::Vector3d target(0.5 * patchCols * wMm, 0.5 * patchRows * hMm, 0);
  const double phi = c.tiltDeg * M_PI / 180, beta = rng.uniform(0, 2 * M_PI);
  const Eigen::Vector3d eye = target + D * Eigen::Vector3d(std::sin(phi) * std::cos(beta), std::sin(phi) * std::sin(beta), std::cos(phi));
  const double rot = c.rotationDeg * M_PI / 180;
  const Eigen::Vector3d up(-std::sin(rot), std::cos(rot), 0);

  // Light and colour.
  const double elev = rng.uniform(35, 75) * M_PI / 180, azim = rng.uniform(0, 2 * M_PI);
  const Eigen::Vector3d sun(std::cos(elev) * std::cos(azim), std::cos(elev) * std::sin(azim), std::sin(elev));
  const double irradiance = rng.uniform(2.0, 3.0), env = rng.uniform(0.2, 0.4);
  const Eigen::Vector3d albedo = hsvToRgb(rng.uniform(0, 360), rng.uniform(0.2, 0.8), rng.uniform(0.5, 0.95));

  c.sensor.exposureEv = rng.uniform(-P.maxExposureEv, P.maxExposureEv);
  c.sensor.blurSigmaPx = rng.uniform(0, P.maxBlurPx);
  c.sensor.noiseSigma = rng.uniform(0, P.maxNoise);
  c.sensor.seed = deriveSeed(c.seed, 3);

  json chart = json::array();
  for (const auto& row : c.repeat.chartRows()) chart.push_back(row);
  json scene = {
      {"camera", {{"position", vec(eye)}, {"target", vec(target)}, {"up", vec(up)}, {"fov_deg", fov},
                  {"resolution", {width, height}}}},
      {"integrator", {{"spp", P.spp}, {"max_depth", 32}, {"rr_depth", 4}, {"seed", c.seed % 1000003}}},
      {"lights", json::array({{{"type", "sun"}, {"direction", vec(sun)}, {"irradiance", {irradiance, irradiance * 0.97, irradiance * 0.92}}},
                              {{"type", "environment"}, {"radiance", {env, env * 1.04, env * 1.12}}}})},
      {"objects", json::array({{{"type", "knit_patch"},
                                {"pattern", chart},
                                {"stitches", {patchCols, patchRows}},
                                {"stitch_width_mm", wMm},
                                {"stitch_height_mm", hMm},
                                {"irregularity", {{"stitch_jitter", irr.stitchJitter}, {"row_jitter", irr.rowJitter}, {"seed", irr.seed}}},
                                {"yarn", json::parse(yarnParamsJson(yarn))},
                                {"albedo", vec(albedo)},
                                {"roughness", rng.uniform(0.2, 0.35)},
                                {"density_scale", densityScale},
                                {"voxel_size_mm", "auto"}},
                               {{"type", "ground"}, {"height_mm", -4 * R}, {"albedo", {0.3, 0.3, 0.32}}}})}};
  c.sceneJson = scene.dump(2) + "\n";
  c.scene = parseScene(c.sceneJson, "scene.json");
  return c;
}

Film renderCase(const ScanCase& c, const ProgressFn& progress) {
  // The case's film and medium against the memory budget, as knitrender checks a scene.
  Scene scene = c.scene;
  fitMemoryBudget(scene, false, false);
  FiberVolume volume = buildFiberVolume(scene, progress);
  RenderOptions ro;
  ro.progress = progress;
  return renderScene(scene.renderSpec(), volume, ro);
}

void exportCaseToMitsuba(const ScanCase& c, const std::filesystem::path& dir, const ProgressFn& progress) {
  Scene scene = c.scene;
  scene.object.phaseFunction = PhaseKind::Sggx;
  scene.object.isotropicExtinction = false;
  fitMemoryBudget(scene, false, false);
  const FiberVolume volume = buildFiberVolume(scene, progress);
  exportMitsuba(scene, volume, dir);
}

cv::Mat readExternalRender(const ScanCase& c, const std::filesystem::path& file) {
  const Film f = readImage(file);
  if (f.width != c.scene.camera.width || f.height != c.scene.camera.height)
    throw InputError(file.string(), "", "a linear render of the case's camera, " + std::to_string(c.scene.camera.width) + "x" +
                                            std::to_string(c.scene.camera.height) + " pixels, got " + std::to_string(f.width) + "x" +
                                            std::to_string(f.height));
  return filmToMat(f);
}

CaseTruth computeTruth(const Scene& scene, const Pattern& repeat, double band) {
  CaseTruth t;
  const Projector cam(scene.camera);
  const FiberObject& obj = scene.object;
  const Pattern patch = obj.pattern();
  const PatchWarp warp = obj.warp();
  const double w = obj.stitchWidthMm, h = obj.stitchHeightMm;
  t.size = cv::Size(scene.camera.width, scene.camera.height);
  t.repeatRows = repeat.rows;
  t.repeatCols = repeat.cols;

  const cv::Point2d mid(0.5 * (t.size.width - 1), 0.5 * (t.size.height - 1));
  double bestDist = 1e300;
  for (int r = 0; r < patch.rows; ++r)
    for (int col = 0; col < patch.cols; ++col) {
      const Eigen::Vector2d q = warp.stitchCentre(r, col);
      const cv::Point2d p = cam.project(Eigen::Vector3d(q.x(), q.y(), 0));
      if (p.x < -0.5 || p.y < -0.5 || p.x > t.size.width - 0.5 || p.y > t.size.height - 0.5) continue;
      t.stitches.push_back({r, col, patch.at(r, col), p});
      const double d = cv::norm(p - mid);
      if (d < bestDist) {
        // The stitch's extent in pixels where it is nearest the centre.
        bestDist = d;
        const Eigen::Vector3d c3((col + 0.5) * w, (r + 0.5) * h, 0);
        const cv::Point2d dx = cam.project(c3 + Eigen::Vector3d(0.5 * w, 0, 0)) - cam.project(c3 - Eigen::Vector3d(0.5 * w, 0, 0));
        const cv::Point2d dy = cam.project(c3 + Eigen::Vector3d(0, 0.5 * h, 0)) - cam.project(c3 - Eigen::Vector3d(0, 0.5 * h, 0));
        t.stitchPx = cv::Size2d(cv::norm(dx), cv::norm(dy));
        t.gridAngleDeg = std::atan2(-dx.y, dx.x) * 180 / M_PI;
      }
    }

  t.mask.create(t.size, CV_8U);
  for (int y = 0; y < t.size.height; ++y) {
    uint8_t* m = t.mask.ptr<uint8_t>(y);
    for (int x = 0; x < t.size.width; ++x) {
      const Eigen::Vector2d p = warp.invert(cam.onPlane(x, y));
      const double u = p.x() / w, v = p.y() / h;
      const int col = int(std::floor(u)), row = int(std::floor(v));
      if (col < 0 || row < 0 || col >= patch.cols || row >= patch.rows) {
        m[x] = kMaskIgnore;
        continue;
      }
      const Stitch s = patch.at(row, col);
      const double fu = u - col, fv = v - row;
      const bool edge = (fu < band && col > 0 && patch.at(row, col - 1) != s) ||
                        (fu > 1 - band && col + 1 < patch.cols && patch.at(row, col + 1) != s) ||
                        (fv < band && row > 0 && patch.at(row - 1, col) != s) ||
                        (fv > 1 - band && row + 1 < patch.rows && patch.at(row + 1, col) != s);
      m[x] = edge ? kMaskBand : uint8_t(s == Stitch::Purl);
    }
  }
  chooseTemplates(t);
  return t;
}

cv::Mat filmToMat(const Film& f) {
  cv::Mat m(f.height, f.width, CV_32FC3);
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x) {
      const Rgb& p = f.at(x, y);
      m.at<cv::Vec3f>(y, x) = cv::Vec3f(p[2], p[1], p[0]);
    }
  return m;
}

void applySensor(cv::Mat& img, const SensorEffects& s, CaseTruth& truth) {
  Rng rng(s.seed, 0x73656e73ull);
  img *= std::pow(2.0, s.exposureEv);
  if (s.occludedShare > 0 && !truth.stitches.empty()) {
    // Grey discs over a share of the stitches (lint, a finger, a label), chosen at random.
    std::vector<int> order(truth.stitches.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
    for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.uniformInt(0, int(i) - 1)]);
    const int n = int(std::lround(s.occludedShare * order.size()));
    const int radius = int(std::lround(0.55 * std::min(truth.stitchPx.width, truth.stitchPx.height)));
    for (int i = 0; i < n; ++i) {
      const cv::Point c(int(std::lround(truth.stitches[order[i]].centre.x)), int(std::lround(truth.stitches[order[i]].centre.y)));
      const float g = float(rng.uniform(0.05, 0.4));
      cv::circle(img, c, radius, cv::Scalar(g, g, g * 1.05), cv::FILLED, cv::LINE_AA);
      cv::circle(truth.mask, c, radius + 1, cv::Scalar(kMaskIgnore), cv::FILLED);
    }
  }
  if (s.blurSigmaPx > 0) cv::GaussianBlur(img, img, cv::Size(), s.blurSigmaPx);
  if (s.noiseSigma > 0)
    for (int y = 0; y < img.rows; ++y)
      for (auto* p = img.ptr<cv::Vec3f>(y), *e = p + img.cols; p != e; ++p)
        for (int c = 0; c < 3; ++c)
          (*p)[c] += float(s.noiseSigma * std::sqrt(0.1 + std::max(0.0f, (*p)[c])) * rng.normal());
}

cv::Mat toneMap(const cv::Mat& img) {
  cv::Mat out(img.size(), CV_8UC3);
  for (int y = 0; y < img.rows; ++y) {
    const cv::Vec3f* p = img.ptr<cv::Vec3f>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x)
      for (int c = 0; c < 3; ++c) o[x][c] = cv::saturate_cast<uint8_t>(std::lround(255.0f * displayValue(std::max(0.0f, p[x][c]))));
  }
  return out;
}

void transformCase(cv::Mat& img, CaseTruth& t, const cv::Mat& A, cv::Size out) {
  cv::Mat warped, mask;
  cv::warpAffine(img, warped, A, out, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  cv::warpAffine(t.mask, mask, A, out, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(kMaskIgnore));
  img = warped;
  t.mask = mask;
  const double s = std::sqrt(std::abs(cv::determinant(A.colRange(0, 2))));
  std::vector<TruthStitch> kept;
  for (auto st : t.stitches) {
    const cv::Point2d p = st.centre;
    st.centre = cv::Point2d(A.at<double>(0, 0) * p.x + A.at<double>(0, 1) * p.y + A.at<double>(0, 2),
                            A.at<double>(1, 0) * p.x + A.at<double>(1, 1) * p.y + A.at<double>(1, 2));
    if (st.centre.x >= -0.5 && st.centre.y >= -0.5 && st.centre.x <= out.width - 0.5 && st.centre.y <= out.height - 0.5) kept.push_back(st);
  }
  t.stitches = kept;
  t.stitchPx = cv::Size2d(t.stitchPx.width * s, t.stitchPx.height * s);
  // The rotation part of A turns the rows by -atan2(A10, A00) in image (y down) terms.
  t.gridAngleDeg = std::remainder(t.gridAngleDeg - std::atan2(A.at<double>(1, 0), A.at<double>(0, 0)) * 180 / M_PI, 360.0);
  t.size = out;
  chooseTemplates(t);
}

cv::Mat truthOverlay(const cv::Mat& photo, const CaseTruth& t) {
  cv::Mat out = photo.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x)
      if (t.mask.at<uint8_t>(y, x) > 1) out.at<cv::Vec3b>(y, x) /= 3;
  const int r = std::max(2, int(0.08 * t.stitchPx.width));
  for (const auto& s : t.stitches)
    cv::circle(out, cv::Point(int(std::lround(s.centre.x)), int(std::lround(s.centre.y))), r,
               s.type == Stitch::Knit ? cv::Scalar(40, 40, 230) : cv::Scalar(230, 120, 30), cv::FILLED, cv::LINE_AA);
  cv::rectangle(out, t.knitTemplate, cv::Scalar(40, 40, 230), 2);
  cv::rectangle(out, t.purlTemplate, cv::Scalar(230, 120, 30), 2);
  return out;
}

void writeTruth(const std::filesystem::path& dir, const CaseTruth& t, const ScanCase* c) {
  auto rect = [](const cv::Rect& r) { return json::array({r.x, r.y, r.width, r.height}); };
  json stitches = json::array();
  for (const auto& s : t.stitches)
    stitches.push_back({s.row, s.col, s.type == Stitch::Knit ? "K" : "P", std::round(s.centre.x * 100) / 100, std::round(s.centre.y * 100) / 100});
  json j = {{"width", t.size.width},
            {"height", t.size.height},
            {"pixel_convention", "opencv: the centre of pixel (0, 0) is (0, 0)"},
            {"stitch_px", {t.stitchPx.width, t.stitchPx.height}},
            {"grid_angle_deg", t.gridAngleDeg},
            {"renderer", t.renderer},
            {"repeat", {{"rows", t.repeatRows}, {"cols", t.repeatCols}}},
            {"templates", {{"knit", rect(t.knitTemplate)}, {"purl", rect(t.purlTemplate)}}},
            {"mask", "mask.png"},
            {"mask_values", {{"knit", 0}, {"purl", 1}, {"transition_band", kMaskBand}, {"off_patch_or_occluded", kMaskIgnore}}},
            {"stitches_row_col_type_x_y", stitches}};
  if (c) {
    json chart = json::array();
    for (const auto& row : c->repeat.chartRows()) chart.push_back(row);
    j["case"] = {{"index", c->index}, {"pattern", c->patternName}, {"repeat_chart_bottom_row_first", chart},
                 {"repeats_shown", {c->repeatsX, c->repeatsY}}, {"rotation_deg", c->rotationDeg}, {"tilt_deg", c->tiltDeg},
                 {"stitch_px", c->stitchPx},
                 {"sensor", {{"exposure_ev", c->sensor.exposureEv}, {"blur_sigma_px", c->sensor.blurSigmaPx},
                             {"noise_sigma", c->sensor.noiseSigma}, {"occluded_share", c->sensor.occludedShare}}},
                 {"irregularity", {{"stitch_jitter", c->scene.object.irregularity.stitchJitter},
                                   {"row_jitter", c->scene.object.irregularity.rowJitter}}}};
  }
  if (c) {
    // The scene's hash, as knitrender writes it: a farm counts the case done when it matches.
    char hash[17];
    std::snprintf(hash, sizeof hash, "%016llx", (unsigned long long)c->scene.hash);
    j["scene_hash"] = hash;
  }
  // truth.json is renamed last, so that a case with a truth.json has all its files.
  AtomicFile mask(dir / "mask.png");
  if (!cv::imwrite(mask.tempPath().string(), t.mask)) throw std::runtime_error((dir / "mask.png").string() + ": cannot write");
  mask.commit();
  writeFileAtomically(dir / "truth.json", j.dump(1) + "\n");
}

CaseTruth readTruth(const std::filesystem::path& dir) {
  const std::string file = (dir / "truth.json").string();
  const json j = parseJson(readTextFile(file, "truth.json of knitbench generate"), file);
  CaseTruth t;
  try {
    // Integers read exactly, each in the range knitbench writes (no wrap modulo 2^32).
    auto integer = [&](const json& v, const std::string& where, long long lo, long long hi) {
      return int(jsonInteger(v, file, where, lo, hi));
    };
    constexpr int kMaxSide = 16384;  // knitrender's largest image
    t.size = cv::Size(integer(j.at("width"), "/width", 1, kMaxSide), integer(j.at("height"), "/height", 1, kMaxSide));
    t.stitchPx = cv::Size2d(j.at("stitch_px").at(0).get<double>(), j.at("stitch_px").at(1).get<double>());
    t.gridAngleDeg = j.at("grid_angle_deg").get<double>();
    if (j.contains("renderer")) t.renderer = j.at("renderer").get<std::string>();
    t.repeatRows = integer(j.at("repeat").at("rows"), "/repeat/rows", 1, kMaxPatternSide);
    t.repeatCols = integer(j.at("repeat").at("cols"), "/repeat/cols", 1, kMaxPatternSide);
    auto rect = [&](const char* k) {
      const json& r = j.at("templates").at(k);
      const std::string at = std::string("/templates/") + k + "/";
      return cv::Rect(integer(r.at(0), at + "0", 0, kMaxSide), integer(r.at(1), at + "1", 0, kMaxSide),
                      integer(r.at(2), at + "2", 1, kMaxSide), integer(r.at(3), at + "3", 1, kMaxSide));
    };
    t.knitTemplate = rect("knit");
    t.purlTemplate = rect("purl");
    const json& stitches = j.at("stitches_row_col_type_x_y");
    for (size_t i = 0; i < stitches.size(); ++i) {
      const json& s = stitches.at(i);
      const std::string at = "/stitches_row_col_type_x_y/" + std::to_string(i) + "/";
      t.stitches.push_back({integer(s.at(0), at + "0", 0, kMaxPatternSide - 1), integer(s.at(1), at + "1", 0, kMaxPatternSide - 1),
                            s.at(2).get<std::string>() == "P" ? Stitch::Purl : Stitch::Knit,
                            cv::Point2d(s.at(3).get<double>(), s.at(4).get<double>())});
    }
  } catch (const json::exception& e) {
    throw InputError(file, "", std::string("expected the keys of knitbench's truth.json: ") + e.what());
  }
  const std::string maskFile = (dir / "mask.png").string();
  t.mask = cv::imread(maskFile, cv::IMREAD_UNCHANGED);
  if (t.mask.empty() || t.mask.type() != CV_8U || t.mask.size() != t.size)
    throw InputError(maskFile, "", "expected an 8-bit one-channel mask of " + std::to_string(t.size.width) + "x" +
                                       std::to_string(t.size.height) + " pixels");
  return t;
}

cv::Rect contextTemplate(const CaseTruth& t, Stitch type) { return pickTemplate(t, type, false); }

}  // namespace knit
