#include "analysis/auto_templates.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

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

/// The period along direction `deg` (image axes, y down): the profile r -> max of the
/// autocorrelation within +-cone degrees at radius r, its first local maximum reaching `share`
/// of its highest, refined by a parabola. 0 without one.
double axisPeriod(const cv::Mat& a, double deg, double cone, double share) {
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
  for (int r : peaks)
    if (prof[size_t(r)] >= share * highest) {
      const double l = prof[size_t(r - 1)], c = prof[size_t(r)], rr = prof[size_t(r + 1)], den = l - 2 * c + rr;
      return r + (den < 0 ? std::clamp(0.5 * (l - rr) / den, -0.5, 0.5) : 0.0);
    }
  return 0;
}

/// Horizontal-gradient energy over vertical of a grey window, at the scale of a stitch's
/// strands (smoothed by a tenth of its width), not of its fibers: a knit stitch's two legs run
/// near-vertically (strong horizontal gradients), a purl stitch's bumps across.
double gradientRatio(const cv::Mat& m0) {
  cv::Mat m, gx, gy;
  cv::GaussianBlur(m0, m, cv::Size(0, 0), std::max(1.0, 0.1 * m0.cols));
  cv::Sobel(m, gx, CV_32F, 1, 0, 3);
  cv::Sobel(m, gy, CV_32F, 0, 1, 3);
  const double ex = gx.dot(gx), ey = gy.dot(gy);
  return ey > 0 ? ex / ey : 0.0;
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
  // 1. The rough angle, and the photo turned by it: the stitches' look is read upright (their
  // proposed rectangles are mapped back into the photo at the end).
  Alignment rough = estimateAlignment(full, 30, {}, keepGoing);
  out.angleDeg = rough.angleDeg;
  img = applyAlignment(full, rough);
  cv::cvtColor(img, gray, cv::COLOR_BGR2GRAY);
  check();
  // 2. The stitch size.
  const cv::Mat a = autocorrelation(gray);
  if (a.empty()) {
    out.failure = "the photo is flat: no stitch size to find";
    return out;
  }
  const double w = axisPeriod(a, 0, o.coneDeg, o.firstPeakShare);
  const double h = axisPeriod(a, 90, o.coneDeg, o.firstPeakShare);
  out.stitch = cv::Size2d(w, h);
  if (w < 8 || h < 8 || h / w < o.minAspect || h / w > o.maxAspect) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "no stitch lattice with knitted proportions: the photo repeats every %.1f px along the rows and %.1f px "
                  "along the columns (a stitch is at least 8 px, with height / width in %.2f-%.2f)",
                  w, h, o.minAspect, o.maxAspect);
    out.failure = buf;
    return out;
  }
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
  // The knit look: the one whose mean window has the more near-vertical strands
  // (gradientRatio). Each look's mean over windows two stitches wide, and the shift of a
  // stitch window inside it that looks most like a V (vScore): the knit look's shift puts the
  // templates on the stitches' centres across the row.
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
  double gr[2] = {0, 0};
  for (int look = 0; look < 2; ++look) {
    cv::Mat sum = cv::Mat::zeros(th, tw, CV_32F);
    for (size_t i = 0; i < kept.size(); ++i)
      if (labels.at<int>(int(i)) == look) sum += smooth(cv::Rect(kept[i], cv::Size(tw, th)));
    gr[look] = gradientRatio(sum);
  }
  const int knit = gr[0] >= gr[1] ? 0 : 1;
  const int dx = shift[knit];
  const cv::Point2d mid(0.5 * gray.cols, 0.5 * gray.rows);
  // The knit template: the knit look's most typical window near the centre, at the V's phase.
  cv::Rect knitRect;
  {
    double bestScore = -1e30;
    for (size_t i = 0; i < kept.size(); ++i) {
      if (labels.at<int>(int(i)) != knit) continue;
      const cv::Rect rect(kept[i].x + dx, kept[i].y, tw, th);
      if ((rect & cv::Rect(0, 0, gray.cols, gray.rows)) != rect) continue;
      const double likeMean = samples.row(int(i)).dot(centres.row(knit)) / std::max(1e-12, cv::norm(centres.row(knit)));
      const cv::Point2d c(rect.x + 0.5 * tw, rect.y + 0.5 * th);
      // Typical first; among near-equals (within 0.05 of correlation) the nearest the centre.
      const double score = likeMean - 0.05 * cv::norm(c - mid) / std::max(gray.cols, gray.rows);
      if (score > bestScore) bestScore = score, knitRect = rect;
    }
  }
  if (knitRect.area() == 0) {
    out.failure = "no knit window lies wholly inside the photo";
    return out;
  }
  // The purl template on the same lattice: the knit template's own matches give the lattice's
  // directions (estimateLatticeAlignment), and of the lattice's windows within 4 stitches of the knit
  // template, those unlike it (below Otsu's cut of their correlation with it) are purl; the
  // purl template is the one most like the others.
  check();
  const Alignment lat = estimateLatticeAlignment(img, {knitRect}, 30, {}, keepGoing);
  if (lat.method != AlignmentMethod::Lattice) {
    out.failure = "the knit template's matches form no stitch lattice";
    return out;
  }
  const cv::Point2d k0(knitRect.x + 0.5 * tw, knitRect.y + 0.5 * th);
  // The lattice's directions, and the autocorrelation's lengths (the matches of one type's
  // template place the other type's stitches less exactly along the column).
  const cv::Point2d rowStep = w / std::max(1e-9, cv::norm(lat.rowStep)) * lat.rowStep;
  const cv::Point2d columnStep = h / std::max(1e-9, cv::norm(lat.columnStep)) * lat.columnStep;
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
    out.failure = "fewer than 8 stitches lie around the knit template";
    return out;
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
    out.failure = "no stitch around the knit template looks unlike it: no purl to propose a template for";
    return out;
  }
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

}  // namespace knit
