// The medium's phase functions as one family: the fiber microflake (Jakob et al. 2010,
// render/microflake.h), specular and diffuse SGGX (Heitz et al. 2015, render/sggx.h) and isotropic
// scattering, with the projected area sigma(w) that makes the extinction direction-dependent.
// Internal to the renderer.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "render/microflake.h"
#include "render/ray.h"
#include "render/scene.h"
#include "render/sggx.h"

namespace knit::transport {

/// The phase function of the fibers at a voxel of fiber direction f, one of the scene's kinds
/// (FiberObject::PhaseFunction):
/// - fiber microflake: Jakob et al. 2010, Sec. 5 and 6.1 (specular flakes in a Gaussian lobe
///   around the plane across the fiber, roughness g), tabulated projected area
///   (render/microflake.h);
/// - SGGX: Heitz et al. 2015, S = g^2 f f^T + I - f f^T for a fiber (Sec. 4.2), or built from
///   the voxel's direction tensor where fibers of several directions meet; its projected area
///   sqrt(w^T S w) divided by pi to match the fiber microflake's normalization (both give a
///   thin fiber the cross-section of a cylinder); specular flakes sampled through visible
///   normals (Sec. 5), render/sggx.h;
/// - diffuse SGGX: the same distribution with diffuse flakes (Sec. 4.2, Eq. 17), which has no
///   closed-form pdf: an unbiased estimate, so no MIS;
/// - isotropic: 1 / (4 pi), projected area 1/4 in every direction (validation, comparisons).
/// SGGX vertices carry their own Sggx (built once per vertex); eval and sample serve the
/// other two kinds.
struct Phase {
  using Kind = FiberObject::PhaseFunction;
  Kind kind;
  float g;
  FiberMicroflake jakob;
  float mean;  // projected area averaged over all directions
  Phase(Kind k, double roughness) : kind(k), g(float(roughness)), jakob(roughness) {
    // Mean over the sphere of sigma(|w . f|) = integral over u = |cos| in [0, 1].
    double sum = 0;
    for (int i = 0; i < 1024; ++i) sum += sigma(float((i + 0.5) / 1024));
    mean = float(sum / 1024);
  }
  bool sggx() const { return kind == Kind::Sggx || kind == Kind::SggxDiffuse; }
  bool diffuse() const { return kind == Kind::SggxDiffuse; }
  /// Projected area for a direction at |cos| = absCos to the fiber.
  float sigma(float absCos) const {
    switch (kind) {
      case Kind::Isotropic:
        return 0.25f;  // a sphere's projected area, with D normalized to 1
      case Kind::Sggx:
      case Kind::SggxDiffuse:
        return std::sqrt(std::max(0.f, g * g * absCos * absCos + 1 - absCos * absCos)) * float(1 / M_PI);
      default:
        return jakob.sigma(absCos);
    }
  }
  /// The largest projected area over all directions: the majorant's factor.
  float sigmaMax() const {
    switch (kind) {
      case Kind::Isotropic:
        return 0.25f;
      case Kind::Sggx:
      case Kind::SggxDiffuse:
        return float(1 / M_PI);
      default:
        return jakob.sigmaMax();
    }
  }
  /// SGGX with S = I - (1 - g^2) T for a voxel whose fibers have direction tensor T: the
  /// mean of the fiber-like matrices of its fibers. sigma(w) = sqrt(w^T S w) / pi.
  float sigmaMixed(const Vec3& w, const Eigen::Matrix3f& T) const {
    return std::sqrt(std::max(0.f, 1 - (1 - g * g) * w.dot(T * w))) * float(1 / M_PI);
  }
  Sggx sggxMixed(const Eigen::Matrix3f& T) const { return Sggx(Eigen::Matrix3f::Identity() - (1 - g * g) * T); }
  /// Fiber microflake or isotropic.
  float eval(const Vec3& wi, const Vec3& wo, const Vec3& f) const {
    if (kind == Kind::Isotropic) return kInv4Pi;
    return jakob.eval(wi, wo, f);
  }
  float sample(const Vec3& wi, const Vec3& f, Rng& rng, Vec3& wo) const {
    if (kind == Kind::Isotropic) {
      wo = uniformSphere(rng);
      return kInv4Pi;
    }
    return jakob.sample(wi, f, rng, wo);
  }
};

}  // namespace knit::transport
