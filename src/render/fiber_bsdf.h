// The scattering function of a fiber surface in the curve reference (fiber_curves.h): a
// rough specular reflector, Beckmann microfacets with the shadowing-masking of Smith (Walter
// et al. 2007, "Microfacet models for refraction through rough surfaces", Eq. 25-27, 33).
// Averaged over a cylinder's circumference it is the fiber microflake lobe of Jakob et al.
// 2010 widened by the same roughness across the axis: a flake tilt of standard deviation
// gamma is a Beckmann slope of alpha = sqrt(2) gamma.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "core/random.h"

namespace knit {

struct RoughSpecular {
  float alpha;  ///< Beckmann roughness
  explicit RoughSpecular(float gamma) : alpha(float(std::sqrt(2.0)) * gamma) {}

  /// BRDF times |n . wo| for unit n facing wi; 0 where wo is below the surface.
  float eval(const Eigen::Vector3f& n, const Eigen::Vector3f& wi, const Eigen::Vector3f& wo) const;
  /// Solid-angle pdf of sample() for wo.
  float pdf(const Eigen::Vector3f& n, const Eigen::Vector3f& wi, const Eigen::Vector3f& wo) const;
  /// Samples wo by the microfacet normal distribution D(h) cos(theta_h), reflected about h;
  /// returns the weight eval / pdf (0 if wo falls below the surface) and sets pdf.
  float sample(const Eigen::Vector3f& n, const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo, float& pdf) const;

  float D(float cosThetaH) const;
  float G1(float cosThetaV) const;
};

}  // namespace knit
