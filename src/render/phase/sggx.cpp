#include "render/phase/sggx.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "render/frame.h"

namespace knit {

Sggx::Sggx(const Eigen::Matrix3f& S) : S_(S) {
  Sinv_ = S_.inverse();
  sqrtDet_ = std::sqrt(std::max(1e-30f, S_.determinant()));
}

Sggx Sggx::fiber(const Eigen::Vector3f& t, float g) {
  Eigen::Matrix3f tt = t * t.transpose();
  return Sggx(g * g * tt + (Eigen::Matrix3f::Identity() - tt));
}

float Sggx::D(const Eigen::Vector3f& m) const {
  float q = m.dot(Sinv_ * m);
  return 1.0f / (float(M_PI) * sqrtDet_ * q * q);
}

float Sggx::eval(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo) const {
  Eigen::Vector3f h = wi + wo;
  float len = h.norm();
  if (len < 1e-7f) return 0;
  return D(h / len) / (4 * sigma(wi));
}

Eigen::Vector3f Sggx::sampleVisibleNormal(const Eigen::Vector3f& wi, float u1, float u2) const {
  // Basis (wk, wj, wi) and S in it.
  Eigen::Vector3f wk, wj;
  orthonormalBasis(wi, wk, wj);
  const float Skk = wk.dot(S_ * wk), Sjj = wj.dot(S_ * wj), Sii = wi.dot(S_ * wi);
  const float Skj = wk.dot(S_ * wj), Ski = wk.dot(S_ * wi), Sji = wj.dot(S_ * wi);
  (void)Skk;
  const float invSqrtSii = 1.0f / std::sqrt(Sii);
  const float tmp = std::sqrt(std::max(1e-30f, Sjj * Sii - Sji * Sji));
  const Eigen::Vector3f Mk(sqrtDet_ / tmp, 0, 0);
  const Eigen::Vector3f Mj(-invSqrtSii * (Ski * Sji - Skj * Sii) / tmp, invSqrtSii * tmp, 0);
  const Eigen::Vector3f Mi(invSqrtSii * Ski, invSqrtSii * Sji, invSqrtSii * Sii);
  // A uniform point on the disk lifted to the hemisphere (cosine-distributed), then mapped.
  const float r = std::sqrt(u1), phi = float(2 * M_PI) * u2;
  const float u = r * std::cos(phi), v = r * std::sin(phi), w = std::sqrt(std::max(0.f, 1 - u * u - v * v));
  const Eigen::Vector3f m = (u * Mk + v * Mj + w * Mi).normalized();
  return (m.x() * wk + m.y() * wj + m.z() * wi).normalized();
}

float Sggx::sample(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const {
  Eigen::Vector3f m = sampleVisibleNormal(wi, rng.uniformF(), rng.uniformF());
  wo = (2 * wi.dot(m) * m - wi).normalized();
  return eval(wi, wo);
}

float Sggx::evalDiffuse(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, int n) const {
  double sum = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) sum += std::max(0.f, wo.dot(sampleVisibleNormal(wi, (a + 0.5f) / n, (b + 0.5f) / n)));
  return float(sum / (double(n) * n * M_PI));
}

float Sggx::estimateDiffuse(const Eigen::Vector3f& wi, const Eigen::Vector3f& wo, Rng& rng, int n) const {
  float sum = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      sum += std::max(0.f, wo.dot(sampleVisibleNormal(wi, (a + rng.uniformF()) / n, (b + rng.uniformF()) / n)));
  return sum / (float(n * n) * float(M_PI));
}

void Sggx::sampleDiffuse(const Eigen::Vector3f& wi, Rng& rng, Eigen::Vector3f& wo) const {
  const Eigen::Vector3f m = sampleVisibleNormal(wi, rng.uniformF(), rng.uniformF());
  const float r = std::sqrt(rng.uniformF()), phi = float(2 * M_PI) * rng.uniformF();
  Eigen::Vector3f t, b;
  orthonormalBasis(m, t, b);
  wo = (r * std::cos(phi) * t + r * std::sin(phi) * b + std::sqrt(std::max(0.f, 1 - r * r)) * m).normalized();
}

}  // namespace knit
