// The SGGX microflake distribution (Heitz, Dupuy, Crassin, Dachsbacher 2015, "The SGGX
// Microflake Distribution"), specular flakes: for a symmetric positive-definite S,
//   D(m) = 1 / (pi sqrt(|S|) (m^T S^-1 m)^2),   sigma(w) = sqrt(w^T S w),
//   f(wi -> wo) = D(h) / (4 sigma(wi)),  sampled exactly through visible normals (Sec. 5).
// A fiber of direction t with lobe width g is S = g^2 t t^T + (I - t t^T) (Sec. 4.2).
#pragma once

#include <Eigen/Core>

#include "core/random.h"

namespace knit {

class Sggx {
 public:
  explicit Sggx(const Eigen::Matrix3f& S);
  /// The fiber-like distribution around direction t (unit) with lobe width g.
  static Sggx fiber(const Eigen::Vector3f& t, float g);

  const Eigen::Matrix3f& matrix() const { return S_; }
  /// Projected area sigma(w) for unit w.
  float sigma(const Eigen::Vector3f& w) const { return std::sqrt(std::max(0.f, w.dot(S_ * w))); }
  float D(const Eigen::Vector3f& m) const;
  /// f(wi -> wo), wi pointing away from the scattering point (the negated ray direction).
  float eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo) const;
  /// Samples wo with pdf eval(); returns the pdf.
  float sample(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const;
  /// A visible normal for wi (Heitz et al. 2015, Sec. 5.2).
  Eigen::Vector3f sampleVisibleNormal(const Eigen::Vector3f& wi, float u1, float u2) const;

 private:
  Eigen::Matrix3f S_, Sinv_;
  float sqrtDet_;
};

}  // namespace knit
