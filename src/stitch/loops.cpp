#include "stitch/loops.h"

#include <algorithm>
#include <cmath>

namespace knit {
namespace {

double sign(Stitch s) { return s == Stitch::Knit ? 1.0 : -1.0; }

/// C1 step from 0 to 1 over [-half, half].
double smoothStep(double x, double half) {
  double u = std::clamp((x + half) / (2 * half), 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

}  // namespace

Eigen::Vector3d loopPoint(const Pattern& p, const LoopShape& s, int row, double t) {
  int i = std::clamp(int(std::floor(t)), 0, p.cols - 1);
  double tau = 2.0 * M_PI * (t - i) - M_PI;
  const double w = s.stitchWidth, h = s.stitchHeight, b = s.loopHeight * h;

  // Depth signs of the parts around this loop.
  const double leg = sign(p.at(row, i));
  const double head = row + 1 < p.rows ? sign(p.at(row + 1, i)) : leg;
  const double sinkL = 0.5 * (leg + (i > 0 ? sign(p.at(row, i - 1)) : leg));
  const double sinkR = 0.5 * (leg + (i + 1 < p.cols ? sign(p.at(row, i + 1)) : leg));
  // S(tau) changes only around the zeros of cos(2 tau) (|tau| = pi/4, 3pi/4), so z stays
  // smooth wherever the signs differ.
  const double half = M_PI / 8;
  const double at = std::abs(tau);
  double S;
  if (at < M_PI / 2) S = head + (leg - head) * smoothStep(at - M_PI / 4, half);
  else {
    double sink = tau < 0 ? sinkL : sinkR;
    S = leg + (sink - leg) * smoothStep(at - 3 * M_PI / 4, half);
  }

  Eigen::Vector3d P;
  P.x() = w * (i + 0.5 + (tau + s.bulb * std::sin(2 * tau)) / (2 * M_PI));
  P.y() = h * (row + 0.5) + b * std::cos(tau);
  P.z() = -s.depth * std::cos(2 * tau) * S;
  return P;
}

std::vector<Eigen::Vector3d> rowCenterline(const Pattern& p, const LoopShape& s, int row) {
  const int n = p.cols * s.samplesPerStitch;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(n + 1);
  for (int k = 0; k <= n; ++k) pts.push_back(loopPoint(p, s, row, double(k) / s.samplesPerStitch));
  return pts;
}

LoopShape loopShapeFor(double stitchWidth, double stitchHeight, double yarnRadius) {
  LoopShape s;
  s.stitchWidth = stitchWidth;
  s.stitchHeight = stitchHeight;
  s.depth = 1.7 * yarnRadius;
  return s;
}

}  // namespace knit
