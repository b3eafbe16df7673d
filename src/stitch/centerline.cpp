#include "stitch/centerline.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <stdexcept>

namespace knit {

using Vec3 = Eigen::Vector3d;

Centerline::Centerline(std::vector<Vec3> points) : pts_(std::move(points)) {
  if (pts_.size() < 2) throw std::invalid_argument("centerline needs at least two points");
  const size_t n = pts_.size();
  arc_.assign(n, 0.0);
  for (size_t i = 1; i < n; ++i) arc_[i] = arc_[i - 1] + (pts_[i] - pts_[i - 1]).norm();
  // Tangents: central differences.
  tan_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    Vec3 d = pts_[std::min(i + 1, n - 1)] - pts_[i == 0 ? 0 : i - 1];
    tan_[i] = d.normalized();
  }
  // Initial normal: any unit vector perpendicular to the first tangent.
  Vec3 ref = std::abs(tan_[0].z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
  nrm_.resize(n);
  nrm_[0] = (ref - ref.dot(tan_[0]) * tan_[0]).normalized();
  // Double reflection (Wang et al. 2008, Alg. "double reflection").
  for (size_t i = 0; i + 1 < n; ++i) {
    Vec3 v1 = pts_[i + 1] - pts_[i];
    double c1 = v1.dot(v1);
    if (c1 < 1e-24) {
      nrm_[i + 1] = nrm_[i];
      continue;
    }
    Vec3 rL = nrm_[i] - (2.0 / c1) * v1.dot(nrm_[i]) * v1;
    Vec3 tL = tan_[i] - (2.0 / c1) * v1.dot(tan_[i]) * v1;
    Vec3 v2 = tan_[i + 1] - tL;
    double c2 = v2.dot(v2);
    nrm_[i + 1] = c2 < 1e-24 ? rL : Vec3(rL - (2.0 / c2) * v2.dot(rL) * v2);
    // Keep exactly orthonormal against drift.
    nrm_[i + 1] = (nrm_[i + 1] - nrm_[i + 1].dot(tan_[i + 1]) * tan_[i + 1]).normalized();
  }
}

void Centerline::frame(double s, Vec3& pos, Vec3& T, Vec3& N, Vec3& B) const {
  s = std::clamp(s, 0.0, arc_.back());
  size_t k = std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin();
  k = std::clamp<size_t>(k, 1, arc_.size() - 1);
  double seg = arc_[k] - arc_[k - 1];
  double u = seg > 0 ? (s - arc_[k - 1]) / seg : 0.0;
  pos = (1 - u) * pts_[k - 1] + u * pts_[k];
  T = ((1 - u) * tan_[k - 1] + u * tan_[k]).normalized();
  Vec3 n = (1 - u) * nrm_[k - 1] + u * nrm_[k];
  N = (n - n.dot(T) * T).normalized();
  B = T.cross(N);
}

FiberSet deformAlong(const FiberSet& straight, const Centerline& c) {
  FiberSet out;
  out.reserve(straight.size());
  Vec3 pos, T, N, B;
  for (const Fiber& f : straight) {
    Fiber g;
    g.radiusX = f.radiusX;
    g.radiusY = f.radiusY;
    g.points.reserve(f.points.size());
    for (const auto& q : f.points) {
      c.frame(q.z(), pos, T, N, B);
      g.points.emplace_back((pos + double(q.x()) * N + double(q.y()) * B).cast<float>());
    }
    out.push_back(std::move(g));
  }
  return out;
}

}  // namespace knit
