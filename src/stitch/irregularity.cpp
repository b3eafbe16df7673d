#include "stitch/irregularity.h"

#include <algorithm>
#include <cmath>

#include "core/random.h"

namespace knit {
namespace {

constexpr int kPad = 2;  // nodes beyond the patch on each side (loops reach past the edges)

double clippedNormal(Rng& rng) { return std::clamp(rng.normal(), -2.5, 2.5); }

/// Uniform Catmull-Rom spline through p0..p3 at t in [0, 1] between p1 and p2.
template <class T>
T catmullRom(const T& p0, const T& p1, const T& p2, const T& p3, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return 0.5 * ((2.0 * p1) + (p2 - p0) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3);
}

}  // namespace

PatchWarp::PatchWarp(const Irregularity& irr, int rows, int cols, double w, double h)
    : identity_(irr.none()), rows_(rows), cols_(cols), w_(w), h_(h) {
  if (identity_) return;
  Rng rng(irr.seed, 0x6b6e6974ull);
  // Row boundaries with uneven row heights, rescaled so the patch keeps its total height.
  rowEdge_.assign(rows + 1, 0.0);
  for (int r = 0; r < rows; ++r) rowEdge_[r + 1] = rowEdge_[r] + h * std::max(0.2, 1 + irr.rowJitter * clippedNormal(rng));
  const double s = rows * h / rowEdge_[rows];
  for (double& e : rowEdge_) e *= s;
  node_.assign(size_t(rows + 2 * kPad) * (cols + 2 * kPad), Eigen::Vector2d::Zero());
  for (auto& n : node_) {
    const double dx = irr.stitchJitter * w * clippedNormal(rng);
    const double dy = irr.stitchJitter * h * clippedNormal(rng);
    n = Eigen::Vector2d(dx, dy);
    maxDisp_ = std::max(maxDisp_, n.norm());
  }
  double rowDrift = 0;
  for (int r = 0; r <= rows; ++r) rowDrift = std::max(rowDrift, std::abs(rowEdge_[r] - r * h));
  maxDisp_ = 1.25 * (maxDisp_ + rowDrift);
}

Eigen::Vector2d PatchWarp::nodeAt(int r, int c) const {
  r = std::clamp(r + kPad, 0, rows_ + 2 * kPad - 1);
  c = std::clamp(c + kPad, 0, cols_ + 2 * kPad - 1);
  return node_[size_t(r) * (cols_ + 2 * kPad) + c];
}

Eigen::Vector2d PatchWarp::apply(const Eigen::Vector2d& p) const {
  if (identity_) return p;
  // Row boundaries: Catmull-Rom through rowEdge_, extended linearly beyond the patch.
  auto edge = [&](int k) {
    if (k < 0) return k * h_;
    if (k > rows_) return rowEdge_[rows_] + (k - rows_) * h_;
    return rowEdge_[k];
  };
  const double v = p.y() / h_;
  const int k = int(std::floor(v));
  const double Y = catmullRom(edge(k - 1), edge(k), edge(k + 1), edge(k + 2), v - k);
  // Stitch displacements: bicubic Catmull-Rom over the stitch-centre nodes.
  const double u = p.x() / w_ - 0.5, vv = p.y() / h_ - 0.5;
  const int i = int(std::floor(u)), j = int(std::floor(vv));
  const double tu = u - i, tv = vv - j;
  Eigen::Vector2d rowsInterp[4];
  for (int a = 0; a < 4; ++a)
    rowsInterp[a] = catmullRom(nodeAt(j - 1 + a, i - 1), nodeAt(j - 1 + a, i), nodeAt(j - 1 + a, i + 1),
                               nodeAt(j - 1 + a, i + 2), tu);
  const Eigen::Vector2d d = catmullRom(rowsInterp[0], rowsInterp[1], rowsInterp[2], rowsInterp[3], tv);
  return Eigen::Vector2d(p.x() + d.x(), Y + d.y());
}

Eigen::Vector2d PatchWarp::invert(const Eigen::Vector2d& q) const {
  if (identity_) return q;
  Eigen::Vector2d p = q;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d r = q - apply(p);
    p += r;
    if (r.squaredNorm() < 1e-16) break;
  }
  return p;
}

Eigen::Vector2d PatchWarp::stitchCentre(int row, int col) const {
  return apply(Eigen::Vector2d((col + 0.5) * w_, (row + 0.5) * h_));
}

}  // namespace knit
