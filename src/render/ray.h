// Rays and the constants and sampling routines every part of the path tracer shares. Internal to
// the renderer (src/render/*.cpp).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/random.h"

namespace knit::transport {

using Vec3 = Eigen::Vector3f;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kInv4Pi = float(1.0 / (4.0 * M_PI));

/// A ray o + t d, d of unit length.
struct Ray {
  Vec3 o, d;
  Vec3 at(float t) const { return o + t * d; }
};

/// A direction uniform on the unit sphere (pdf 1 / (4 pi)).
inline Vec3 uniformSphere(Rng& rng) {
  float z = 1 - 2 * rng.uniformF(), r = std::sqrt(std::max(0.f, 1 - z * z)), phi = float(2 * M_PI) * rng.uniformF();
  return Vec3(r * std::cos(phi), r * std::sin(phi), z);
}

}  // namespace knit::transport
