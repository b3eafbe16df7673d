#include "analysis/alignment.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "core/progress.h"

namespace knit {

namespace {
constexpr int kBins = 360;  // 0.5 degree bins over [0, 180)
}

namespace {
/// The photo in grey (float), smoothed by a Gaussian of 1 px against pixel noise.
cv::Mat smoothedGray(const cv::Mat& image) {
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else
    gray = image;
  gray.convertTo(gray, CV_32F);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 1.0);
  return gray;
}

/// Power of a profile (a row or column of means) at periods in [lo, hi] pixels: the DFT of the
/// mean-free profile, summed over those frequencies.
double bandPower(const cv::Mat& profile, double lo, double hi) {
  cv::Mat p = profile.reshape(1, 1).clone();
  p -= cv::mean(p)[0];
  cv::Mat spec;
  cv::dft(p, spec, cv::DFT_COMPLEX_OUTPUT);
  const int n = p.cols;
  double power = 0;
  for (int k = 1; k <= n / 2; ++k) {
    const double period = double(n) / k;
    if (period < lo || period > hi) continue;
    const cv::Vec2f c = spec.at<cv::Vec2f>(0, k);
    power += double(c[0]) * c[0] + double(c[1]) * c[1];
  }
  return power;
}
}  // namespace

Alignment estimateAlignment(const cv::Mat& image, double maxAngleDeg, cv::Size2d stitch, const std::function<bool()>& keepGoing) {
  auto check = [&] {
    if (keepGoing && !keepGoing()) throw Cancelled{};
  };
  cv::Mat gray = smoothedGray(image), gx, gy;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  // Histogram of oriented gradients over the centred disc (one cell: the whole fabric).
  std::vector<double> h(kBins, 0.0);
  const double cx = 0.5 * (image.cols - 1), cy = 0.5 * (image.rows - 1);
  const double r2 = std::pow(0.5 * std::min(image.cols, image.rows) - 2, 2);
  for (int y = 1; y < image.rows - 1; ++y)
    for (int x = 1; x < image.cols - 1; ++x) {
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > r2) continue;
      const double dx = gx.at<float>(y, x), dy = gy.at<float>(y, x);
      const double mag = std::hypot(dx, dy);
      if (mag <= 0) continue;
      double a = std::atan2(dy, dx) * 180.0 / M_PI;  // (-180, 180]
      a = std::fmod(a + 360.0, 180.0) * (kBins / 180.0);
      const int b0 = int(a) % kBins, b1 = (b0 + 1) % kBins;
      const double t = a - std::floor(a);
      h[b0] += (1 - t) * mag;
      h[b1] += t * mag;
    }
  // Coarse: the dominant direction of the histogram folded to 90 degrees (a grid has two
  // perpendicular directions), smoothed over +-10 degrees. Gradient angles use image axes (y
  // down), so a grid turned counter-clockwise turns its histogram the other way.
  const int quarter = kBins / 2, maxShift = int(std::round(maxAngleDeg * kBins / 180.0));
  std::vector<double> folded(quarter);
  for (int b = 0; b < quarter; ++b) folded[b] = h[b] + h[b + quarter];
  const int win = kBins / 36;
  double best = -1;
  int coarse = 0;
  for (int s = -maxShift; s <= maxShift; ++s) {
    double v = 0;
    for (int k = -win; k <= win; ++k) v += folded[((s + k) % quarter + quarter) % quarter];
    if (v > best) best = v, coarse = s;
  }
  // Fine: the rotation at which the wales (or courses) line up with an image axis, judged by
  // the column-mean (row-mean) profile of the central square: 1 degree steps over the whole
  // range, then 0.1 degree steps around the best.
  const int side = int(std::min(image.cols, image.rows) / std::sqrt(2.0));
  const bool banded = stitch.width > 0 && stitch.height > 0;
  struct Profiles {
    double colVar, rowVar, colBand, rowBand;
  };
  auto profiles = [&](double deg) {
    cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(float(cx), float(cy)), deg, 1.0);
    R.at<double>(0, 2) -= cx - 0.5 * side;
    R.at<double>(1, 2) -= cy - 0.5 * side;
    cv::Mat rot, colMean, rowMean;
    cv::warpAffine(gray, rot, R, cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::reduce(rot, colMean, 0, cv::REDUCE_AVG);
    cv::reduce(rot, rowMean, 1, cv::REDUCE_AVG);
    cv::Scalar m1, s1, m2, s2;
    cv::meanStdDev(colMean, m1, s1);
    cv::meanStdDev(rowMean, m2, s2);
    Profiles p{s1[0] * s1[0], s2[0] * s2[0], 0, 0};
    if (banded) {
      // Wales repeat every stitch width along a row, courses every stitch height; a chart's
      // motifs (diagonals, blocks) and the lattice's diagonals have other periods.
      p.colBand = bandPower(colMean, 0.8 * stitch.width, 1.3 * stitch.width);
      p.rowBand = bandPower(rowMean, 0.8 * stitch.height, 1.3 * stitch.height);
    }
    return p;
  };
  // A grid turned counter-clockwise by t is made upright by rotating the image by -t.
  std::vector<double> angles;
  std::vector<Profiles> prof;
  for (double t = -std::floor(maxAngleDeg); t <= maxAngleDeg + 1e-9; t += 1.0) {
    check();
    angles.push_back(t);
    prof.push_back(profiles(-t));
  }
  auto median = [&](double Profiles::*field) {
    std::vector<double> v;
    for (const auto& p : prof) v.push_back(p.*field);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return std::max(1e-12, v[v.size() / 2]);
  };
  const double colMed = median(&Profiles::colVar), rowMed = median(&Profiles::rowVar);
  double bestDeg = 0, bestS = -1;
  bool useCols = true;
  if (banded) {
    // Wales and courses line up at once only at the grid's angle; a family of diagonal lattice
    // lines, or a chart's diagonal motif, lines up with one axis alone (its band power can be
    // 40 times the median while the other axis stays below it). So the geometric mean of both
    // band powers decides among the angles where both exceed their medians, and elsewhere only
    // if there is no such angle.
    const double cb = median(&Profiles::colBand), rb = median(&Profiles::rowBand);
    double anyS = -1, anyDeg = 0;
    bool anyCols = true;
    for (size_t i = 0; i < angles.size(); ++i) {
      const double c = prof[i].colBand / cb, r = prof[i].rowBand / rb, g = std::sqrt(c * r);
      // The finer search then follows the sharper of the two profiles.
      const bool cols = prof[i].colVar / colMed >= prof[i].rowVar / rowMed;
      if (g > anyS) anyS = g, anyDeg = angles[i], anyCols = cols;
      if (std::min(c, r) >= 1 && g > bestS) bestS = g, bestDeg = angles[i], useCols = cols;
    }
    if (bestS < 0) bestS = anyS, bestDeg = anyDeg, useCols = anyCols;
  } else {
    for (size_t i = 0; i < angles.size(); ++i) {
      if (prof[i].colVar / colMed > bestS) bestS = prof[i].colVar / colMed, bestDeg = angles[i], useCols = true;
      if (prof[i].rowVar / rowMed > bestS) bestS = prof[i].rowVar / rowMed, bestDeg = angles[i], useCols = false;
    }
  }
  const bool fromHistogram = bestS < 1.5;
  if (fromHistogram) {
    // No profile stands out (fabric without clear wales or courses): the histogram's estimate.
    bestDeg = -coarse * 180.0 / kBins;
  } else {
    // Around the best whole degree, the variance of the sharper profile (its every period)
    // places the angle to 0.1 degree.
    const double c0 = bestDeg, reach = banded ? 1.5 : 1.0;
    double best = -1;
    for (double t = c0 - reach; t <= c0 + reach + 1e-9; t += 0.1) {
      check();
      const Profiles p = profiles(-t);
      const double v = useCols ? p.colVar : p.rowVar;
      if (v > best) best = v, bestDeg = t;
    }
  }
  Alignment a;
  a.angleDeg = bestDeg;
  a.method = fromHistogram ? AlignmentMethod::Histogram : AlignmentMethod::Profiles;
  a.size = image.size();
  a.rotation = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 0);
  return a;
}

cv::Rect moveRectCentre(const cv::Mat& A, const cv::Rect& r) {
  const double cx = r.x + 0.5 * r.width, cy = r.y + 0.5 * r.height;
  const double x = A.at<double>(0, 0) * cx + A.at<double>(0, 1) * cy + A.at<double>(0, 2);
  const double y = A.at<double>(1, 0) * cx + A.at<double>(1, 1) * cy + A.at<double>(1, 2);
  return cv::Rect(int(std::lround(x - 0.5 * r.width)), int(std::lround(y - 0.5 * r.height)), r.width, r.height);
}

std::vector<cv::Point2d> suppressNearPoints(const std::vector<cv::Point2d>& points, double radius, size_t limit) {
  std::vector<cv::Point2d> kept;
  if (!(radius > 0)) return kept;
  std::unordered_map<long long, std::vector<cv::Point2d>> buckets;
  auto key = [](long long bx, long long by) { return bx * 1000003LL + by; };
  const double r2 = radius * radius;
  for (const auto& p : points) {
    if (kept.size() >= limit) break;
    const long long bx = (long long)std::floor(p.x / radius), by = (long long)std::floor(p.y / radius);
    bool near = false;
    for (long long ny = by - 1; ny <= by + 1 && !near; ++ny)
      for (long long nx = bx - 1; nx <= bx + 1 && !near; ++nx) {
        const auto it = buckets.find(key(nx, ny));
        if (it == buckets.end()) continue;
        for (const auto& q : it->second)
          if ((p - q).dot(p - q) < r2) {
            near = true;
            break;
          }
      }
    if (near) continue;
    kept.push_back(p);
    buckets[key(bx, by)].push_back(p);
  }
  return kept;
}

const char* alignmentMethodName(AlignmentMethod m) {
  switch (m) {
    case AlignmentMethod::None: return "none";
    case AlignmentMethod::Lattice: return "lattice";
    case AlignmentMethod::Profiles: return "profiles";
    case AlignmentMethod::Histogram: return "histogram";
  }
  return "none";
}

namespace {

struct Peak {
  cv::Point2d at;
  float value;
};

/// Sub-pixel offset of a local maximum along one axis from its two neighbours (a parabola).
double parabolaOffset(float left, float centre, float right) {
  const double den = double(left) - 2.0 * centre + right;
  return den < 0 ? std::clamp(0.5 * (double(left) - right) / den, -0.5, 0.5) : 0.0;
}

/// Bilinear lookup in a CV_32F image, 0 outside.
double sampleAt(const cv::Mat& m, cv::Point2d p) {
  const int x0 = int(std::floor(p.x)), y0 = int(std::floor(p.y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return 0;
  const double tx = p.x - x0, ty = p.y - y0;
  return (1 - ty) * ((1 - tx) * m.at<float>(y0, x0) + tx * m.at<float>(y0, x0 + 1)) +
         ty * ((1 - tx) * m.at<float>(y0 + 1, x0) + tx * m.at<float>(y0 + 1, x0 + 1));
}

/// The lattice basis (a1, a2) that least-squares fits the displacements near its points
/// i a1 + j a2 (|i|, |j| <= 3, not both 0), starting from `a1`, `a2`; twice, reassigning.
/// Returns the number of displacements used and their residual sum of squares.
struct Refined {
  cv::Point2d a1, a2;
  int used = 0;
  double rss = 0, g00 = 0;  ///< g00: (G^-1)_00 of the normal equations, for a1's variance
};
Refined refineBasis(const std::vector<cv::Point2d>& d, cv::Point2d a1, cv::Point2d a2, double tolerance) {
  Refined r{a1, a2};
  for (int iter = 0; iter < 3; ++iter) {
    const double det = r.a1.x * r.a2.y - r.a2.x * r.a1.y;
    if (std::abs(det) < 1e-9) return r;
    double g[3] = {0, 0, 0}, bx[2] = {0, 0}, by[2] = {0, 0}, rss = 0;
    int used = 0;
    for (const auto& v : d) {
      const double fi = (v.x * r.a2.y - r.a2.x * v.y) / det, fj = (r.a1.x * v.y - v.x * r.a1.y) / det;
      const int i = int(std::lround(fi)), j = int(std::lround(fj));
      if ((i == 0 && j == 0) || std::abs(i) > 3 || std::abs(j) > 3) continue;
      const cv::Point2d e = v - (double(i) * r.a1 + double(j) * r.a2);
      if (e.dot(e) > tolerance * tolerance) continue;
      g[0] += i * i, g[1] += i * j, g[2] += j * j;
      bx[0] += i * v.x, bx[1] += j * v.x, by[0] += i * v.y, by[1] += j * v.y;
      rss += e.dot(e);
      ++used;
    }
    const double gd = g[0] * g[2] - g[1] * g[1];
    if (used < 4 || gd <= 1e-9) return r;
    // (a1.x, a2.x) = G^-1 bx, (a1.y, a2.y) = G^-1 by.
    const double i00 = g[2] / gd, i01 = -g[1] / gd, i11 = g[0] / gd;
    r.a1 = {i00 * bx[0] + i01 * bx[1], i00 * by[0] + i01 * by[1]};
    r.a2 = {i01 * bx[0] + i11 * bx[1], i01 * by[0] + i11 * by[1]};
    r.used = used, r.rss = rss, r.g00 = i00;
  }
  return r;
}

double angleOf(cv::Point2d rowStep) { return -std::atan2(rowStep.y, rowStep.x) * 180.0 / M_PI; }

}  // namespace

Alignment estimateLatticeAlignment(const cv::Mat& image, const std::vector<cv::Rect>& templates, double maxAngleDeg,
                                   const LatticeOptions& o, const std::function<bool()>& keepGoing) {
  auto check = [&] {
    if (keepGoing && !keepGoing()) throw Cancelled{};
  };
  Alignment none;
  none.size = image.size();
  none.rotation = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 0);
  if (templates.empty()) return none;
  const cv::Mat gray = smoothedGray(image);
  double w = 0, h = 0;
  for (const auto& t : templates) w += t.width / double(templates.size()), h += t.height / double(templates.size());
  const double side = std::min(w, h);

  // Every template's matches: local maxima of its normalized cross-correlation, with their
  // sub-pixel offsets, at the template's centre (pixel centres at integers).
  std::vector<Peak> peaks;
  for (const auto& t : templates) {
    check();
    if ((t & cv::Rect(0, 0, gray.cols, gray.rows)) != t || t.width < 3 || t.height < 3 || t.width >= gray.cols ||
        t.height >= gray.rows)
      continue;
    cv::Mat ncc, dil;
    cv::matchTemplate(gray, gray(t), ncc, cv::TM_CCOEFF_NORMED);
    const int r = std::max(1, int(std::lround(0.3 * std::min(t.width, t.height))));
    cv::dilate(ncc, dil, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    for (int y = 1; y + 1 < ncc.rows; ++y)
      for (int x = 1; x + 1 < ncc.cols; ++x) {
        const float v = ncc.at<float>(y, x);
        if (v <= 0 || v < dil.at<float>(y, x)) continue;
        const double ox = parabolaOffset(ncc.at<float>(y, x - 1), v, ncc.at<float>(y, x + 1));
        const double oy = parabolaOffset(ncc.at<float>(y - 1, x), v, ncc.at<float>(y + 1, x));
        peaks.push_back({{x + ox + 0.5 * (t.width - 1), y + oy + 0.5 * (t.height - 1)}, v});
      }
  }
  // One match per stitch: the strongest first, none within half a stitch of a kept one, as
  // many as stitch-sized areas fit where a template's centre can lie.
  std::sort(peaks.begin(), peaks.end(), [](const Peak& a, const Peak& b) { return a.value > b.value; });
  const double area = std::max(0.0, (gray.cols - w) * (gray.rows - h));
  const size_t wanted = size_t(std::max(0.0, std::round(o.peaksPerStitch * area / (w * h))));
  std::vector<cv::Point2d> sortedPoints;
  for (const auto& p : peaks) sortedPoints.push_back(p.at);
  const std::vector<cv::Point2d> kept = suppressNearPoints(sortedPoints, 0.5 * side, wanted);
  if (int(kept.size()) < o.minPeaks) return none;

  // Their displacements within the reach (each pair once for the fit, both ways in the
  // histogram, which is the point set's autocorrelation).
  check();
  const double reach = o.reachStitches * std::max(w, h);
  std::vector<cv::Point2d> disp;
  {
    // Buckets of the reach's size: each match meets the matches of its own and the 8 next buckets.
    std::unordered_map<long long, std::vector<size_t>> buckets;
    auto key = [&](long long bx, long long by) { return bx * 1000003LL + by; };
    auto bucketOf = [&](const cv::Point2d& p) { return std::pair<long long, long long>(std::floor(p.x / reach), std::floor(p.y / reach)); };
    for (size_t i = 0; i < kept.size(); ++i) {
      const auto [bx, by] = bucketOf(kept[i]);
      buckets[key(bx, by)].push_back(i);
    }
    for (size_t i = 0; i < kept.size(); ++i) {
      const auto [bx, by] = bucketOf(kept[i]);
      for (long long ny = by - 1; ny <= by + 1; ++ny)
        for (long long nx = bx - 1; nx <= bx + 1; ++nx) {
          const auto it = buckets.find(key(nx, ny));
          if (it == buckets.end()) continue;
          for (size_t j : it->second) {
            if (j <= i) continue;
            const cv::Point2d d = kept[j] - kept[i];
            if (d.dot(d) <= reach * reach) disp.push_back(d);
          }
        }
    }
  }
  const int half = int(std::ceil(reach)) + 1, n = 2 * half + 1;
  cv::Mat hist = cv::Mat::zeros(n, n, CV_32F);
  for (const auto& d0 : disp)
    for (const cv::Point2d d : {d0, -d0}) {
      const double x = d.x + half, y = d.y + half;
      const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= n || y0 + 1 >= n) continue;
      const float tx = float(x - x0), ty = float(y - y0);
      hist.at<float>(y0, x0) += (1 - tx) * (1 - ty), hist.at<float>(y0, x0 + 1) += tx * (1 - ty);
      hist.at<float>(y0 + 1, x0) += (1 - tx) * ty, hist.at<float>(y0 + 1, x0 + 1) += tx * ty;
    }
  cv::GaussianBlur(hist, hist, cv::Size(0, 0), std::max(0.8, o.spreadStitches * side));
  // The background: the median over the disc of the reach (lattice points cover little of it).
  std::vector<float> inside;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      if (double(x - half) * (x - half) + double(y - half) * (y - half) <= reach * reach) inside.push_back(hist.at<float>(y, x));
  std::nth_element(inside.begin(), inside.begin() + long(inside.size() / 2), inside.end());
  const double background = inside[inside.size() / 2];
  hist -= background;

  // The histogram's peaks: candidate steps of the lattice.
  cv::Mat dil;
  cv::dilate(hist, dil, cv::Mat());
  struct Step {
    cv::Point2d at;
    double value;
  };
  std::vector<Step> steps;
  for (int y = 1; y + 1 < n; ++y)
    for (int x = 1; x + 1 < n; ++x) {
      const float v = hist.at<float>(y, x);
      if (v <= 0 || v < dil.at<float>(y, x)) continue;
      const cv::Point2d d(x - half + parabolaOffset(hist.at<float>(y, x - 1), v, hist.at<float>(y, x + 1)),
                          y - half + parabolaOffset(hist.at<float>(y - 1, x), v, hist.at<float>(y + 1, x)));
      if (std::hypot(d.x, d.y) < 0.5 * side) continue;
      steps.push_back({d, v});
    }
  std::sort(steps.begin(), steps.end(), [](const Step& a, const Step& b) { return a.value > b.value; });
  if (steps.size() > 40) steps.resize(40);

  // Bases whose steps are a stitch wide and high and meet at a right angle, scored by the
  // histogram at their lattice points within the reach.
  struct Basis {
    cv::Point2d a1, a2;
    double score;
  };
  std::vector<Basis> bases;
  const double sinShear = std::sin(o.maxShearDeg * M_PI / 180.0);
  for (const auto& p0 : steps) {
    const cv::Point2d p = p0.at.x >= 0 ? p0.at : -p0.at;  // the row step points right
    const double lp = std::hypot(p.x, p.y);
    if (lp < w / o.stepRange || lp > w * o.stepRange || std::abs(angleOf(p)) > maxAngleDeg + 1) continue;
    for (const auto& q0 : steps) {
      const cv::Point2d q = q0.at.y >= 0 ? q0.at : -q0.at;  // the column step points down
      const double lq = std::hypot(q.x, q.y);
      if (lq < h / o.stepRange || lq > h * o.stepRange) continue;
      if (std::abs(p.dot(q)) > sinShear * lp * lq) continue;
      double score = 0;
      for (int i = -2; i <= 2; ++i)
        for (int j = -2; j <= 2; ++j) {
          if (i == 0 && j == 0) continue;
          const cv::Point2d at = double(i) * p + double(j) * q;
          if (at.dot(at) > reach * reach) continue;
          score += sampleAt(hist, at + cv::Point2d(half, half));
        }
      if (score > 0) bases.push_back({p, q, score});
    }
  }
  if (bases.empty()) return none;
  std::sort(bases.begin(), bases.end(), [](const Basis& a, const Basis& b) { return a.score > b.score; });

  const double tolerance = o.assignStitches * side;
  const Refined best = refineBasis(disp, bases[0].a1, bases[0].a2, tolerance);
  if (best.used < 4) return none;
  Alignment a = none;
  a.method = AlignmentMethod::Lattice;
  a.rowStep = best.a1, a.columnStep = best.a2;
  a.angleDeg = angleOf(best.a1);
  // The standard error of the row step's direction: its variance across the fit, from the
  // residuals (two coordinates per displacement, four unknowns), inflated by sqrt(pairs /
  // matches) since the pairs share their matches' errors.
  const double sigma2 = best.rss / std::max(1, 2 * best.used - 4);
  const double inflation = std::sqrt(double(best.used) / double(kept.size()));
  a.uncertaintyDeg = std::sqrt(sigma2 * best.g00) * inflation / std::hypot(best.a1.x, best.a1.y) * 180.0 / M_PI;
  // Runner-up bases at other angles (modulo 90 degrees) that score nearly as well.
  for (size_t k = 1; k < bases.size() && a.alternativesDeg.size() < 2; ++k) {
    if (bases[k].score < o.alternativeShare * bases[0].score) break;
    const Refined r = refineBasis(disp, bases[k].a1, bases[k].a2, tolerance);
    const double deg = angleOf(r.used >= 4 ? r.a1 : bases[k].a1);
    bool distinct = std::abs(std::remainder(deg - a.angleDeg, 90.0)) > std::max(1.0, 3 * a.uncertaintyDeg);
    for (double alt : a.alternativesDeg) distinct = distinct && std::abs(std::remainder(deg - alt, 90.0)) > 1.0;
    if (distinct && std::abs(deg) <= maxAngleDeg + 1) a.alternativesDeg.push_back(deg);
  }
  return a;
}

cv::Mat applyAlignment(const cv::Mat& image, Alignment& a, double minAngleDeg) {
  if (std::abs(a.angleDeg) < minAngleDeg) {
    a.rotation = (cv::Mat_<double>(2, 3) << 1, 0, 0, 0, 1, 0);
    a.size = image.size();
    return image.clone();
  }
  // Rotating the photo by -angle (clockwise for a counter-clockwise grid) makes it upright;
  // keep the largest rectangle of the photo's aspect that stays inside the rotated frame.
  const double t = std::abs(a.angleDeg) * M_PI / 180.0, c = std::cos(t), s = std::sin(t);
  const double w = image.cols, hgt = image.rows;
  const double scale = std::min(w / (w * c + hgt * s), hgt / (w * s + hgt * c));
  a.size = cv::Size(int(std::floor(w * scale)), int(std::floor(hgt * scale)));
  cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(float(0.5 * (w - 1)), float(0.5 * (hgt - 1))), -a.angleDeg, 1.0);
  R.at<double>(0, 2) -= 0.5 * (w - a.size.width);
  R.at<double>(1, 2) -= 0.5 * (hgt - a.size.height);
  a.rotation = R;
  cv::Mat out;
  cv::warpAffine(image, out, R, a.size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace knit
