// Line and scatter charts drawn with OpenCV (PNG), for the evaluation's figures: axes with
// ticks, a linear or logarithmic x axis, one labelled series per method or setting, a legend.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace knit {

struct ChartSeries {
  std::string name;
  std::vector<cv::Point2d> points;
  std::vector<std::string> pointLabels;  ///< optional, one per point
  bool lines = true;                     ///< join the points (else markers only)
};

struct ChartSpec {
  std::string title, xLabel, yLabel;
  bool logX = false;
  double yMin = 0, yMax = 1;  ///< y range (values outside are clamped to the frame)
  std::vector<double> hLines; ///< dashed horizontal reference lines (e.g. a threshold)
  cv::Size size{960, 600};
};

cv::Mat drawChart(const ChartSpec& spec, const std::vector<ChartSeries>& series);
/// Draws and writes the chart as PNG (atomically).
void writeChart(const std::filesystem::path& file, const ChartSpec& spec, const std::vector<ChartSeries>& series);

}  // namespace knit
