// The SGGX microflake distribution (Heitz, Dupuy, Crassin, Dachsbacher 2015, "The SGGX
// Microflake Distribution"), specular flakes: for a symmetric positive-definite S,
//   D(m) = 1 / (pi sqrt(|S|) (m^T S^-1 m)^2),   sigma(w) = sqrt(w^T S w),
//   f(wi -> wo) = D(h) / (4 sigma(wi)),  sampled exactly through visible normals (Sec. 5).
// A fiber of direction t with lobe width g is S = g^2 t t^T + (I - t t^T) (Sec. 4.2).
// Diffuse flakes (Sec. 4.2, Eq. 17): f(wi -> wo) = (1/pi) int <wo . m> D_wi(m) dm over the
// visible normals D_wi(m) = <wi . m> D(m) / sigma(wi); as an integral over the unit square of
// the visible-normal sampler's inputs, f = int int <wo . m(u1, u2)> / pi du1 du2.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "core/random.h"

namespace knit {

class Sggx {
 public:
  explicit Sggx(const Eigen::Matrix3f& S);
  /// The fiber-like distribution around direction t (unit) with lobe width g.
  static Sggx fiber(const Eigen::Vector3f& t, float g);
  /// Fibers of several directions in one voxel: S = I - (1 - g^2) T, the mean of their
  /// fiber-like matrices, for the direction tensor T (the mean of t t^T).
  static Sggx fibers(const Eigen::Matrix3f& T, float g) { return Sggx(Eigen::Matrix3f::Identity() - (1 - g * g) * T); }

  const Eigen::Matrix3f& matrix() const { return S_; }
  /// Projected area sigma(w) for unit w.
  float sigma(const Eigen::Vector3f& w) const { return std::sqrt(std::max(0.f, w.dot(S_ * w))); }
  float D(const Eigen::Vector3f& m) const;
  /// f(wi -> wo), wi pointing away from the scattering point (the negated ray direction).
  float eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo) const;
  /// Samples wo with pdf eval(); returns the pdf.
  float sample(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const;
  /// Diffuse flakes: f(wi -> wo) by the midpoint rule on an n x n grid over the visible-normal
  /// sampler's unit square (n = 48 is within 0.1% for g >= 0.1; a reference for tests).
  float evalDiffuse(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, int n = 48) const;
  /// An unbiased estimate of evalDiffuse: the same integral with n x n jittered strata.
  float estimateDiffuse(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, Rng& rng, int n = 2) const;
  /// Samples wo for diffuse flakes (a visible normal, then the cosine lobe about it): exactly
  /// distributed as evalDiffuse, so the sample's weight is 1.
  void sampleDiffuse(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const;
  /// A visible normal for wi (Heitz et al. 2015, Sec. 5.2).
  Eigen::Vector3f sampleVisibleNormal(const Eigen::Vector3f& wi, float u1, float u2) const;

 private:
  Eigen::Matrix3f S_, Sinv_;
  float sqrtDet_;
};

/// The specular SGGX phase function at a scattering point, for that point's S. Sampled
/// exactly through visible normals (Sec. 5), so its pdf is its value and a sample's weight is 1.
struct SggxPhase {
  Sggx S;

  /// f(wi -> wo), and the pdf of sample() for wo.
  float eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, Rng&, float& pdf) const { return pdf = S.eval(wi, wo); }
  /// wo with weight 1; returns its pdf.
  float sample(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const { return S.sample(wi, rng, wo); }
};

}  // namespace knit
