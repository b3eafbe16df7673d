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

/// The phase function of the fibers at a voxel of fiber direction f: the fiber microflake
/// of Jakob et al. 2010, isotropic scattering (for validation and comparisons), or the SGGX of Heitz et al. 2015 (S = g^2 f f^T + I - f f^T),
/// whose projected area is divided by pi to match the fiber microflake's normalization (both
/// give a thin fiber the cross-section of a cylinder).
struct Phase {
  bool sggx, diffuse, isotropic;  // diffuse: SGGX with diffuse flakes
  float g;
  FiberMicroflake jakob;
  float mean;  // projected area averaged over all directions
  Phase(FiberObject::PhaseFunction kind, double roughness)
      : sggx(kind == FiberObject::PhaseFunction::Sggx || kind == FiberObject::PhaseFunction::SggxDiffuse),
        diffuse(kind == FiberObject::PhaseFunction::SggxDiffuse), isotropic(kind == FiberObject::PhaseFunction::Isotropic),
        g(float(roughness)), jakob(roughness) {
    // Mean over the sphere of sigma(|w . f|) = integral over u = |cos| in [0, 1].
    double sum = 0;
    for (int i = 0; i < 1024; ++i) sum += sigma(float((i + 0.5) / 1024));
    mean = float(sum / 1024);
  }
  float sigma(float absCos) const {
    if (isotropic) return 0.25f;  // a sphere's projected area, with D normalized to 1
    if (!sggx) return jakob.sigma(absCos);
    return std::sqrt(std::max(0.f, g * g * absCos * absCos + 1 - absCos * absCos)) * float(1 / M_PI);
  }
  float sigmaMax() const { return isotropic ? 0.25f : sggx ? float(1 / M_PI) : jakob.sigmaMax(); }
  /// SGGX with S = I - (1 - g^2) T for a voxel whose fibers have direction tensor T: the
  /// mean of the fiber-like matrices of its fibers. sigma(w) = sqrt(w^T S w) / pi.
  float sigmaMixed(const Vec3& w, const Eigen::Matrix3f& T) const {
    return std::sqrt(std::max(0.f, 1 - (1 - g * g) * w.dot(T * w))) * float(1 / M_PI);
  }
  Sggx sggxMixed(const Eigen::Matrix3f& T) const { return Sggx(Eigen::Matrix3f::Identity() - (1 - g * g) * T); }
  /// Fiber microflake or isotropic; SGGX vertices carry their own Sggx (built once per vertex).
  float eval(const Vec3& wi, const Vec3& wo, const Vec3& f) const {
    if (isotropic) return kInv4Pi;
    return jakob.eval(wi, wo, f);
  }
  float sample(const Vec3& wi, const Vec3& f, Rng& rng, Vec3& wo) const {
    if (isotropic) {
      wo = uniformSphere(rng);
      return kInv4Pi;
    }
    return jakob.sample(wi, f, rng, wo);
  }
};

}  // namespace knit::transport
