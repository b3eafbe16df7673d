// Isotropic scattering, f(wi -> wo) = 1 / (4 pi), as a fiber medium's phase function for
// validation and comparisons with renderers that have no microflake model (Henyey-Greenstein
// with g = 0 in pbrt-v4 and Mitsuba 3). Its flakes see every direction alike: the projected
// area of a sphere, 1/4 with D normalized to 1, so the extinction does not depend on direction.
#pragma once

#include <Eigen/Core>

#include "core/random.h"
#include "render/ray.h"

namespace knit {

struct IsotropicPhase {
  static constexpr float kValue = transport::kInv4Pi;
  /// Projected area in every direction.
  static constexpr float kProjectedArea = 0.25f;

  /// f(wi -> wo), and the pdf of sample() for wo (the same: sampled exactly).
  float eval(const Eigen::Vector3f&, const Eigen::Vector3f&, Rng&, float& pdf) const { return pdf = kValue; }
  /// A direction uniform on the sphere, with weight f / pdf = 1; returns its pdf.
  float sample(const Eigen::Vector3f&, Rng& rng, Eigen::Vector3f& wo) const {
    wo = transport::uniformSphere(rng);
    return kValue;
  }
};

}  // namespace knit
