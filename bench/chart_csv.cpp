// Draws a CSV of (series, x, y) rows as a PNG chart with the evaluation module's charts:
// chart_csv IN.csv OUT.png --title T --x-label X --y-label Y [--log-x]. The first line is a
// header; a series' points are joined in file order. Used for the figures of
// docs/PERFORMANCE.md whose numbers are in its tables.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "evaluation/chart.h"

int main(int argc, char** argv) {
  CLI::App app{"chart_csv: a line chart from a CSV of series,x,y rows"};
  std::string in, out, title, xLabel, yLabel;
  bool logX = false;
  app.add_option("csv", in, "input CSV (header, then series,x,y)")->required();
  app.add_option("png", out, "output PNG")->required();
  app.add_option("--title", title, "chart title");
  app.add_option("--x-label", xLabel, "x axis label");
  app.add_option("--y-label", yLabel, "y axis label");
  app.add_flag("--log-x", logX, "logarithmic x axis");
  CLI11_PARSE(app, argc, argv);
  std::ifstream f(in);
  if (!f) {
    std::fprintf(stderr, "chart_csv: %s: cannot open\n", in.c_str());
    return 2;
  }
  std::vector<knit::ChartSeries> series;
  std::map<std::string, size_t> index;
  std::string line;
  std::getline(f, line);
  double yMax = 0;
  for (int n = 2; std::getline(f, line); ++n) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string name, xs, ys;
    std::getline(ss, name, ',');
    std::getline(ss, xs, ',');
    std::getline(ss, ys, ',');
    double x, y;
    try {
      x = std::stod(xs);
      y = std::stod(ys);
    } catch (const std::exception&) {
      std::fprintf(stderr, "chart_csv: %s: line %d: expected series,x,y with numbers x and y\n", in.c_str(), n);
      return 2;
    }
    if (!index.count(name)) {
      index[name] = series.size();
      series.push_back({name, {}, {}, true});
    }
    series[index[name]].points.emplace_back(x, y);
    yMax = std::max(yMax, y);
  }
  knit::ChartSpec spec;
  spec.title = title;
  spec.xLabel = xLabel;
  spec.yLabel = yLabel;
  spec.logX = logX;
  spec.yMin = 0;
  spec.yMax = 1.1 * yMax;
  knit::writeChart(out, spec, series);
  return 0;
}
