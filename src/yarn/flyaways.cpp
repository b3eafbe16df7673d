#include "yarn/flyaways.h"

#include <Eigen/Geometry>
#include <cmath>

namespace knit {
namespace {

/// Alg. 2, line 10: a random vertex, a random direction along the fiber, vertices followed
/// until the segment is `length` long; if the fiber ends first, start again elsewhere.
bool findSegment(const FiberSet& fibers, size_t rawCount, double length, Rng& rng, Fiber& seg) {
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const Fiber& f = fibers[size_t(rng.uniformInt(0, int(rawCount) - 1))];
    if (f.points.size() < 2) continue;
    int i = rng.uniformInt(0, int(f.points.size()) - 1), dir = rng.uniform() < 0.5 ? -1 : 1;
    seg.points.assign(1, f.points[i]);
    double len = 0;
    for (int k = i + dir; k >= 0 && k < int(f.points.size()); k += dir) {
      len += (f.points[k] - f.points[k - dir]).norm();
      seg.points.push_back(f.points[k]);
      if (len >= length) {
        seg.radiusX = f.radiusX;
        seg.radiusY = f.radiusY;
        return true;
      }
    }
  }
  return false;
}

}  // namespace

int flyawayCountFor(const FlyawayParams& p, double lengthMm, Rng& rng) {
  double expected = p.count * lengthMm / p.referenceLengthMm;
  int n = int(std::floor(expected));
  return n + (rng.uniform() < expected - n ? 1 : 0);
}

FlyawayStats addFlyaways(FiberSet& fibers, const FlyawayParams& p, int count, Rng& rng) {
  FlyawayStats st;
  const size_t raw = fibers.size();
  if (raw == 0) return st;
  for (int k = 0; k < count; ++k) {
    // Alg. 2, lines 3-9: the type, then the length from its mean and fixed std (R ~ N(0,1)).
    const bool loop = rng.uniform() < p.loopProbability;
    const double length = loop ? p.loopLength + 0.01 * rng.normal() : p.hairLength + 0.05 * rng.normal();
    Fiber seg;
    if (!(length > 0) || !findSegment(fibers, raw, length, rng, seg)) {
      ++st.rejected;
      continue;
    }
    const size_t j = seg.points.size();
    if (loop) {
      // Eq. 5.8: o_i = d sin(i pi / (j-1)) (v_x, v_y, 0), d drawn once per flyaway, so the
      // first and last vertices stay in place and the middle is pulled out the most.
      const double d = p.loopDistanceMean + p.loopDistanceStd * rng.normal();
      for (size_t i = 1; i + 1 < j; ++i) {
        Eigen::Vector3f& v = seg.points[i];
        const float o = float(d * std::sin(M_PI * double(i) / double(j - 1)));
        v.x() += o * v.x();
        v.y() += o * v.y();
      }
      ++st.loops;
    } else {
      // Hair (Fig. 5.3 b-c): squeeze along the vertical axis by s about the lowest vertex,
      // then rotate by beta about that vertex, tilting the hair away from the yarn axis
      // toward the side where its free end lies.
      const size_t low = seg.points.front().z() <= seg.points.back().z() ? 0 : j - 1;
      const Eigen::Vector3f base = seg.points[low], tip = seg.points[j - 1 - low];
      for (auto& v : seg.points) v.z() = base.z() + float(p.squeeze) * (v.z() - base.z());
      Eigen::Vector3f radial(tip.x(), tip.y(), 0.f);
      if (radial.norm() < 1e-9f) radial = Eigen::Vector3f(base.x(), base.y(), 0.f);
      if (radial.norm() < 1e-9f) radial = Eigen::Vector3f::UnitX();
      radial.normalize();
      const Eigen::Vector3f axis = Eigen::Vector3f::UnitZ().cross(radial);  // turns +z toward +radial
      const Eigen::AngleAxisf R(float(p.hairAngle), axis);
      for (auto& v : seg.points) v = base + R * (v - base);
      ++st.hairs;
    }
    fibers.push_back(std::move(seg));
  }
  return st;
}

}  // namespace knit
