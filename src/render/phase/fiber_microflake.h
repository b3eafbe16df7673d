// The fiber microflake phase function of Jakob et al. 2010, "A radiative transfer framework
// for rendering materials with anisotropic structure" (Sec. 5 and 6.1): specular flakes whose
// normals follow a Gaussian lobe around the plane perpendicular to the fiber direction,
//   D(m) = exp(-(m.f)^2 / (2 g^2)) / ((2 pi)^(3/2) g erf(1 / (sqrt(2) g))),
// projected area sigma(w) = integral of <w.m> D(m) over the sphere (clamped dot), which makes
// the extinction direction-dependent, sigma_t(w) = rho * sigma(w), and phase function
//   f(wi -> wo) = D(h) / (4 sigma(wi)),  h = (wi + wo) / |wi + wo|.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/random.h"
#include "render/frame.h"

namespace knit {

class FiberMicroflake {
 public:
  /// `roughness` is the lobe's standard deviation g (in units of m.f).
  explicit FiberMicroflake(double roughness);

  double roughness() const { return g_; }
  /// D(m) for unit m and fiber direction f.
  double D(double cosMF) const;
  /// Projected area sigma(w) as a function of |w.f| (tabulated, linear interpolation).
  float sigma(float absCosWF) const;
  /// Largest projected area over all directions (at w perpendicular to f).
  float sigmaMax() const { return table_.front(); }

  /// f(wi -> wo) for unit vectors; wi points away from the scattering point, toward where
  /// the light travels to (the negated ray direction).
  float eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, const Eigen::Vector3f& f) const;
  /// Samples wo with pdf equal to eval() (visible-normal sampling and mirror reflection);
  /// returns the pdf.
  float sample(const Eigen::Vector3f& wi, const Eigen::Vector3f& f, Rng& rng, Eigen::Vector3f& wo) const;

 private:
  double g_, norm_;
  float normF_, expScaleF_;  // norm_ and -1 / (2 g^2), for eval's single-precision D
  // sample()'s envelope: 1 - exp(-1 / (2 g^2)), and the masses of its two parts.
  float rayleighTail_, rayleighMass_, normalMass_;
  std::vector<float> table_;  // sigma at |cos| = k / (N-1)
};

/// The fiber microflake phase function at a scattering point of fiber direction f: the
/// material's distribution (tabulated once) about f. Sampled exactly, so its pdf is its value
/// and a sample's weight f / pdf is 1.
struct FiberMicroflakePhase {
  const FiberMicroflake* flakes;
  Eigen::Vector3f f;

  /// f(wi -> wo), and the pdf of sample() for wo.
  float eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, Rng&, float& pdf) const {
    return pdf = flakes->eval(wi, wo, f);
  }
  /// wo with weight 1; returns its pdf.
  float sample(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const { return flakes->sample(wi, f, rng, wo); }
};

}  // namespace knit
