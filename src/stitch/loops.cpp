#include "stitch/loops.h"

#include <algorithm>
#include <cmath>

namespace knit {
namespace {

double sign(Stitch s) { return s == Stitch::Knit ? 1.0 : -1.0; }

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
  // Depth as a partition of unity over the parts: cos^2(tau) weighs the head (|tau| < pi/2)
  // or the sinker (|tau| > pi/2), sin^2(tau) the legs. C1 everywhere, also where neighbouring
  // stitch types differ, and exactly -d cos(2 tau) when they do not.
  const double c2 = std::cos(tau) * std::cos(tau), s2 = 1 - c2;
  const double partDepth = std::abs(tau) < M_PI / 2 ? -head : -(tau < 0 ? sinkL : sinkR);
  const double z = s.depth * (c2 * partDepth + s2 * leg);
  Eigen::Vector3d P;
  P.x() = w * (i + 0.5 + (tau + s.bulb * std::sin(2 * tau)) / (2 * M_PI));
  P.y() = h * (row + 0.5) + b * std::cos(tau);
  P.z() = z;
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
