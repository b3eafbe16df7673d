#include "evaluation/chart.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/atomic_file.h"

namespace knit {
namespace {

const cv::Scalar kColours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148},
                               {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23},
                               {0, 0, 0},      {60, 160, 250}};

std::string fmt(double v) {
  char b[32];
  if (std::abs(v) >= 100 || v == std::floor(v)) std::snprintf(b, sizeof b, "%g", v);
  else std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.5, int align = 0, const cv::Scalar& c = {40, 40, 40}) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base);
  if (align == 1) p.x -= sz.width / 2;
  if (align == 2) p.x -= sz.width;
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

}  // namespace

cv::Mat drawChart(const ChartSpec& spec, const std::vector<ChartSeries>& series) {
  cv::Mat img(spec.size, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 80, right = 230, top = 72, bottom = 70;
  const cv::Rect frame(left, top, spec.size.width - left - right, spec.size.height - top - bottom);
  double xMin = 1e300, xMax = -1e300;
  for (const auto& s : series)
    for (const auto& p : s.points)
      if (!spec.logX || p.x > 0) xMin = std::min(xMin, p.x), xMax = std::max(xMax, p.x);
  if (xMin > xMax) xMin = 0, xMax = 1;
  auto tx = [&](double x) { return spec.logX ? std::log10(std::max(x, 1e-12)) : x; };
  double lo = tx(xMin), hi = tx(xMax);
  if (hi - lo < 1e-9) lo -= 0.5, hi += 0.5;
  const double pad = 0.05 * (hi - lo);
  lo -= pad, hi += pad;
  auto px = [&](double x) { return frame.x + int(std::lround((tx(x) - lo) / (hi - lo) * frame.width)); };
  auto py = [&](double y) {
    y = std::clamp(y, spec.yMin, spec.yMax);
    return frame.y + frame.height - int(std::lround((y - spec.yMin) / (spec.yMax - spec.yMin) * frame.height));
  };
  // Grid and ticks.
  for (int i = 0; i <= 5; ++i) {
    const double y = spec.yMin + (spec.yMax - spec.yMin) * i / 5;
    cv::line(img, {frame.x, py(y)}, {frame.x + frame.width, py(y)}, {230, 230, 230});
    text(img, fmt(y), {frame.x - 8, py(y) + 5}, 0.45, 2);
  }
  std::vector<double> xt;
  if (spec.logX) {
    for (int e = int(std::floor(lo)); e <= int(std::ceil(hi)); ++e)
      for (double m : {1.0, 2.0, 5.0})
        if (std::log10(m) + e >= lo && std::log10(m) + e <= hi) xt.push_back(m * std::pow(10.0, e));
  } else {
    const double span = hi - lo, step0 = std::pow(10.0, std::floor(std::log10(span / 5)));
    double step = step0;
    for (double m : {1.0, 2.0, 5.0, 10.0})
      if (span / (m * step0) <= 7) { step = m * step0; break; }
    for (double x = std::ceil(lo / step) * step; x <= hi; x += step) xt.push_back(std::abs(x) < 1e-12 ? 0 : x);
  }
  for (double x : xt) {
    cv::line(img, {px(x), frame.y}, {px(x), frame.y + frame.height}, {230, 230, 230});
    text(img, fmt(x), {px(x), frame.y + frame.height + 20}, 0.45, 1);
  }
  for (double y : spec.hLines)
    for (int x = frame.x; x < frame.x + frame.width; x += 12) cv::line(img, {x, py(y)}, {std::min(x + 6, frame.x + frame.width), py(y)}, {90, 90, 200}, 1);
  cv::rectangle(img, frame, {60, 60, 60});
  text(img, spec.title, {frame.x + frame.width / 2, 28}, 0.6, 1, {0, 0, 0});
  text(img, spec.xLabel, {frame.x + frame.width / 2, spec.size.height - 20}, 0.5, 1);
  // The y label, written horizontally above the axis.
  text(img, spec.yLabel, {8, frame.y - 14}, 0.5, 0);

  std::vector<cv::Rect> taken;  // point labels placed so far, so that none covers another
  for (size_t i = 0; i < series.size(); ++i) {
    const auto& s = series[i];
    const cv::Scalar c = kColours[i % 12];
    std::vector<cv::Point> pts;
    for (const auto& p : s.points)
      if (!spec.logX || p.x > 0) pts.emplace_back(px(p.x), py(p.y));
    if (s.lines && pts.size() > 1) cv::polylines(img, pts, false, c, 2, cv::LINE_AA);
    for (size_t k = 0; k < pts.size(); ++k) {
      cv::circle(img, pts[k], 5, c, cv::FILLED, cv::LINE_AA);
      if (k < s.pointLabels.size() && !s.pointLabels[k].empty()) {
        int base = 0;
        const cv::Size sz = cv::getTextSize(s.pointLabels[k], cv::FONT_HERSHEY_SIMPLEX, 0.42, 1, &base);
        cv::Point at = pts[k] + cv::Point(8, -6);
        if (at.x + sz.width > frame.x + frame.width) at.x = pts[k].x - 8 - sz.width;  // keep it inside the frame
        for (int tries = 0; tries < 8; ++tries) {
          const cv::Rect box(at.x, at.y - sz.height, sz.width, sz.height + base);
          bool free = true;
          for (const auto& t : taken) free = free && (t & box).area() == 0;
          if (free) break;
          at.y += tries % 2 ? -(tries + 1) * 8 : (tries + 1) * 8;  // below, above, further below, ...
        }
        taken.emplace_back(at.x, at.y - sz.height, sz.width, sz.height + base);
        text(img, s.pointLabels[k], at, 0.42, 0, c);
      }
    }
    const int ly = frame.y + 10 + int(i) * 24;
    cv::line(img, {frame.x + frame.width + 15, ly}, {frame.x + frame.width + 40, ly}, c, 2, cv::LINE_AA);
    cv::circle(img, {frame.x + frame.width + 27, ly}, 4, c, cv::FILLED, cv::LINE_AA);
    text(img, s.name, {frame.x + frame.width + 48, ly + 5}, 0.45);
  }
  return img;
}

void writeChart(const std::filesystem::path& file, const ChartSpec& spec, const std::vector<ChartSeries>& series) {
  AtomicFile f(file);
  if (!cv::imwrite(f.tempPath().string(), drawChart(spec, series))) throw std::runtime_error(file.string() + ": cannot write");
  f.commit();
}

}  // namespace knit
