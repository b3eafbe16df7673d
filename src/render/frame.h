// Local frames for sampling directions about an axis.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace knit {

/// An orthonormal basis (t, b) completing unit vector n (Duff et al. 2017, "Building an
/// orthonormal basis, revisited", Listing 3).
inline void orthonormalBasis(const Eigen::Vector3f& n, Eigen::Vector3f& t, Eigen::Vector3f& b) {
  float sign = std::copysign(1.0f, n.z());
  float a = -1.0f / (sign + n.z());
  float bb = n.x() * n.y() * a;
  t = Eigen::Vector3f(1.0f + sign * n.x() * n.x() * a, sign * bb, -sign * n.x());
  b = Eigen::Vector3f(bb, sign + n.y() * n.y() * a, -n.y());
}

}  // namespace knit
