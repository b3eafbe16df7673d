#include "analysis/auto_templates.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/core/matx.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "analysis/alignment.h"
#include "core/progress.h"

namespace knit {

namespace {

/// The normalized autocorrelation (1 at the origin, origin at the centre) of the central square
/// of a grey image, high-passed and Hann-windowed, zero-padded so that it does not wrap.
cv::Mat autocorrelation(const cv::Mat& gray) {
  const int side = int(std::min(gray.cols, gray.rows) / 1.5);
  cv::Mat c = gray(cv::Rect((gray.cols - side) / 2, (gray.rows - side) / 2, side, side)).clone(), low;
  cv::GaussianBlur(c, low, cv::Size(0, 0), side / 16.0);
  c -= low;
  cv::Mat hann;
  cv::createHanningWindow(hann, c.size(), CV_32F);
  c = c.mul(hann);
  c -= cv::mean(c)[0];
  cv::Mat padded = cv::Mat::zeros(2 * side, 2 * side, CV_32F), spec, a;
  c.copyTo(padded(cv::Rect(0, 0, side, side)));
  cv::dft(padded, spec, cv::DFT_COMPLEX_OUTPUT);
  cv::mulSpectrums(spec, spec, spec, 0, true);
  cv::idft(spec, a, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  const float a0 = a.at<float>(0, 0);
  if (!(a0 > 0)) return {};
  a /= a0;
  // Origin to the centre.
  cv::Mat shifted(a.size(), CV_32F);
  const int h = a.rows / 2, w = a.cols / 2;
  a(cv::Rect(0, 0, w, h)).copyTo(shifted(cv::Rect(w, h, w, h)));
  a(cv::Rect(w, h, w, h)).copyTo(shifted(cv::Rect(0, 0, w, h)));
  a(cv::Rect(w, 0, w, h)).copyTo(shifted(cv::Rect(0, h, w, h)));
  a(cv::Rect(0, h, w, h)).copyTo(shifted(cv::Rect(w, 0, w, h)));
  return shifted;
}

/// The periods along direction `deg` (image axes, y down): the profile r -> max of the
/// autocorrelation within +-cone degrees at radius r, its local maxima reaching `share` of its
/// highest, each refined by a parabola, shortest first. Empty without one.
std::vector<double> axisPeriods(const cv::Mat& a, double deg, double cone, double share) {
  const cv::Point2d o(a.cols / 2, a.rows / 2);
  const int rMax = a.cols / 6;  // a third of the square's side
  std::vector<double> prof(size_t(rMax) + 1, -1);
  for (int r = 2; r <= rMax; ++r) {
    const double step = std::min(1.0, 180.0 / (M_PI * r));
    double best = -1;
    for (double t = deg - cone; t <= deg + cone + 1e-9; t += step) {
      const cv::Point p(int(std::lround(o.x + r * std::cos(t * M_PI / 180))), int(std::lround(o.y + r * std::sin(t * M_PI / 180))));
      if (p.x < 0 || p.y < 0 || p.x >= a.cols || p.y >= a.rows) continue;
      best = std::max(best, double(a.at<float>(p)));
    }
    prof[size_t(r)] = best;
  }
  std::vector<int> peaks;
  double highest = 0;
  for (int r = 4; r < rMax; ++r)
    if (prof[size_t(r)] > 0 && prof[size_t(r)] > prof[size_t(r - 1)] && prof[size_t(r)] >= prof[size_t(r + 1)]) {
      peaks.push_back(r);
      highest = std::max(highest, prof[size_t(r)]);
    }
  std::vector<double> periods;
  for (int r : peaks)
    if (prof[size_t(r)] >= share * highest) {
      const double l = prof[size_t(r - 1)], c = prof[size_t(r)], rr = prof[size_t(r + 1)], den = l - 2 * c + rr;
      periods.push_back(r + (den < 0 ? std::clamp(0.5 * (l - rr) / den, -0.5, 0.5) : 0.0));
    }
  return periods;
}

/// A window of a grey image as one row, zero mean and unit norm (a flat window stays zero), so
/// that dot products of two are their normalized cross-correlation.
cv::Mat unitWindow(const cv::Mat& gray, const cv::Rect& r) {
  cv::Mat v = gray(r).clone().reshape(1, 1);
  v -= cv::mean(v)[0];
  const double n = cv::norm(v);
  if (n > 0) v /= n;
  return v;
}

/// Horizontal-gradient energy over vertical of a stitch window, at the scale of a stitch's
/// strands (smoothed by a tenth of its width), not of its fibers: a knit stitch's two legs run
/// near-vertically (strong horizontal gradients), a purl stitch's bumps across. Taken per
/// window and averaged over a look's windows (a mean window of windows a few pixels apart
/// blurs the strands away). On the 19 development photos of seed 20261221 (knitbench's eval
/// preset), windows on the true knit stitches averaged 1.29-5.21 a photo, on the purl
/// 0.40-1.23, each photo's knit above its purl (the narrowest, a rib k6 p6: 1.42 against 1.23).
double gradientRatio(const cv::Mat& gray, const cv::Rect& r) {
  cv::Mat m, gx, gy;
  cv::GaussianBlur(gray(r), m, cv::Size(0, 0), std::max(1.0, 0.1 * r.width));
  cv::Sobel(m, gx, CV_32F, 1, 0, 3);
  cv::Sobel(m, gy, CV_32F, 0, 1, 3);
  const double ex = gx.dot(gx), ey = gy.dot(gy);
  return ey > 0 ? ex / ey : 0.0;
}

/// The grid's angle (degrees, counter-clockwise, as Alignment::angleDeg) from the 2-D
/// autocorrelation's lattice: its local maxima within a third of the square's side that reach
/// `share` of the highest (the rule of axisPeriods, in every direction at once: sub-stitch peaks
/// stay below it, the stitch's and the chart's repeats' reach it); of the pairs of them that
/// meet at 90 +- 5 degrees, the one spanning the smallest cell is a basis of the grid or of its
/// repeat, and the angle is that of its vector nearer the image's rows. 5 degrees lies above
/// the shear of a view up to 8 degrees off the fabric's normal (under 2) and below the angle
/// at which a checkerboard's diagonals meet (2 atan(h / w): 66-80 degrees for stitches of h / w
/// in 0.65-0.85), whose peaks are the strongest of a moss or seed stitch. NaN without such a
/// pair. The projection profiles, which a chart's diagonals or blocks can turn tens of degrees
/// off, are the fallback.
double latticeAngle(const cv::Mat& a, double share) {
  const cv::Point o(a.cols / 2, a.rows / 2);
  const int rMax = a.cols / 6;
  cv::Mat dil;
  cv::dilate(a, dil, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  std::vector<std::pair<cv::Point2d, float>> peaks;
  float highest = 0;
  for (int y = o.y - rMax; y <= o.y + rMax; ++y)
    for (int x = o.x - rMax; x <= o.x + rMax; ++x) {
      const double r = std::hypot(x - o.x, y - o.y);
      // One half-plane: a lattice vector and its negative are one peak.
      if (r < 4 || r > rMax || y > o.y || (y == o.y && x < o.x)) continue;
      const float v = a.at<float>(y, x);
      if (v > 0 && v >= dil.at<float>(y, x)) peaks.push_back({cv::Point2d(x - o.x, y - o.y), v}), highest = std::max(highest, v);
    }
  std::vector<cv::Point2d> strong;
  for (const auto& [p, v] : peaks)
    if (v >= share * highest) strong.push_back(p);
  std::sort(strong.begin(), strong.end(), [](const cv::Point2d& p, const cv::Point2d& q) { return cv::norm(p) < cv::norm(q); });
  if (strong.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  // Of the pairs meeting at a right angle, the one spanning the smallest cell.
  double bestArea = 1e300;
  cv::Point2d row;
  for (size_t i = 0; i < strong.size(); ++i)
    for (size_t j = i + 1; j < strong.size(); ++j) {
      const cv::Point2d p = strong[i], q = strong[j];
      const double cosAngle = std::abs(p.dot(q)) / (cv::norm(p) * cv::norm(q));
      const double area = std::abs(p.x * q.y - p.y * q.x);
      if (cosAngle > std::sin(5 * M_PI / 180) || area >= bestArea) continue;
      bestArea = area;
      // The vector nearer the rows, pointing right.
      row = std::abs(p.y) * cv::norm(q) < std::abs(q.y) * cv::norm(p) ? p : q;
      if (row.x < 0) row = -row;
    }
  return bestArea < 1e300 ? std::atan2(-row.y, row.x) * 180 / M_PI : std::numeric_limits<double>::quiet_NaN();
}

/// Otsu's threshold of a set of values: the cut between two sorted halves with the largest
/// between-class variance (prefix sums, linear after the sort).
double otsuCut(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  std::vector<double> prefix(v.size() + 1, 0.0);
  for (size_t i = 0; i < v.size(); ++i) prefix[i + 1] = prefix[i] + v[i];
  double best = -1, cut = v.empty() ? 0.0 : v[v.size() / 2];
  for (size_t k = 1; k < v.size(); ++k) {
    const double n0 = double(k), n1 = double(v.size() - k);
    const double m0 = prefix[k] / n0, m1 = (prefix.back() - prefix[k]) / n1;
    const double between = n0 * n1 * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, cut = 0.5 * (v[k - 1] + v[k]);
  }
  return cut;
}

/// How much a grey window looks like a V centred on its vertical axis: its strands, at a
/// stitch's scale, run down towards the axis from both sides. A strand along (1, 1) (y down)
/// has its gradient along (1, -1), so gx gy < 0 on the left half and > 0 on the right for a V,
/// the other way for the gap between two Vs (a Λ); purl bumps run across and give little.
/// Normalized by the window's gradient energy.
double vScore(const cv::Mat& m0) {
  cv::Mat m, gx, gy;
  cv::GaussianBlur(m0, m, cv::Size(0, 0), std::max(1.0, 0.1 * m0.cols));
  cv::Sobel(m, gx, CV_32F, 1, 0, 3);
  cv::Sobel(m, gy, CV_32F, 0, 1, 3);
  double signedSum = 0, energy = 0;
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const double a = gx.at<float>(y, x), b = gy.at<float>(y, x);
      const double side = x < m.cols / 2 ? -1.0 : (2 * x + 1 == m.cols ? 0.0 : 1.0);
      signedSum += side * a * b;
      energy += a * a + b * b;
    }
  return energy > 0 ? signedSum / energy : 0.0;
}

}  // namespace

ProposedTemplates proposeTemplates(const cv::Mat& photo, const AutoTemplateOptions& o, const std::function<bool()>& keepGoing) {
  auto check = [&] {
    if (keepGoing && !keepGoing()) throw Cancelled{};
  };
  ProposedTemplates out;
  cv::Mat full, img, gray;
  photo.convertTo(full, CV_32FC3, 1.0 / 255);
  if (std::min(full.cols, full.rows) < 48) {
    out.failure = "the photo is too small to find a stitch size in (at least 48 px a side)";
    return out;
  }
  {
    // As scanPhoto refuses it: less than one grey level of spread shows no stitch structure.
    cv::Scalar mean, dev;
    cv::meanStdDev(full, mean, dev);
    if (255 * std::max({dev[0], dev[1], dev[2]}) < 1.0) {
      out.failure = "the photo is flat: it shows no stitch structure to find a stitch size in";
      return out;
    }
  }
  // 1-2. The rough angle, the photo turned by it (the stitches' look is read upright; the
  // proposed rectangles are mapped back into the photo at the end), and the stitch size along
  // its axes. The angle is the autocorrelation's lattice's (latticeAngle) where it has one and
  // the stitch size found along it has knitted proportions (a repeat's basis can meet at a
  // right angle too, and then gives other proportions); else the projection profiles'.
  struct Upright {
    Alignment rough;
    cv::Mat img, gray;
    double w = 0, h = 0;
    bool knitted = false;  ///< a stitch size with knitted proportions was found
  };
  auto uprightAt = [&](Alignment rough) {
    Upright u;
    u.img = applyAlignment(full, rough);
    u.rough = rough;
    cv::cvtColor(u.img, u.gray, cv::COLOR_BGR2GRAY);
    const cv::Mat a = autocorrelation(u.gray);
    if (a.empty()) return u;
    // Of the strong periods of each axis, the pair with knitted proportions that spans the
    // smallest cell: a knit V's two legs can give a strong peak at half a stitch across, which
    // no stitch height matches, and a chart's repeat gives multiples, which span larger cells.
    const std::vector<double> ws = axisPeriods(a, 0, o.coneDeg, o.firstPeakShare);
    const std::vector<double> hs = axisPeriods(a, 90, o.coneDeg, o.firstPeakShare);
    if (!ws.empty()) u.w = ws.front();
    if (!hs.empty()) u.h = hs.front();
    for (double w : ws)
      for (double h : hs)
        if (w >= 8 && h >= 8 && h / w >= o.minAspect && h / w <= o.maxAspect && (!u.knitted || w * h < u.w * u.h)) {
          u.w = w, u.h = h;
          u.knitted = true;
        }
    return u;
  };
  std::vector<Upright> candidates;
  {
    cv::Mat g0;
    cv::cvtColor(full, g0, cv::COLOR_BGR2GRAY);
    const cv::Mat a0 = autocorrelation(g0);
    if (a0.empty()) {
      out.failure = "the photo is flat: no stitch size to find";
      return out;
    }
    if (const double lattice = latticeAngle(a0, o.firstPeakShare); std::isfinite(lattice) && std::abs(lattice) <= 30) {
      Alignment rough;
      rough.angleDeg = lattice;
      candidates.push_back(uprightAt(rough));
    }
    check();
    if (candidates.empty() || !candidates.front().knitted) candidates.push_back(uprightAt(estimateAlignment(full, 30, {}, keepGoing)));
  }
  const Upright& up = candidates.front().knitted ? candidates.front() : candidates.back();
  const Alignment rough = up.rough;
  img = up.img, gray = up.gray;
  const double w = up.w, h = up.h;
  out.angleDeg = rough.angleDeg;
  out.stitch = cv::Size2d(w, h);
  if (!up.knitted) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "no stitch lattice with knitted proportions: the photo repeats every %.1f px along the rows and %.1f px "
                  "along the columns (a stitch is at least 8 px, with height / width in %.2f-%.2f)",
                  w, h, o.minAspect, o.maxAspect);
    out.failure = buf;
    return out;
  }
  check();
  const int tw = int(std::lround(w)), th = int(std::lround(h));
  if (tw * 3 > gray.cols || th * 3 > gray.rows) {
    out.failure = "the stitches found are more than a third of the photo: too few to tell two types apart";
    return out;
  }
  // 3. The stitches, at the probe's phase.
  check();
  cv::Mat smooth;
  cv::GaussianBlur(gray, smooth, cv::Size(0, 0), 1.0);
  const cv::Rect probe((gray.cols - tw) / 2, (gray.rows - th) / 2, tw, th);
  cv::Mat ncc, dil;
  cv::matchTemplate(smooth, smooth(probe), ncc, cv::TM_CCOEFF_NORMED);
  const int r = std::max(1, int(std::lround(0.3 * std::min(tw, th))));
  cv::dilate(ncc, dil, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  struct Hit {
    cv::Point at;  ///< top-left of the window
    float v;
  };
  std::vector<Hit> hits;
  for (int y = 0; y < ncc.rows; ++y)
    for (int x = 0; x < ncc.cols; ++x)
      if (ncc.at<float>(y, x) > 0 && ncc.at<float>(y, x) >= dil.at<float>(y, x)) hits.push_back({{x, y}, ncc.at<float>(y, x)});
  std::sort(hits.begin(), hits.end(), [](const Hit& p, const Hit& q) { return p.v > q.v; });
  const size_t wanted = size_t(double(ncc.cols) * ncc.rows / (w * h));
  std::vector<cv::Point2d> sortedHits;
  for (const auto& hit : hits) sortedHits.emplace_back(hit.at);
  std::vector<cv::Point> kept;
  for (const auto& p : suppressNearPoints(sortedHits, 0.5 * std::min(w, h), wanted)) kept.emplace_back(int(p.x), int(p.y));
  if (kept.size() < 8) {
    out.failure = "fewer than 8 stitches matched the probe window";
    return out;
  }
  // 4. Two looks among the stitch windows.
  check();
  cv::Mat samples(int(kept.size()), tw * th, CV_32F);
  for (size_t i = 0; i < kept.size(); ++i) {
    unitWindow(smooth, cv::Rect(kept[i], cv::Size(tw, th))).copyTo(samples.row(int(i)));
  }
  // Split by the windows' correlation with the probe (a stitch of one type: its own type
  // correlates higher) at Otsu's threshold, then refined as k-means from that start.
  std::vector<float> corr(kept.size());
  const cv::Mat probeRow = samples.row(int(std::min_element(kept.begin(), kept.end(), [&](const cv::Point& p, const cv::Point& q) {
                                              return cv::norm(p - probe.tl()) < cv::norm(q - probe.tl());
                                            }) - kept.begin()));
  for (size_t i = 0; i < kept.size(); ++i) corr[i] = float(samples.row(int(i)).dot(probeRow));
  const double cut = otsuCut(std::vector<double>(corr.begin(), corr.end()));
  cv::Mat labels(int(kept.size()), 1, CV_32S), centres;
  for (size_t i = 0; i < kept.size(); ++i) labels.at<int>(int(i)) = corr[i] >= cut ? 0 : 1;
  cv::kmeans(samples, 2, labels, cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-4), 1,
             cv::KMEANS_USE_INITIAL_LABELS, centres);
  int count[2] = {0, 0};
  for (int i = 0; i < labels.rows; ++i) ++count[labels.at<int>(i)];
  if (std::min(count[0], count[1]) < o.minClusterShare * labels.rows) {
    out.failure = "the stitches show one look only (" + std::to_string(std::max(count[0], count[1])) + " of " +
                  std::to_string(labels.rows) + "): no second stitch type to propose a template for";
    return out;
  }
  // Each look's mean over windows two stitches wide, and the shift of a stitch window inside
  // it that looks most like a V (vScore): the knit look's shift puts the templates on the
  // stitches' centres across the row.
  double bestV[2] = {-1e30, -1e30};
  int shift[2] = {0, 0};
  for (int look = 0; look < 2; ++look) {
    cv::Mat sum = cv::Mat::zeros(th, 2 * tw, CV_32F);
    int n = 0;
    for (size_t i = 0; i < kept.size(); ++i) {
      const cv::Rect wide(kept[i].x - tw / 2, kept[i].y, 2 * tw, th);
      if (labels.at<int>(int(i)) != look || (wide & cv::Rect(0, 0, gray.cols, gray.rows)) != wide) continue;
      sum += smooth(wide), ++n;
    }
    if (n == 0) continue;
    for (int s = -tw / 2; s <= tw / 2; ++s) {
      const double v = vScore(sum(cv::Rect(tw / 2 + s, 0, tw, th)));
      if (v > bestV[look]) bestV[look] = v, shift[look] = s;
    }
  }
  // The knit look, provisionally: the one whose windows have the more near-vertical strands
  // (gradientRatio, averaged over the look's windows). The probe's windows, at the probe's
  // phase, can straddle two stitches, so the naming is checked again on the lattice's windows
  // around the templates, centred as they are, below.
  double ratio[2] = {0, 0};
  int ratioN[2] = {0, 0};
  for (size_t i = 0; i < kept.size(); ++i) {
    const cv::Rect rect(kept[i], cv::Size(tw, th));
    if ((rect & cv::Rect(0, 0, gray.cols, gray.rows)) != rect) continue;
    ratio[labels.at<int>(int(i))] += gradientRatio(gray, rect), ++ratioN[labels.at<int>(int(i))];
  }
  for (int look = 0; look < 2; ++look) ratio[look] = ratioN[look] ? ratio[look] / ratioN[look] : -1e30;
  const cv::Point2d mid(0.5 * gray.cols, 0.5 * gray.rows);
  // The knit template at its V's phase across, the purl one on its lattice, and the names
  // checked on the lattice's windows around them.
  const int knit = ratio[0] >= ratio[1] ? 0 : 1;
  cv::Rect knitRectOut, purlRectOut;
  {
    // The shift over -half..half a stitch (across or up, from `base`) at which the knit look's
    // windows score best on average (per window: a mean window of windows a few pixels apart
    // blurs the strands away).
    auto bestShift = [&](bool across, cv::Point base, const std::function<double(const cv::Rect&)>& score) {
      int best = across ? base.x : base.y;
      double bestMean = -1e30;
      const int half = (across ? tw : th) / 2;
      for (int d = -half; d <= half; ++d) {
        double sum = 0;
        int n = 0;
        for (size_t i = 0; i < kept.size(); ++i) {
          const cv::Rect rect(kept[i] + (across ? cv::Point(d, base.y) : cv::Point(base.x, d)), cv::Size(tw, th));
          if (labels.at<int>(int(i)) != knit || (rect & cv::Rect(0, 0, gray.cols, gray.rows)) != rect) continue;
          sum += score(rect), ++n;
        }
        if (n && sum / n > bestMean) bestMean = sum / n, best = d;
      }
      return best;
    };
    // Up the column, from the mean window's V phase across: where the knit windows have the
    // most near-vertical strands (gradientRatio). A window on a V holds both its legs whole;
    // half a stitch off it holds the loop heads across between two Vs (on the 19 development
    // photos, the true knit centres scored above the windows half a stitch up on every photo).
    // Then across again, at that phase: where they look most like a V (vScore; half a stitch
    // off they show the Λ between two Vs; the true centres scored above on 19 of 19).
    const int dy0 = bestShift(false, {shift[knit], 0}, [&](const cv::Rect& r) { return gradientRatio(gray, r); });
    // The knit template and the purl template on its lattice, for a phase dy up the column.
    struct Placement {
      cv::Rect knit, purl;
      int windows[2] = {0, 0};
      double separation = -1;  ///< |mean log gradient ratio, knit side less purl side|, the cells around
      std::string failure;
    };
    auto place = [&](int dy) {
      Placement pl;
      const int dx = bestShift(true, {shift[knit], dy}, [&](const cv::Rect& r) { return vScore(smooth(r)); });
      // The knit template: the knit look's most typical window near the centre, at the V's phase.
      cv::Rect knitRect;
      double bestScore = -1e30;
      for (size_t i = 0; i < kept.size(); ++i) {
        if (labels.at<int>(int(i)) != knit) continue;
        const cv::Rect rect(kept[i].x + dx, kept[i].y + dy, tw, th);
        if ((rect & cv::Rect(0, 0, gray.cols, gray.rows)) != rect) continue;
        const double likeMean = samples.row(int(i)).dot(centres.row(knit)) / std::max(1e-12, cv::norm(centres.row(knit)));
        const cv::Point2d c(rect.x + 0.5 * tw, rect.y + 0.5 * th);
        // Typical first; among near-equals (within 0.05 of correlation) the nearest the centre.
        const double score = likeMean - 0.05 * cv::norm(c - mid) / std::max(gray.cols, gray.rows);
        if (score > bestScore) bestScore = score, knitRect = rect;
      }
      if (knitRect.area() == 0) {
        pl.failure = "no knit window lies wholly inside the photo";
        return pl;
      }
      // The purl template on the same lattice: the knit template's own matches give the
      // lattice's directions (estimateLatticeAlignment), and of the lattice's windows within 4
      // stitches of the knit template, those unlike it (below Otsu's cut of their correlation
      // with it) are purl; the purl template is the one most like the others.
      check();
      const Alignment lat = estimateLatticeAlignment(img, {knitRect}, 30, {}, keepGoing);
      const cv::Point2d k0(knitRect.x + 0.5 * tw, knitRect.y + 0.5 * th);
      // The lattice's directions, and the autocorrelation's lengths (the matches of one type's
      // template place the other type's stitches less exactly along the column). Where one
      // type's matches form no lattice on their own (a check's blocks hold few of them in a
      // row), the upright photo's axes.
      cv::Point2d rowStep(w, 0), columnStep(0, h);
      if (lat.method == AlignmentMethod::Lattice) {
        rowStep = w / std::max(1e-9, cv::norm(lat.rowStep)) * lat.rowStep;
        columnStep = h / std::max(1e-9, cv::norm(lat.columnStep)) * lat.columnStep;
      }
      std::vector<cv::Rect> cells;
      std::vector<cv::Mat> vecs;
      std::vector<double> toKnit;
      const cv::Mat knitVec = unitWindow(smooth, knitRect);
      for (int j = -4; j <= 4; ++j)
        for (int i = -4; i <= 4; ++i) {
          if (i == 0 && j == 0) continue;
          const cv::Point2d c = k0 + double(i) * rowStep + double(j) * columnStep;
          const cv::Rect rect(int(std::lround(c.x - 0.5 * tw)), int(std::lround(c.y - 0.5 * th)), tw, th);
          if ((rect & cv::Rect(0, 0, gray.cols, gray.rows)) != rect) continue;
          const cv::Mat v = unitWindow(smooth, rect);
          cells.push_back(rect);
          toKnit.push_back(v.dot(knitVec));
          vecs.push_back(v);
        }
      if (cells.size() < 8) {
        pl.failure = "fewer than 8 stitches lie around the knit template";
        return pl;
      }
      const double cutK = otsuCut(toKnit);
      double bestTypical = -1e30;
      cv::Rect purlRect;
      for (size_t a = 0; a < cells.size(); ++a) {
        if (toKnit[a] >= cutK) continue;
        double sum = 0;
        for (size_t b = 0; b < cells.size(); ++b)
          if (b != a && toKnit[b] < cutK) sum += vecs[a].dot(vecs[b]);
        if (sum > bestTypical) bestTypical = sum, purlRect = cells[a];
      }
      if (purlRect.area() == 0) {
        pl.failure = "no stitch around the knit template looks unlike it: no purl to propose a template for";
        return pl;
      }
      double like[2] = {0, 0}, logLike[2] = {0, 0};
      for (size_t a = 0; a <= cells.size(); ++a) {
        const cv::Rect& rect = a < cells.size() ? cells[a] : knitRect;
        const int side = a < cells.size() && toKnit[a] < cutK ? 1 : 0;
        const double g = gradientRatio(gray, rect);
        like[side] += g, logLike[side] += std::log(std::max(1e-6, g)), ++pl.windows[side];
      }
      // Where the purl side has the more near-vertical strands, the two templates swap names.
      if (pl.windows[0] && pl.windows[1] && like[0] / pl.windows[0] < like[1] / pl.windows[1]) std::swap(knitRect, purlRect);
      // How far apart the two sides' strands are at this phase (named as they end up).
      if (pl.windows[0] && pl.windows[1]) pl.separation = std::abs(logLike[0] / pl.windows[0] - logLike[1] / pl.windows[1]);
      pl.knit = knitRect, pl.purl = purlRect;
      return pl;
    };
    // The phase above, and half a stitch from it: the cue on the knit look alone is weak in
    // ribs (their knit columns differ by 1-5 % between the phases), so of the two the one
    // whose lattice cells set the two sides' strands farther apart is kept. At the true centres
    // the knit windows' ratio is the higher and the purl windows' the lower (on seeds
    // 1798061946 and 20261223: 53 and 56, and 56 and 60, of 60 photos), the difference of the
    // two right on 56 and 60 (docs/EVALUATION.md).
    const Placement p0 = place(dy0);
    const Placement p1 = place(dy0 + (dy0 <= 0 ? th / 2 : -(th / 2)));
    const Placement& pick = p1.failure.empty() && (!p0.failure.empty() || p1.separation > p0.separation) ? p1 : p0;
    if (!pick.failure.empty()) {
      out.failure = pick.failure;
      return out;
    }
    out.windows[0] = pick.windows[0], out.windows[1] = pick.windows[1];
    knitRectOut = pick.knit, purlRectOut = pick.purl;
  }
  const cv::Rect knitRect = knitRectOut, purlRect = purlRectOut;
  // Back into the photo: each rectangle's centre through the inverse rotation.
  cv::Mat back;
  cv::invertAffineTransform(rough.rotation, back);
  for (const auto& [type, r] : {std::pair{"knit", knitRect}, std::pair{"purl", purlRect}}) {
    cv::Rect p = moveRectCentre(back, r);
    p.x = std::clamp(p.x, 0, full.cols - p.width), p.y = std::clamp(p.y, 0, full.rows - p.height);
    out.templates.push_back({type, p});
  }
  return out;
}

double twoLookResidual(const cv::Mat& patches) {
  CV_Assert(patches.type() == CV_64F);
  const int n = patches.rows, d = patches.cols;
  if (n < 2) return 1.0;
  cv::Mat mean;
  cv::reduce(patches, mean, 0, cv::REDUCE_AVG);
  cv::Mat X = patches - cv::repeat(mean, n, 1);
  const double total = cv::norm(X, cv::NORM_L2SQR);
  if (!(total > 0)) return 1.0;
  // The split at the sign of the first principal component, then Lloyd's iterations.
  const cv::PCA pca(X, cv::noArray(), cv::PCA::DATA_AS_ROW, 1);
  const cv::Mat proj = X * pca.eigenvectors.row(0).t();
  std::vector<int> label(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) label[size_t(i)] = proj.at<double>(i) > 0;
  double within = total;
  for (int iter = 0; iter < 100; ++iter) {
    cv::Mat c = cv::Mat::zeros(2, d, CV_64F);
    int count[2] = {0, 0};
    for (int i = 0; i < n; ++i) c.row(label[size_t(i)]) += X.row(i), ++count[label[size_t(i)]];
    if (count[0] == 0 || count[1] == 0) break;
    c.row(0) /= count[0], c.row(1) /= count[1];
    bool changed = false;
    within = 0;
    for (int i = 0; i < n; ++i) {
      const double d0 = cv::norm(X.row(i), c.row(0), cv::NORM_L2SQR), d1 = cv::norm(X.row(i), c.row(1), cv::NORM_L2SQR);
      const int l = d1 < d0;
      within += std::min(d0, d1);
      changed = changed || l != label[size_t(i)];
      label[size_t(i)] = l;
    }
    if (!changed) break;
  }
  return within / total;
}

TemplatePhase checkTemplatePhase(const ScanResult& r, const AutoTemplateOptions& o) {
  TemplatePhase out;
  if (r.grid.centers.empty() || r.aligned.empty()) return out.reason = "no grid", out;
  cv::Mat grey;
  cv::cvtColor(r.aligned, grey, cv::COLOR_BGR2GRAY);
  const double w = r.grid.extent.w, h = r.grid.extent.h;
  const cv::Point2f shift[4] = {{0, 0}, {float(w / 2), 0}, {0, float(h / 2)}, {float(w / 2), float(h / 2)}};
  // The same cells at every phase: those whose patch stays inside the photo at all four.
  std::vector<cv::Point2f> cells;
  for (const cv::Point2f& c : r.grid.centers)
    if (c.x - w / 2 >= 0 && c.x + w <= grey.cols - 1 && c.y - h / 2 >= 0 && c.y + h <= grey.rows - 1) cells.push_back(c);
  if (int(cells.size()) < o.phaseMinCells)
    return out.reason = std::to_string(cells.size()) + " cells inside the photo at every phase, fewer than " +
                        std::to_string(o.phaseMinCells), out;
  for (int k = 0; k < 4; ++k) {
    std::vector<cv::Point2f> moved(cells);
    for (auto& c : moved) c += shift[k];
    out.residual[k] = twoLookResidual(stitchPatches(moved, cv::Size2d(w, h), grey, o.phaseSamples));
  }
  out.checked = true;
  const double here = 0.5 * (out.residual[0] + out.residual[2]), across = 0.5 * (out.residual[1] + out.residual[3]);
  out.gain = here > 0 ? (here - across) / here : 0.0;
  return out;
}

ScanResult scanWithProposedTemplates(const cv::Mat& photo, const std::string& name, ProposedTemplates& proposed,
                                     const ScanOptions& scan, const AutoTemplateOptions& o) {
  ScanResult first = scanPhoto(photo, name, proposed.templates, scan);
  if (!first.ok()) return first;
  TemplatePhase phase = checkTemplatePhase(first, o);
  if (!phase.checked || !(phase.gain > o.phaseGain)) {
    first.templatePhase = phase;
    return first;
  }
  // Half a stitch along the aligned rows, in photo pixels: through the inverse of the
  // alignment's linear part (it maps the scaled photo), then the scale.
  cv::Matx22d L = cv::Matx22d::eye();
  if (!first.alignment.rotation.empty()) {
    const cv::Mat& R = first.alignment.rotation;
    L = cv::Matx22d(R.at<double>(0, 0), R.at<double>(0, 1), R.at<double>(1, 0), R.at<double>(1, 1));
  }
  const double w = first.grid.extent.w, h = first.grid.extent.h;
  const cv::Vec2d v = L.inv() * cv::Vec2d(0.5 * w, 0) * (1.0 / scan.scale);
  // Which side: half a stitch off, a template straddles two columns, and in a rib the one on
  // its left and the one on its right can be of different types. Each template moves to the
  // side where its column's cells (the grid's, within 4 stitches up and down) show its type
  // more: the higher mean gradient ratio for the knit template (a knit stitch's two legs run
  // near-vertically), the lower for the purl template.
  cv::Mat grey;
  cv::cvtColor(first.aligned, grey, cv::COLOR_BGR2GRAY);
  const cv::Rect image(0, 0, grey.cols, grey.rows), inPhoto(0, 0, photo.cols, photo.rows);
  auto columnRatio = [&](const cv::Rect& t, double side) {
    const cv::Point2d c(t.x + 0.5 * t.width - 0.5, t.y + 0.5 * t.height - 0.5);
    double sum = 0;
    int n = 0;
    for (const cv::Point2f& p : first.grid.centers) {
      if (std::abs(p.x - c.x) >= 0.5 * w || std::abs(p.y - c.y) > 4 * h) continue;
      const cv::Rect r(int(std::lround(p.x + side * 0.5 * w - 0.5 * w)), int(std::lround(p.y - 0.5 * h)), int(std::lround(w)),
                       int(std::lround(h)));
      if ((r & image) != r) continue;
      sum += std::log(std::max(gradientRatio(grey, r), 1e-6)), ++n;
    }
    return n ? sum / n : std::numeric_limits<double>::quiet_NaN();
  };
  std::vector<TemplateSpec> moved = proposed.templates;
  for (size_t t = 0; t < moved.size(); ++t) {
    const bool knit = moved[t].type == "knit";
    double side = 1;
    if (t < first.templates.size()) {
      const double right = columnRatio(first.templates[t], 1), left = columnRatio(first.templates[t], -1);
      if (std::isfinite(right) && std::isfinite(left)) side = (knit ? left > right : left < right) ? -1 : 1;
    }
    for (double s : {side, -side}) {
      cv::Rect r = proposed.templates[t].rect;
      r.x += int(std::lround(s * v[0])), r.y += int(std::lround(s * v[1]));
      if ((r & inPhoto) == r) {
        moved[t].rect = r;
        break;
      }
    }
    if (moved[t].rect == proposed.templates[t].rect) {
      phase.outcome = "half a stitch across leaves the photo; the first scan kept";
      first.templatePhase = phase;
      return first;
    }
  }
  ScanResult second = scanPhoto(photo, name, moved, scan);
  if (!second.ok()) {
    phase.outcome = "scanned again half a stitch across: " + second.failure + "; the first scan kept";
    first.templatePhase = phase;
    return first;
  }
  // The second grid is kept where its own cells are nearer two looks than the first grid's
  // (a grid moved onto the stitches explains them by two looks; one that went elsewhere, to
  // other counts or another phase up, need not).
  const TemplatePhase again = checkTemplatePhase(second, o);
  phase.rescanResidual = again.checked ? 0.5 * (again.residual[0] + again.residual[2]) : -1;
  if (again.checked && !(phase.rescanResidual < 0.5 * (phase.residual[0] + phase.residual[2]))) {
    phase.outcome = "scanned again half a stitch across: its grid's cells no nearer two looks; the first scan kept";
    first.templatePhase = phase;
    return first;
  }
  phase.shifted = true;
  phase.outcome = "scanned again half a stitch across; kept";
  proposed.templates = moved;
  second.templatePhase = phase;
  return second;
}

}  // namespace knit
