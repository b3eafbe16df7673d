// The fiber medium's phase functions as one typed family (as pbrt-v4's PhaseFunction): each
// kind in its own file with its paper and equations,
// - render/phase/fiber_microflake.h: the fiber microflake (Jakob et al. 2010, Sec. 5, 6.1);
// - render/phase/sggx.h: specular SGGX (Heitz et al. 2015, Sec. 3-5);
// - render/phase/sggx_diffuse.h: diffuse SGGX (Heitz et al. 2015, Sec. 4.2, Eq. 17);
// - render/phase/isotropic.h: isotropic scattering (validation, comparisons).
// PhaseFunction is the material's: the projected area sigma(w) that makes the extinction
// direction-dependent, and the phase function it gives at a scattering point (PointPhase),
// which every kind evaluates and samples through the same two calls. Internal to the renderer.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <variant>

#include "render/phase/fiber_microflake.h"
#include "render/phase/isotropic.h"
#include "render/phase/sggx.h"
#include "render/phase/sggx_diffuse.h"
#include "render/ray.h"
#include "render/render_spec.h"

namespace knit::transport {

/// The phase function at one scattering point, of any kind. Every alternative has
///   float eval(wi, wo, Rng&, float& pdf): f(wi -> wo), and the pdf of sample() for wo (0
///     where it has none: no MIS);
///   float sample(wi, Rng&, Vec3& wo): wo with weight f / pdf = 1; returns its pdf (or 0);
/// wi points away from the scattering point (the negated ray direction).
using PointPhase = std::variant<FiberMicroflakePhase, SggxPhase, SggxDiffusePhase, IsotropicPhase>;

inline float evalPhase(const PointPhase& p, const Vec3& wi, const Vec3& wo, Rng& rng, float& pdf) {
  return std::visit([&](const auto& k) { return k.eval(wi, wo, rng, pdf); }, p);
}
inline float samplePhase(const PointPhase& p, const Vec3& wi, Rng& rng, Vec3& wo) {
  return std::visit([&](const auto& k) { return k.sample(wi, rng, wo); }, p);
}
/// Whether the phase function has a pdf, so that MIS can weigh it against light sampling.
inline bool hasPdf(const PointPhase& p) { return !std::holds_alternative<SggxDiffusePhase>(p); }

/// The fibers' phase function, one of the kinds of PhaseKind (render/render_spec.h), with
/// roughness g. For the SGGX kinds, S = g^2 f f^T + I - f f^T at a voxel of one fiber
/// direction f (Heitz et al. 2015, Sec. 4.2), and S = I - (1 - g^2) T from the voxel's
/// direction tensor T where fibers of several directions meet; their projected area
/// sqrt(w^T S w) is divided by pi to match the fiber microflake's normalization (both give a
/// thin fiber the cross-section of a cylinder).
class PhaseFunction {
 public:
  using Kind = PhaseKind;

  PhaseFunction(Kind kind, double roughness) : kind_(kind), g_(float(roughness)), flakes_(roughness) {
    // Mean over the sphere of sigma(|w . f|) = integral over u = |cos| in [0, 1].
    double sum = 0;
    for (int i = 0; i < 1024; ++i) sum += sigma(float((i + 0.5) / 1024));
    mean_ = float(sum / 1024);
  }

  Kind kind() const { return kind_; }
  float roughness() const { return g_; }
  /// SGGX kinds: a voxel's direction tensor, where it has one, shapes S.
  bool usesDirectionTensor() const { return kind_ == Kind::Sggx || kind_ == Kind::SggxDiffuse; }

  /// Projected area for a direction at |cos| = absCos to a voxel's one fiber direction.
  float sigma(float absCos) const {
    switch (kind_) {
      case Kind::Isotropic:
        return IsotropicPhase::kProjectedArea;
      case Kind::Sggx:
      case Kind::SggxDiffuse:
        return std::sqrt(std::max(0.f, g_ * g_ * absCos * absCos + 1 - absCos * absCos)) * float(1 / M_PI);
      default:
        return flakes_.sigma(absCos);
    }
  }
  /// SGGX kinds: projected area for direction w at a voxel of direction tensor T.
  float sigma(const Vec3& w, const Eigen::Matrix3f& T) const {
    return std::sqrt(std::max(0.f, 1 - (1 - g_ * g_) * w.dot(T * w))) * float(1 / M_PI);
  }
  /// The largest projected area over all directions: the majorant's factor.
  float sigmaMax() const {
    switch (kind_) {
      case Kind::Isotropic:
        return IsotropicPhase::kProjectedArea;
      case Kind::Sggx:
      case Kind::SggxDiffuse:
        return float(1 / M_PI);
      default:
        return flakes_.sigmaMax();
    }
  }
  /// Projected area averaged over all directions (extinction taken as isotropic).
  float mean() const { return mean_; }

  /// The phase function at a scattering point of fiber direction f; T, the voxel's direction
  /// tensor where it has one (SGGX kinds only; nullptr otherwise).
  PointPhase at(const Vec3& f, const Eigen::Matrix3f* T) const {
    switch (kind_) {
      case Kind::Isotropic:
        return IsotropicPhase{};
      case Kind::Sggx:
        return SggxPhase{T ? Sggx::fibers(*T, g_) : Sggx::fiber(f, g_)};
      case Kind::SggxDiffuse:
        return SggxDiffusePhase{T ? Sggx::fibers(*T, g_) : Sggx::fiber(f, g_)};
      default:
        return FiberMicroflakePhase{&flakes_, f};
    }
  }

 private:
  Kind kind_;
  float g_;
  FiberMicroflake flakes_;
  float mean_;
};

}  // namespace knit::transport
